"""The kernels at two edges the mutation run's kernel pass found untested: the SIMD
polynomial form's centre limit, and a scalar-kernel batch of more than one chunk."""

from __future__ import annotations

import numpy as np

from bvphys.kernels.codes import RBF
from bvphys.kernels.rbfpoly import NMAX, simd_form
from bvphys.kernels.scalar import CHUNK
from bvphys.model.controllers import RBFController
from bvphys.model.stimulus import Source, Stimulus
from bvphys.model.world import World
from bvphys.sim.rollout import simulate


def wide_rbf(n: int) -> RBFController:
    """n evenly spaced centres on [0, 4], wide enough for the polynomial form's range."""
    return RBFController(tuple(np.linspace(0.0, 4.0, n)), 2.0, tuple(np.linspace(1.0, 0.5, n)))


def test_the_simd_form_holds_up_to_nmax_evenly_spaced_centres():
    assert NMAX == 24
    assert simd_form(wide_rbf(NMAX)) == RBF
    assert simd_form(wide_rbf(NMAX + 1)) is None  # the Horner loops stop at NMAX terms


def test_a_scalar_kernel_batch_beyond_one_chunk_is_the_reference():
    """Two sources run the scalar kernels, in chunks of CHUNK vehicles: a batch of
    CHUNK + 44 equals the numpy engine at 1e-9 in every pose (as test_kernels.py holds
    one chunk), so a wrong index into the second chunk shows."""
    world = World(stimulus=Stimulus((Source(), Source(centre=(1.5, -1.0), g0=2.0))))
    b = CHUNK + 44
    rng = np.random.default_rng(2)
    p0 = np.column_stack([rng.uniform(-3, 3, b), rng.uniform(-3, 3, b), rng.uniform(-3, 3, b)])
    kw = dict(sigma=0.05, record=False)
    a = simulate(world, wide_rbf(11), p0, 1.0, 0.05, 4, engine="numpy", **kw)
    f = simulate(world, wide_rbf(11), p0, 1.0, 0.05, 4, engine="compiled", **kw)
    np.testing.assert_allclose(f.state.poses, a.state.poses, atol=1e-9, rtol=0)


def test_the_envs_compiled_lane_noise_is_the_reference_step_noise():
    """`lane_normals` (the environments' per-lane step noise): lane i at step t_i draws
    the reference's step noise of column 0 at step t_i under lane i's key."""
    from bvphys.kernels.noise import lane_normals
    from bvphys.model.philox import keys_of, step_normals

    keys = keys_of([3, 8, 2**33])
    steps = np.array([0, 7, 2**32 + 1], dtype=np.int64)
    got = lane_normals(np.ascontiguousarray(keys), steps)
    assert got.shape == (3, 2)
    for i in range(3):
        want = step_normals(keys[i], np.array([0]), int(steps[i]), 1)[0, 0]
        np.testing.assert_allclose(got[i], want, rtol=0, atol=1e-14)

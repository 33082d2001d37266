"""The Bayesian seeker's compiled step against its numpy reference, at 1e-9.

The twin computes the same numbers per hypothesis; only the sums over hypotheses are
added in another order, so trajectories agree to rounding over a few seconds (the
posterior's feedback into the heading is smooth). The planted twin: a seeker with
another turn gain is far from the reference, so the comparison can fail.
"""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.analysis.evaluate import TABLE2_START
from bvphys.model import tree
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.seeker import BayesSeeker
from bvphys.model.world import World
from bvphys.sim.rollout import simulate


@pytest.mark.parametrize(
    "noise", [NoiseParams(), NoiseParams(form="affine", offset=1.0, slope=0.5)]
)
@pytest.mark.parametrize("planted", [False, True])
def test_compiled_seeker_equals_numpy(noise: NoiseParams, planted: bool, monkeypatch) -> None:
    """The seeker's compiled posterior update against numpy's on the same draws (the
    numpy reference noise in both runs, so only the update differs; with the compiled
    noise twin's few-ulp differences the 3 s closed loop amplifies to ~1e-9)."""
    import bvphys.sim.backends as be

    monkeypatch.setattr(
        be, "step_noise", lambda spec, state, nb: state.normals(nb, spec.noise_index)
    )
    world = World(vehicle=VehicleParams(v_max=4.0), noise=noise)
    seeker = BayesSeeker.for_world(world, grid=33)
    twin = BayesSeeker.for_world(world, grid=33, turn_gain=9.0) if planted else seeker
    start = np.tile(TABLE2_START, (24, 1)) + np.linspace(0, 0.5, 24)[:, None] * [0, 1, 0.2]
    kw = dict(sigma=0.2, record=True)
    ref = simulate(world, seeker, start, 3.0, 0.05, np.random.default_rng(7), engine="numpy", **kw)
    out = simulate(world, twin, start, 3.0, 0.05, np.random.default_rng(7), engine="compiled", **kw)
    err = np.abs(out.poses - ref.poses).max()
    post = np.abs(out.state.ctrl_state.log_posterior - ref.state.ctrl_state.log_posterior)
    scale = np.abs(ref.state.ctrl_state.log_posterior).max()
    if planted:
        assert err > 1e-3
    else:
        assert err <= 1e-9
        assert np.all(np.abs(out.wheel_speeds - ref.wheel_speeds) <= 1e-9)
        assert post.max() <= 1e-9 * scale


def test_compiled_seeker_keeps_stopped_vehicles_memory() -> None:
    """With terminate, a stopped vehicle's memory stays as it was (the twin updates its
    own buffer in place, so the step is handed a copy): equal to the numpy engine's."""
    world = World(vehicle=VehicleParams(v_max=4.0))
    seeker = BayesSeeker.for_world(world, grid=17)
    start = np.tile([-2.0, 1.0, 2.5], (6, 1))  # heading away: lost at once
    kw = dict(sigma=0.1, record=False, terminate=True)
    ref = simulate(world, seeker, start, 1.0, 0.05, np.random.default_rng(3), engine="numpy", **kw)
    out = simulate(world, seeker, start, 1.0, 0.05, np.random.default_rng(3), **kw)
    assert ref.state.lost.all()
    for a, b in zip(tree.leaves(out.state.ctrl_state), tree.leaves(ref.state.ctrl_state)):
        assert np.allclose(a, b, rtol=1e-9, atol=1e-9)

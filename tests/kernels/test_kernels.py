"""The compiled kernels against the numpy reference."""

import numpy as np
import pytest

from bvphys import kernels
from bvphys.kernels import rbfpoly
from bvphys.kernels import scalar as fast
from bvphys.model.controllers import LinearController, RBFBatch, RBFController
from bvphys.model.filters import SensorFilter
from bvphys.model.stimulus import Source, Stimulus
from bvphys.model.world import World
from bvphys.sim.rollout import simulate


def perturbed_rbf(seed=0, scale=0.3):
    base = RBFController.fit_line()
    rng = np.random.default_rng(seed)
    return base.with_weights(base.weights_array + rng.normal(0, scale, base.n))


def test_rbf_recurrence_matches_the_direct_sum():
    c = perturbed_rbf()
    _, cp = fast.controller_code(c)
    s = np.linspace(-3, 9, 2001)
    got = fast.rbf_values(cp, s)
    np.testing.assert_allclose(got[:, 0], c.F(s), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(got[:, 1], c.dF(s), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got[:, 2], c.d2F(s), rtol=1e-12, atol=1e-11)


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
@pytest.mark.parametrize("ctrl", [LinearController(), perturbed_rbf(1)])
@pytest.mark.parametrize("terminate", [False, True])
def test_numba_engine_agrees_with_numpy(backend, ctrl, terminate):
    """Every pose to 1e-9 over the Table II start and sigma = 0.05, 8 s; training-style
    episodes (terminate) too. (The dynamics amplify rounding differences: over long
    roaming runs at high noise they can grow to ~1e-8, still far below anything measured.)"""
    rng = np.random.default_rng(0)
    b = 300
    p0 = np.column_stack([rng.uniform(-3, 3, b), rng.uniform(-3, 3, b), rng.uniform(-3, 3, b)])
    if not terminate:
        p0 = np.tile([-2.8, 1.2, 0.0], (b, 1))
    kw = dict(backend=backend, sigma=0.05, terminate=terminate)
    a = simulate(World(), ctrl, p0, 8.0, 0.05, np.random.default_rng(5), engine="numpy", **kw)
    f = simulate(World(), ctrl, p0, 8.0, 0.05, np.random.default_rng(5), engine="compiled", **kw)
    np.testing.assert_allclose(f.poses, a.poses, atol=1e-9, rtol=0)
    np.testing.assert_array_equal(f.alive, a.alive)
    np.testing.assert_array_equal(f.lost, a.lost)
    np.testing.assert_allclose(f.returns, a.returns, atol=1e-9, rtol=0)
    np.testing.assert_allclose(f.readings, a.readings, atol=1e-9, rtol=0)
    np.testing.assert_allclose(f.wheel_speeds, a.wheel_speeds, atol=1e-9, rtol=0)


def test_threads_do_not_change_numbers():
    ctrl = perturbed_rbf(2)
    p0 = np.tile([-2.8, 0.0, 0.0], (1000, 1))
    one = simulate(
        World(),
        ctrl,
        p0,
        4.0,
        0.05,
        np.random.default_rng(1),
        sigma=0.1,
        engine="compiled",
        threads=1,
    )
    two = simulate(
        World(),
        ctrl,
        p0,
        4.0,
        0.05,
        np.random.default_rng(1),
        sigma=0.1,
        engine="compiled",
        threads=2,
    )
    np.testing.assert_array_equal(one.poses, two.poses)


def test_rbf_polynomial_form_matches_the_direct_sum():
    """F, F', F'' of the SIMD kernels' polynomial form (simd module docstring) against
    eq. (6) summed directly, over readings far beyond the centres on both sides."""
    c = perturbed_rbf(3)
    kind, sc, cf = rbfpoly.rbf_poly(c)
    assert kind == rbfpoly.RBF
    s = np.linspace(-4, 10, 4001)
    got = rbfpoly.rbf_values(sc, cf, s)
    scale = np.abs(c.weights_array).max()
    np.testing.assert_allclose(got[:, 0], c.F(s), rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(got[:, 1], c.dF(s), rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(got[:, 2], c.d2F(s), rtol=0, atol=1e-11 * scale)
    # far outside, where the clamp acts, F is ~0 in both
    far = np.array([-40.0, 60.0, 1e6])
    assert np.all(np.abs(rbfpoly.rbf_values(sc, cf, far)) < 1e-25)


def test_simd_kernels_take_the_common_case_only():
    """One source and a line or uniform-centre RBF: SIMD; otherwise the scalar kernels."""

    def make(stim, ctrl):
        return kernels.plan("kinematic", World(stimulus=stim), ctrl, np.zeros(1), 0.05, True)

    assert make(Stimulus(), LinearController()).vectorised
    assert make(Stimulus(), perturbed_rbf()).vectorised
    two = Stimulus((Source(), Source(centre=(2.0, 0.0))))
    assert not make(two, perturbed_rbf()).vectorised
    uneven = RBFController(centres=(0.0, 1.0, 3.0), width=0.4, weights=(1.0, 1.0, 1.0))
    assert rbfpoly.rbf_poly(uneven) is None


def rbf_batch(b, seed=4, n=11):
    base = RBFController.fit_line(n)
    rng = np.random.default_rng(seed)
    return RBFBatch.stack(base, base.weights_array + rng.normal(0, 0.3, (b, base.n)))


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
@pytest.mark.parametrize("ctrl", ["line", "rbf", "batch", "rbf21", "batch16"])
@pytest.mark.parametrize("terminate", [False, True])
def test_simd_kernels_agree_with_numpy(backend, ctrl, terminate):
    """Unrecorded runs (the SIMD kernels): final poses, returns and flags to 1e-9 over
    8 s at sigma = 0.05 from random starts (terminate) or the Table II start, with a
    batch that is not a multiple of the vector width; 21 and 16 centres take the long
    Horner loop (rbfpoly.NMAX terms), 11 the short one. The wide perturbed controllers
    roam more and amplify rounding faster (the worst of 301 vehicles: 3e-13 after 1 s,
    growing about tenfold a second), so they run 2 s; a wrong coefficient or term would
    be off by far more than 1e-9 within the first steps. (As for the scalar kernels, the
    roaming dynamics amplify rounding: larger batches at higher noise reach 1e-9 to 1e-7
    in the worst vehicle, with both kernels.)"""
    rng = np.random.default_rng(0)
    b = 301
    p0 = np.column_stack([rng.uniform(-3, 3, b), rng.uniform(-3, 3, b), rng.uniform(-3, 3, b)])
    if not terminate:
        p0 = np.tile([-2.8, 1.2, 0.0], (b, 1))
    wide = RBFController.fit_line(21)
    c = {
        "line": LinearController(),
        "rbf": perturbed_rbf(1),
        "batch": rbf_batch(b),
        "rbf21": wide.with_weights(wide.weights_array + np.linspace(-0.3, 0.3, 21)),
        "batch16": rbf_batch(b, n=16),
    }[ctrl]
    assert kernels.plan(backend, World(), c, np.zeros(1), 0.05, True).vectorised
    sig = np.linspace(0.04, 0.06, b)
    kw = dict(backend=backend, sigma=sig, terminate=terminate, record=False)
    t_f = 2.0 if ctrl in ("rbf21", "batch16") else 8.0
    a = simulate(World(), c, p0, t_f, 0.05, np.random.default_rng(5), engine="numpy", **kw)
    f = simulate(World(), c, p0, t_f, 0.05, np.random.default_rng(5), engine="compiled", **kw)
    np.testing.assert_allclose(f.poses, a.poses, atol=1e-9, rtol=0)
    np.testing.assert_array_equal(f.alive, a.alive)
    np.testing.assert_array_equal(f.lost, a.lost)
    np.testing.assert_allclose(f.returns, a.returns, atol=1e-9, rtol=0)


def test_simd_threads_do_not_change_numbers():
    ctrl = perturbed_rbf(2)
    p0 = np.tile([-2.8, 0.0, 0.0], (3000, 1))  # several chunks
    kw = dict(sigma=0.1, engine="compiled", record=False)
    one = simulate(World(), ctrl, p0, 4.0, 0.05, np.random.default_rng(1), threads=1, **kw)
    for threads in (2, 3):  # noise drawn ahead; with 3 also the chunks in parallel
        many = simulate(
            World(), ctrl, p0, 4.0, 0.05, np.random.default_rng(1), threads=threads, **kw
        )
        np.testing.assert_array_equal(one.poses, many.poses)
        np.testing.assert_array_equal(one.returns, many.returns)


def test_forced_vector_width_remarks_are_dropped_from_stderr(capfd):
    """What LLVM prints while the kernels compile at a forced width: its "remark:" lines
    are dropped, anything else still reaches stderr."""
    import os

    from bvphys.kernels import simd

    with simd._vector_width(simd.VECTOR_WIDTH):
        os.write(2, b"remark: <unknown>:0:0: loop not vectorized\n")
        os.write(2, b"a real warning\n")
    err = capfd.readouterr().err
    assert "a real warning" in err
    assert "remark:" not in err


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
@pytest.mark.parametrize("record", [False, True])
def test_scalar_kernels_agree_with_numpy(backend, record):
    """What the SIMD kernels do not take (two sources) runs in the scalar kernels: the
    same 1e-9 agreement."""
    world = World(stimulus=Stimulus((Source(), Source(centre=(3.0, 1.0), g0=2.0))))
    ctrl = perturbed_rbf(6)
    assert not kernels.plan(backend, world, ctrl, np.zeros(1), 0.05, True).vectorised
    rng = np.random.default_rng(2)
    b = 200
    p0 = np.column_stack([rng.uniform(-3, 3, b), rng.uniform(-3, 3, b), rng.uniform(-3, 3, b)])
    kw = dict(backend=backend, sigma=0.05, terminate=True, record=record)
    a = simulate(world, ctrl, p0, 8.0, 0.05, np.random.default_rng(5), engine="numpy", **kw)
    f = simulate(world, ctrl, p0, 8.0, 0.05, np.random.default_rng(5), engine="compiled", **kw)
    np.testing.assert_allclose(f.poses, a.poses, atol=1e-9, rtol=0)
    np.testing.assert_array_equal(f.lost, a.lost)
    np.testing.assert_allclose(f.returns, a.returns, atol=1e-9, rtol=0)


def test_recording_does_not_change_numbers():
    """The same kernel runs with and without a recorded path: bit-identical ends."""
    rng = np.random.default_rng(0)
    p0 = np.column_stack(
        [rng.uniform(-3, 3, 500), rng.uniform(-3, 3, 500), rng.uniform(-3, 3, 500)]
    )
    for terminate in (False, True):
        kw = dict(sigma=0.08, engine="compiled", terminate=terminate)
        full = simulate(World(), rbf_batch(500), p0, 6.0, 0.05, np.random.default_rng(3), **kw)
        end = simulate(
            World(), rbf_batch(500), p0, 6.0, 0.05, np.random.default_rng(3), record=False, **kw
        )
        np.testing.assert_array_equal(full.final_poses, end.final_poses)
        np.testing.assert_array_equal(full.returns, end.returns)
        np.testing.assert_array_equal(full.lost, end.lost)


_FILTER_BASE = RBFController.fit_line(line=LinearController(a=0.3))
FILTERED = {
    "line": LinearController(a=0.3, filter=SensorFilter(0.8)),
    "rbf": RBFController(
        _FILTER_BASE.centres, _FILTER_BASE.width, _FILTER_BASE.weights, filter=SensorFilter(0.6)
    ),
    "batch": RBFBatch.stack(
        _FILTER_BASE,
        np.tile(_FILTER_BASE.weights_array, (300, 1)) * np.linspace(0.8, 1.2, 300)[:, None],
        np.linspace(0.3, 1.5, 300),
    ),
}


@pytest.mark.parametrize("record", [False, True])
@pytest.mark.parametrize("terminate", [False, True])
@pytest.mark.parametrize("backend", ["kinematic", "sde"])
@pytest.mark.parametrize("name", list(FILTERED))
def test_filtered_kernels_agree_with_numpy(name, backend, terminate, record):
    """The SIMD kernels keep the sensor filter (issue 17): poses, returns, the final
    filter state (frozen with a stopped vehicle) and the recorded wheels agree with the
    numpy reference to 1e-9, with a tau per vehicle in a batch too."""
    p0 = np.tile([-2.8, 1.2, 0.0], (300, 1))
    kw = dict(sigma=0.1, backend=backend, terminate=terminate, record=record)
    a = simulate(
        World(), FILTERED[name], p0, 8.0, 0.05, np.random.default_rng(1), engine="numpy", **kw
    )
    b = simulate(
        World(), FILTERED[name], p0, 8.0, 0.05, np.random.default_rng(1), engine="compiled", **kw
    )
    np.testing.assert_allclose(b.poses, a.poses, atol=1e-9, rtol=0)
    np.testing.assert_allclose(
        b.state.ctrl_state.values, a.state.ctrl_state.values, atol=1e-9, rtol=0
    )
    np.testing.assert_allclose(b.returns, a.returns, atol=1e-9, rtol=0)
    np.testing.assert_array_equal(b.lost, a.lost)
    if record:
        np.testing.assert_allclose(b.wheel_speeds, a.wheel_speeds, atol=1e-9, rtol=0)


def test_a_planted_filter_error_in_the_kernels_would_be_caught():
    """Twin of the test above: the kernels with another tau than the reference differ
    far beyond its 1e-9 (the comparison can fail)."""
    p0 = np.tile([-2.8, 1.2, 0.0], (300, 1))
    a = simulate(
        World(),
        FILTERED["line"],
        p0,
        8.0,
        0.05,
        np.random.default_rng(1),
        sigma=0.1,
        engine="numpy",
        record=False,
    )
    wrong = LinearController(a=0.3, filter=SensorFilter(0.88))
    b = simulate(
        World(),
        wrong,
        p0,
        8.0,
        0.05,
        np.random.default_rng(1),
        sigma=0.1,
        engine="compiled",
        record=False,
    )
    assert np.abs(b.final_poses - a.final_poses).max() > 1e-3


def test_filtered_runs_the_kernels_cannot_take_fall_back_to_numpy():
    """A raw-started filter and a world of two sources run on the numpy engine under
    ``auto`` (with the compiled twin of the step noise, a few ulp from numpy's: the
    poses to 1e-12); ``engine="compiled"`` says it cannot."""
    from bvphys.errors import BvphysError
    from bvphys.model.stimulus import Source, Stimulus

    raw = LinearController(a=0.3, filter=SensorFilter(0.8, start="raw"))
    two = World(stimulus=Stimulus((Source(), Source(centre=(1.0, 0.0)))))
    p0 = np.tile([-2.8, 1.2, 0.0], (50, 1))
    for world, ctrl in ((World(), raw), (two, FILTERED["line"])):
        auto = simulate(world, ctrl, p0, 2.0, 0.05, np.random.default_rng(0), sigma=0.1)
        ref = simulate(
            world, ctrl, p0, 2.0, 0.05, np.random.default_rng(0), sigma=0.1, engine="numpy"
        )
        np.testing.assert_allclose(auto.poses, ref.poses, rtol=0, atol=1e-12)
        with pytest.raises(BvphysError, match="kernels do not support"):
            simulate(world, ctrl, p0, 2.0, 0.05, np.random.default_rng(0), engine="compiled")


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
def test_the_reward_while_stopped_agrees_with_numpy(backend):
    """``reward_moving_only=False`` (eq. 11's reward at every step, not only while the
    wheels turn): the kernels' returns are the numpy reference's, and differ from the
    default's."""
    p0 = np.tile([-2.8, 1.2, 0.0], (200, 1))
    kw = dict(backend=backend, sigma=0.05, terminate=True, reward_moving_only=False)
    a = simulate(
        World(), perturbed_rbf(1), p0, 4.0, 0.05, np.random.default_rng(5), engine="numpy", **kw
    )
    f = simulate(
        World(), perturbed_rbf(1), p0, 4.0, 0.05, np.random.default_rng(5), engine="compiled", **kw
    )
    np.testing.assert_allclose(f.returns, a.returns, atol=1e-9, rtol=0)
    kw["reward_moving_only"] = True
    d = simulate(
        World(), perturbed_rbf(1), p0, 4.0, 0.05, np.random.default_rng(5), engine="numpy", **kw
    )
    assert np.abs(d.returns - a.returns).max() > 1e-6


def test_a_filter_on_an_rbf_the_simd_form_cannot_hold_runs_numpy():
    """Found by the differential tests (issue 35): a filtered RBF whose polynomial form
    the SIMD kernels cannot hold (narrow Gaussians, m kappa > MK_MAX) ran in the scalar
    kernels, which have no filter: the filter was dropped (poses 2-7 apart after 1 s).
    Now ``compiled`` refuses it and ``auto`` runs numpy, equal to 1e-9."""
    from bvphys.errors import BvphysError

    narrow = RBFController(tuple(np.linspace(0, 6, 5)), 0.25, (3.0, 2.0, 1.0, 0.0, -1.0))
    filt = RBFController(narrow.centres, narrow.width, narrow.weights, filter=SensorFilter(1.0))
    assert rbfpoly.rbf_poly(filt) is None
    p0 = np.tile([-2.8, 1.2, 0.0], (3, 1))
    kw = dict(sigma=0.1, record=False)
    ref = simulate(World(), filt, p0, 1.0, 0.05, np.random.default_rng(0), engine="numpy", **kw)
    auto = simulate(World(), filt, p0, 1.0, 0.05, np.random.default_rng(0), engine="auto", **kw)
    np.testing.assert_allclose(auto.poses, ref.poses, atol=1e-9, rtol=0)
    with pytest.raises(BvphysError, match="do not support"):
        simulate(World(), filt, p0, 1.0, 0.05, np.random.default_rng(0), engine="compiled", **kw)
    with pytest.raises(ValueError, match="SIMD kernels only"):
        kernels.plan("kinematic", World(), filt, np.zeros(3), 0.05, False, gains=np.full(3, 0.05))
    # the twin: what the scalar kernels ran, the unfiltered F, is far from the reference
    dropped = simulate(
        World(), narrow, p0, 1.0, 0.05, np.random.default_rng(0), engine="compiled", **kw
    )
    assert np.abs(dropped.final_poses - ref.final_poses).max() > 1e-3


GENERAL = {
    "one source": Stimulus(
        (Source(centre=(0.4, -0.3), g0=3.5, eta=0.8, A=((1.6, 0.5), (0.5, 0.7))),)
    ),
    "two sources": Stimulus(
        (
            Source(centre=(0.4, -0.3), g0=3.5, eta=0.8, A=((1.6, 0.5), (0.5, 0.7))),
            Source(centre=(-1.5, 1.0), g0=1.5, eta=1.5, A=((0.8, -0.3), (-0.3, 1.2))),
        )
    ),
}


@pytest.mark.parametrize("noise", ["affine", "proportional"])
@pytest.mark.parametrize("stimulus", list(GENERAL))
@pytest.mark.parametrize("backend", ["kinematic", "sde"])
@pytest.mark.parametrize("ctrl", ["line", "rbf", "rbf21", "batch16"])
def test_kernels_agree_with_numpy_in_a_general_world(ctrl, backend, stimulus, noise):
    """Issue 35: beyond ``World()`` (constant noise, A = I at the origin): a shifted,
    anisotropic source with off-diagonal A (one: the SIMD kernels; two: the scalar
    ones), noise whose intensity grows with the reading (the sde step's noise-slope
    terms), 21 and 16 centres (the long Horner loop). 2 s from the Table II start,
    sigma 0.05-0.06, every pose to the issue's 1e-9. Deterministic (fixed draws); the
    engines were 3e-15 to 6e-11 apart over the 32 cases, while a 1e-8 start difference
    grows 8- to 2e4-fold in the reference itself (the worst vehicle of the perturbed
    16-centre batch, sde): what is measured is the kernels, not the conditioning."""
    from bvphys.model.params import NoiseParams

    world = World(
        stimulus=GENERAL[stimulus],
        noise=NoiseParams(form=noise, offset=0.6, slope=0.3),
    )
    b = 61
    wide = RBFController.fit_line(21)
    c = {
        "line": LinearController(a=0.8, s0=3.5),
        "rbf": perturbed_rbf(3),
        "rbf21": wide.with_weights(wide.weights_array + np.linspace(-0.3, 0.3, 21)),
        "batch16": rbf_batch(b, n=16),
    }[ctrl]
    p0 = np.tile([-2.8, 1.2, 0.0], (b, 1))
    kw = dict(backend=backend, sigma=np.linspace(0.05, 0.06, b), record=False)
    a = simulate(world, c, p0, 2.0, 0.05, np.random.default_rng(2), engine="numpy", **kw)
    f = simulate(world, c, p0, 2.0, 0.05, np.random.default_rng(2), engine="compiled", **kw)
    np.testing.assert_allclose(f.poses, a.poses, atol=1e-9, rtol=0)
    np.testing.assert_allclose(f.returns, a.returns, atol=1e-9, rtol=0)
    np.testing.assert_array_equal(f.lost, a.lost)

"""The compiled kernels against the numpy reference over the model's input space
(issue 35): property-based differential tests.

Hypothesis draws a world (one to three sources, each shifted, with its own g0, eta and
an anisotropic ``A`` with off-diagonal terms; constant, proportional or affine noise;
the sensor separation and the wheelbase), a controller with a compiled twin (a line; an
RBF with 3 to 24 evenly spaced centres, so both Horner loops; a batch of RBF rows, one
per vehicle; each of these with a sensor filter in a one-source world; the Bayesian
seeker, whose posterior update is compiled; the recurrent vehicle, whose network is),
the backend (kinematic, sde), a per-vehicle
noise intensity, shared noise columns (common random numbers), recorded or not,
``terminate`` on or off, one or two threads, the step and the length of the run. The
same run on ``engine="numpy"`` and on ``engine="compiled"`` must agree at 1e-9 in every
pose (and the reward, the flags, the readings and wheels where recorded, a filter's
state). Runs are short (at most 40 steps): the roaming dynamics amplify rounding about
tenfold a second (``test_kernels.py``), which keeps the kernels' legitimate difference
(a few ulp per step) near 1e-12, while any wrong term is off by far more than 1e-9 from
the first step on (the planted twins in ``test_planted_kernels.py``).

Deterministic: ``derandomize=True`` draws the same examples every run (no database), so
there is no false-alarm rate to state; 200 examples per property in the default run,
2000 under ``pytest -m slow``. The kernel pass of ``.ci/mutation`` runs the kernels'
source as Python (``NUMBA_DISABLE_JIT=1``), a hundred times slower: there each property
draws a tenth of its examples (the first ones of the same derandomized sequence), so that
a surviving kernel mutant costs seconds, not minutes.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from bvphys.errors import BvphysError
from bvphys.kernels.runner import supported
from bvphys.model.controllers import LinearController, RBFBatch, RBFController
from bvphys.model.filters import SensorFilter, has_filter
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.recurrent import RecurrentController
from bvphys.model.seeker import BayesSeeker
from bvphys.model.stimulus import Source, Stimulus
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

TOL = 1e-9
#: a tenth of the examples when the kernels run as Python (the kernel mutation pass)
SCALE = 10 if os.environ.get("NUMBA_DISABLE_JIT") == "1" else 1


def examples(n: int) -> int:
    """``n`` examples, or a tenth of them (at least 5) when the kernels run as Python."""
    return max(n // SCALE, 5)


FAST = settings(
    max_examples=examples(200),
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
MANY = settings(FAST, max_examples=examples(2000))

floats = st.floats


@st.composite
def sources(draw: Any) -> Source:
    a11 = draw(floats(0.3, 3.0))
    a22 = draw(floats(0.3, 3.0))
    a12 = draw(floats(-0.9, 0.9)) * float(np.sqrt(a11 * a22))  # positive definite
    return Source(
        centre=(draw(floats(-1.5, 1.5)), draw(floats(-1.5, 1.5))),
        g0=draw(floats(1.0, 8.0)),
        eta=draw(floats(0.2, 3.0)),
        A=((a11, a12), (a12, a22)),
    )


@st.composite
def worlds(draw: Any, one_source: bool = False) -> World:
    k = 1 if one_source else draw(st.integers(1, 3))
    form = draw(st.sampled_from(["constant", "proportional", "affine"]))
    noise = NoiseParams(form=form, offset=draw(floats(0.2, 2.0)), slope=draw(floats(0.0, 0.6)))
    veh = VehicleParams(delta=draw(floats(0.05, 0.2)), wheelbase=draw(floats(0.02, 0.1)))
    return World(
        stimulus=Stimulus(tuple(draw(sources()) for _ in range(k))), vehicle=veh, noise=noise
    )


def _rbf(draw: Any, filtered: bool) -> RBFController:
    n = draw(st.integers(3, 24))
    lo = draw(floats(-1.0, 1.0))
    hi = lo + draw(floats(3.0, 9.0))
    weights = draw(st.lists(floats(-3.0, 5.0), min_size=n, max_size=n))
    filt = SensorFilter(draw(floats(0.1, 2.0))) if filtered else None
    return RBFController(
        tuple(np.linspace(lo, hi, n)), draw(floats(0.2, 2.0)), tuple(weights), filter=filt
    )


@st.composite
def connections(draw: Any, b: int, filtered: bool) -> Any:
    """A line, an RBF or a batch of RBF rows (``b`` of them), filtered or not."""
    kind = draw(st.sampled_from(["line", "rbf", "batch"]))
    if kind == "line":
        filt = SensorFilter(draw(floats(0.1, 2.0))) if filtered else None
        return LinearController(a=draw(floats(0.2, 3.0)), s0=draw(floats(1.0, 6.0)), filter=filt)
    base = _rbf(draw, filtered)
    if kind == "rbf":
        return base
    rows = np.asarray(base.weights) + np.linspace(-0.5, 0.5, b)[:, None] * draw(floats(0.0, 1.0))
    taus = np.linspace(0.2, 1.5, b) if filtered else None
    return RBFBatch.stack(base, rows, taus)


@st.composite
def runs(draw: Any) -> dict[str, Any]:
    """The run options every property shares: the batch, its starts, noise, flags."""
    b = draw(st.integers(1, 24))
    poses = np.column_stack(
        [
            draw(st.lists(floats(-3.0, 3.0), min_size=b, max_size=b)),
            draw(st.lists(floats(-3.0, 3.0), min_size=b, max_size=b)),
            draw(st.lists(floats(-np.pi, np.pi), min_size=b, max_size=b)),
        ]
    )
    h = draw(st.sampled_from([0.02, 0.05, 0.1]))
    shared = draw(st.booleans())
    return dict(
        b=b,
        poses=poses,
        h=h,
        steps=draw(st.integers(2, 40)),
        sigma=np.asarray(draw(st.lists(floats(0.0, 0.3), min_size=b, max_size=b))),
        noise_index=np.arange(b) // 2 if shared else None,
        record=draw(st.booleans()),
        terminate=draw(st.booleans()),
        threads=draw(st.sampled_from([1, 2])),
        seed=draw(st.integers(0, 2**32 - 1)),
        backend=draw(st.sampled_from(["kinematic", "sde"])),
    )


#: Start-pose perturbation (length units, radians) that measures a run's conditioning.
DELTA = 1e-8
#: Runs whose growth exceeds this are chaotic (their rounding grows past 1e-10 relative
#: within the run, and saturates: the finite-difference growth then understates it):
#: no comparison at a fixed allowance can be made there, and they are left out.
G_MAX = 1e4
#: What the kernels and numpy may round differently in one step, relative to the
#: values' size: about 100 floating-point operations per pose update, each rounded
#: within one epsilon (2.2e-16).
EPS_STEP = 100 * float(np.finfo(np.float64).eps)


def _both(world: World, ctrl: Any, r: dict[str, Any], backend: str | None = None) -> tuple:
    """``(numpy run, compiled run, allowance)``. Where the kernels do not take the case (a
    filter with an F their polynomial form cannot hold: the scalar kernels have no
    filter) ``compiled`` must refuse it and ``auto`` run numpy.

    The allowance is 1e-9 plus what the run's own conditioning makes of a step's
    rounding: a second numpy run from starts moved by DELTA gives the growth G (how far
    apart the ends are, per unit of start difference, at least 1); rounding of
    EPS_STEP x max(1, |pose|) at each of the n steps, each grown at most G-fold, adds
    ``n G EPS_STEP max(1, |pose|)``. From the paper's Table II start (sigma 0.1, 40
    steps) G is 8 (kinematic, line) to 46 (sde, RBF), which adds 1e-10 to 5e-10; a
    vehicle spinning by a source with narrow Gaussians (found: a heading of 52 after 9
    sde steps, 1.2e-7 from numpy) has G = 2e9, three spinning sources' sde run 20 steps
    of 0.1 G = 4e6 (the two engines 1e-14 apart for 4 steps, then tenfold a step): such
    runs are chaotic, their numbers rounding, and above G_MAX they are left out
    (``--hypothesis-show-statistics`` says how many and how many keep an allowance
    below 2e-9); a wrong term is off by O(h) from the first step in all of them."""
    kw = dict(
        backend=backend or r["backend"],
        sigma=r["sigma"],
        terminate=r["terminate"],
        record=r["record"],
        threads=r["threads"],
        noise_index=r["noise_index"],
    )
    t_f, h, seed, p0 = r["steps"] * r["h"], r["h"], r["seed"], r["poses"]

    def run(engine: str, poses: Any = p0) -> Any:
        return simulate(
            world, ctrl, poses, t_f, h, np.random.default_rng(seed), engine=engine, **kw
        )

    a = run("numpy")
    try:
        f = run("compiled")
        event("compiled")
    except BvphysError as exc:
        assert "compiled kernels do not support" in str(exc)
        assert has_filter(ctrl) and not supported(ctrl, world)
        f = run("auto")
        event("numpy under auto")
    moved = run("numpy", p0 + DELTA)
    growth = max(1.0, float(np.abs(moved.final_poses - a.final_poses).max()) / DELTA)
    if growth > G_MAX:  # chaotic: rounding itself is amplified past any fixed allowance
        event("chaotic run: left out")
        assume(False)
    size = max(1.0, float(np.abs(a.poses).max()))
    allow = TOL + r["steps"] * growth * EPS_STEP * size
    event(f"allowance {'1e-9' if allow < 2 * TOL else 'above 2e-9'}")
    return a, f, allow


def agree(a: Any, f: Any, record: bool, allow: float) -> None:
    """Every pose to ``allow`` (:func:`_both`), the reward and the readings / wheels
    (recorded) to 1e-9 or ``allow``; the flags equal."""
    np.testing.assert_allclose(f.poses, a.poses, atol=allow, rtol=0)
    np.testing.assert_array_equal(f.alive, a.alive)
    np.testing.assert_array_equal(f.lost, a.lost)
    np.testing.assert_allclose(f.returns, a.returns, atol=allow, rtol=0)
    if record:
        np.testing.assert_allclose(f.readings, a.readings, atol=allow, rtol=0)
        np.testing.assert_allclose(f.wheel_speeds, a.wheel_speeds, atol=allow, rtol=0)


def _memoryless(data: Any) -> None:
    r = data.draw(runs())
    world = data.draw(worlds())
    ctrl = data.draw(connections(r["b"], filtered=False))
    a, f, allow = _both(world, ctrl, r)
    agree(a, f, r["record"], allow)


def _filtered(data: Any) -> None:
    r = data.draw(runs())
    world = data.draw(worlds(one_source=True))
    ctrl = data.draw(connections(r["b"], filtered=True))
    a, f, allow = _both(world, ctrl, r)
    agree(a, f, r["record"], allow)
    assert (a.state.ctrl_state is None) == (f.state.ctrl_state is None)  # tau <= h: none
    if a.state.ctrl_state is not None:
        fv, av = f.state.ctrl_state.values, a.state.ctrl_state.values
        np.testing.assert_allclose(fv, av, atol=allow, rtol=0)


@given(st.data())
@FAST
def test_memoryless_controllers_run_the_same_compiled(data: Any) -> None:
    _memoryless(data)


@given(st.data())
@FAST
def test_filtered_controllers_run_the_same_compiled(data: Any) -> None:
    _filtered(data)


@pytest.mark.slow
@given(st.data())
@MANY
def test_memoryless_controllers_run_the_same_compiled_many(data: Any) -> None:
    _memoryless(data)


@pytest.mark.slow
@given(st.data())
@MANY
def test_filtered_controllers_run_the_same_compiled_many(data: Any) -> None:
    _filtered(data)


@given(st.data())
@settings(FAST, max_examples=examples(60))
def test_the_seekers_compiled_update_runs_the_same(data: Any) -> None:
    """The seeker's compiled posterior update (60 examples: each builds a posterior of
    grid^2 hypotheses per vehicle; the slow tier 600)."""
    _seeker(data)


@pytest.mark.slow
@given(st.data())
@settings(FAST, max_examples=examples(600))
def test_the_seekers_compiled_update_runs_the_same_many(data: Any) -> None:
    _seeker(data)


def _seeker(data: Any) -> None:
    r = data.draw(runs())
    r["steps"] = min(r["steps"], 20)  # the posterior's feedback amplifies sums' order
    # sigma >= 0.01: noise-free readings at a source's exact centre leave a symmetric
    # posterior whose mean is the vehicle's own position to rounding, and the heading
    # towards it atan2 of rounding (any order of summation another direction): a
    # discontinuity of the seeker, not of its twin (1e-14 apart with sigma 1e-3 there)
    r["sigma"] = np.maximum(r["sigma"], 0.01)
    world = data.draw(worlds(one_source=True))
    world = World(
        stimulus=world.stimulus,
        vehicle=VehicleParams(world.vehicle.delta, world.vehicle.wheelbase, v_max=4.0),
        noise=world.noise,
    )
    seeker = BayesSeeker.for_world(world, grid=data.draw(st.integers(5, 21)))
    a, f, allow = _both(world, seeker, r, backend="kinematic")
    agree(a, f, r["record"], allow)


@given(st.data())
@FAST
def test_the_recurrent_vehicles_compiled_step_runs_the_same(data: Any) -> None:
    """The recurrent vehicle's compiled step (`bvphys.kernels.recurrent`): any world,
    1-12 units, 1-3 integrators, with or without feedback, one network or a row each
    (the slow tier 2000)."""
    _recurrent(data)


@pytest.mark.slow
@given(st.data())
@MANY
def test_the_recurrent_vehicles_compiled_step_runs_the_same_many(data: Any) -> None:
    _recurrent(data)


def _recurrent(data: Any) -> None:
    r = data.draw(runs())
    world = data.draw(worlds())
    top = data.draw(st.sampled_from([4.0, None]))
    veh = world.vehicle
    world = World(
        stimulus=world.stimulus,
        vehicle=VehicleParams(veh.delta, veh.wheelbase, v_max=top),
        noise=world.noise,
    )
    ctrl: Any = RecurrentController.for_world(
        world,
        hidden=data.draw(st.integers(1, 12)),
        odd=data.draw(st.integers(1, 3)),
        feedback=data.draw(st.booleans()),
    )
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    ctrl = ctrl.with_theta(ctrl.theta + rng.normal(0.0, 0.5, ctrl.theta.size))
    if data.draw(st.booleans()):
        ctrl = ctrl.stack(ctrl.theta + rng.normal(0.0, 0.2, (r["b"], ctrl.theta.size)), 1)
    a, f, allow = _both(world, ctrl, r, backend="kinematic")
    agree(a, f, r["record"], allow)


@given(st.data())
@settings(FAST, max_examples=examples(60))
def test_what_the_kernels_cannot_take_runs_numpy_under_auto(data: Any) -> None:
    """An RBF with unevenly spaced centres has no compiled twin: ``auto`` runs the
    numpy loop (to the compiled step noise's few ulp) and ``compiled`` refuses it."""
    r = data.draw(runs())
    world = data.draw(worlds())
    n = data.draw(st.integers(3, 15))
    gaps = data.draw(st.lists(floats(0.2, 2.0), min_size=n - 1, max_size=n - 1))
    centres = tuple(np.concatenate([[0.0], np.cumsum(gaps)]))
    if np.allclose(np.diff(centres), np.diff(centres)[0]):
        centres = (*centres[:-1], centres[-1] + 0.5)
    ctrl = RBFController(centres, 1.0, tuple(np.linspace(3.0, -1.0, n)))
    kw = dict(backend=r["backend"], sigma=r["sigma"], record=r["record"], terminate=r["terminate"])
    t_f, h = r["steps"] * r["h"], r["h"]
    a = simulate(
        world, ctrl, r["poses"], t_f, h, np.random.default_rng(r["seed"]), engine="numpy", **kw
    )
    u = simulate(
        world, ctrl, r["poses"], t_f, h, np.random.default_rng(r["seed"]), engine="auto", **kw
    )
    agree(a, u, r["record"], TOL)
    with pytest.raises(BvphysError, match="compiled kernels do not support"):
        simulate(world, ctrl, r["poses"], t_f, h, np.random.default_rng(0), engine="compiled", **kw)

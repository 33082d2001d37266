"""One state, one step (issue 22): segments continue the state, the settling stream is its
own, backends refuse what they cannot model, ``init`` / ``step`` is what simulate runs.

Each test names the bug it guards against on e0987ed (the main before the issue) and
has a twin showing that the behaviour of that commit would be caught.
"""

import dataclasses

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.kernels import Record
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.filters import FilterState, SensorFilter
from bvphys.model.obstacles import Circle
from bvphys.model.sensors import true_readings
from bvphys.model.stimulus import Source, Stimulus
from bvphys.model.world import World
from bvphys.sim import loop
from bvphys.sim.backends import RunSpec, make_backend
from bvphys.sim.rollout import simulate
from bvphys.sim.state import SimState

H = 0.05
#: a start from which many vehicles lose the source within 4 s at sigma 0.3
START = np.array([-2.5, 0.8, 0.6])
FILTERED = LinearController(filter=SensorFilter(0.8))


def _segments(ctrl, backend, terminate, restart, engine="auto", n=300, seed=4):
    """8 s as 4 s + 4 s; ``restart``: the second segment starts afresh from the first's
    final poses (what e0987ed's segmented runs did: every segment began alive)."""
    rng = np.random.default_rng(seed)
    kw = dict(sigma=0.3, backend=backend, terminate=terminate, record=False, engine=engine)
    head = simulate(World(), ctrl, np.tile(START, (n, 1)), 4.0, H, rng, **kw)
    if restart:
        return simulate(World(), ctrl, head.final_poses, 4.0, H, rng, **kw)
    return simulate(World(), ctrl, None, 4.0, H, rng, state=head.state, **kw)


@pytest.mark.parametrize("engine", ["numpy", "auto"])
@pytest.mark.parametrize("backend", ["kinematic", "sde"])
def test_a_stopped_vehicle_stays_stopped_in_the_next_segment(backend, engine):
    """Bug: ``simulate`` started every segment with ``alive`` all true, so with
    ``terminate=True`` a vehicle stopped in one segment drove on in the next. Now the
    state carries ``alive``, ``lost`` and the reward: two segments equal one run, bit for
    bit (the noise is drawn step by step), and the restarted twin does not."""
    n, seed = 300, 4
    whole = simulate(
        World(),
        LinearController(),
        np.tile(START, (n, 1)),
        8.0,
        H,
        np.random.default_rng(seed),
        sigma=0.3,
        backend=backend,
        terminate=True,
        record=False,
        engine=engine,
    )
    stopped_early = ~whole.state.alive
    assert stopped_early.sum() > 30  # the test has vehicles to watch
    split = _segments(LinearController(), backend, True, False, engine)
    np.testing.assert_array_equal(split.final_poses, whole.final_poses)
    np.testing.assert_array_equal(split.state.alive, whole.state.alive)
    np.testing.assert_array_equal(split.returns, whole.returns)
    assert split.state.steps == whole.state.steps == 160
    twin = _segments(LinearController(), backend, True, True, engine)
    moved = np.abs(twin.final_poses - whole.final_poses).max(axis=1) > 1e-6
    assert moved.sum() > 10  # e0987ed's restart lets stopped vehicles drive again


def test_the_filter_start_does_not_use_the_step_noise():
    """Bug: the settled filter's start was drawn from the step-noise stream, so a
    filtered and an unfiltered run from one seed were one step out of line. Now it comes
    from a child stream: both runs see the same standard normals at every step (read
    back from their readings), and a run that took the start from the step stream (the
    twin, drawn by hand here) does not."""
    n, seed, sigma = 50, 7, 0.1
    p0 = np.tile(START, (n, 1))

    def eps_of(roll):
        s_true = true_readings(World().stimulus, roll.poses[:-1], 0.1)
        return (roll.readings - s_true) * np.sqrt(H) / sigma

    kw = dict(sigma=sigma, engine="numpy")
    plain = simulate(World(), LinearController(), p0, 2.0, H, np.random.default_rng(seed), **kw)
    filt = simulate(World(), FILTERED, p0, 2.0, H, np.random.default_rng(seed), **kw)
    np.testing.assert_allclose(eps_of(filt), eps_of(plain), atol=1e-9)
    rng = np.random.default_rng(seed)
    rng.standard_normal((n, 2))  # e0987ed: the settling draw came first
    shifted = simulate(World(), LinearController(), p0, 2.0, H, rng, **kw)
    assert np.abs(eps_of(shifted) - eps_of(plain)).max() > 1.0


def test_the_settling_draw_is_reproducible_and_its_own():
    """Same seed, same filter start; another seed, another start."""
    p0 = np.tile(START, (20, 1))
    a, b, c = (
        simulate(World(), FILTERED, p0, 0.05, H, np.random.default_rng(s), sigma=0.1)
        for s in (1, 1, 2)
    )
    np.testing.assert_array_equal(a.state.ctrl_state.values, b.state.ctrl_state.values)
    assert not np.allclose(a.state.ctrl_state.values, c.state.ctrl_state.values)


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
def test_backends_without_bodies_refuse_obstacles(backend):
    """Bug: kinematic and sde accepted a world with obstacles and drove through them."""
    world = World(obstacles=(Circle((1.0, 0.0), 0.3),))
    with pytest.raises(BvphysError, match="physics"):
        simulate(
            world, LinearController(), START, 1.0, H, np.random.default_rng(0), backend=backend
        )
    roll = simulate(
        world, LinearController(), START, 1.0, H, np.random.default_rng(0), backend="physics"
    )
    assert roll.final_poses.shape == (1, 3)


def test_simulate_is_init_then_step():
    """simulate is the backend's init and its step over the blocks, nothing else: the
    same numbers by hand, recorded, on the numpy engine."""
    ctrl = RBFController.fit_line()
    p0 = np.tile(START, (5, 1))
    roll = simulate(World(), ctrl, p0, 1.0, H, np.random.default_rng(3), sigma=0.1, engine="numpy")
    rng = np.random.default_rng(3)
    be = make_backend("kinematic", RunSpec(World(), ctrl, np.full(5, 0.1), H, engine="numpy"))
    state = be.init(p0, rng)
    rec = Record(
        np.empty((20, 5, 3)), np.empty((20, 5, 2)), np.empty((20, 5, 2)), np.empty((20, 5), bool)
    )
    state = be.step(state, 20, rec)
    np.testing.assert_array_equal(state.poses, roll.final_poses)
    np.testing.assert_array_equal(rec.poses, roll.poses[1:])
    np.testing.assert_array_equal(rec.wheels, roll.wheel_speeds)


def test_a_callers_state_is_never_changed():
    head = simulate(World(), FILTERED, np.tile(START, (8, 1)), 1.0, H, np.random.default_rng(0))
    before = head.state.copy()
    simulate(World(), FILTERED, None, 1.0, H, np.random.default_rng(1), state=head.state)
    np.testing.assert_array_equal(head.state.poses, before.poses)
    np.testing.assert_array_equal(head.state.ctrl_state.values, before.ctrl_state.values)


def test_bad_states_are_refused():
    head = simulate(World(), FILTERED, np.tile(START, (4, 1)), 1.0, H, np.random.default_rng(0))
    rng = np.random.default_rng(0)
    with pytest.raises(BvphysError, match="controller state must have 4 rows"):
        bad = SimState.start(np.zeros((4, 3)), FilterState(np.zeros((3, 2))))
        simulate(World(), FILTERED, None, 1.0, H, rng, state=bad)
    with pytest.raises(BvphysError, match="not both"):
        simulate(World(), FILTERED, np.zeros((4, 3)), 1.0, H, rng, state=head.state)
    with pytest.raises(BvphysError, match="poses"):
        simulate(World(), FILTERED, None, 1.0, H, rng)


@pytest.mark.parametrize(
    "make_seed",
    [lambda: 0, lambda: np.random.SeedSequence(0), lambda: [0], lambda: np.random.PCG64(0)],
    ids=["int", "SeedSequence", "list", "PCG64"],
)
def test_rng_takes_what_numpy_takes(make_seed):
    """Issue 26: ``simulate(..., rng=0)`` failed with an AttributeError; every random entry
    point takes what ``np.random.default_rng`` takes, with the same numbers. (The seed is
    built inside the test: a SeedSequence counts its spawned children and a PCG64 advances,
    so one shared at module level gave other numbers when the test ran twice in a
    process, as mutation testing runs it.)"""
    p0 = np.tile(START, (6, 1))
    ref = simulate(World(), FILTERED, p0, 1.0, H, np.random.default_rng(0), sigma=0.1)
    got = simulate(World(), FILTERED, p0, 1.0, H, make_seed(), sigma=0.1)
    np.testing.assert_array_equal(got.final_poses, ref.final_poses)
    np.testing.assert_array_equal(got.state.ctrl_state.values, ref.state.ctrl_state.values)


def test_a_generator_is_used_as_it_is():
    """A Generator is not copied: two calls on one generator draw on (the second run is
    not the first again)."""
    rng = np.random.default_rng(1)
    a = simulate(World(), LinearController(), START, 1.0, H, rng, sigma=0.1)
    b = simulate(World(), LinearController(), START, 1.0, H, rng, sigma=0.1)
    assert not np.array_equal(a.final_poses, b.final_poses)


def test_a_stopped_vehicle_keeps_its_state_when_the_step_writes_it_in_place():
    """A compiled twin may update the state it is handed in place (the seeker's kernel
    does): with ``terminate`` the block hands each step a copy, so a vehicle stopped
    before the block keeps its state exactly while a live one's changes. The step here
    adds 1 to its state in place; without the copy the stopped vehicle's state would
    grow by 1 a step (and the caller's array with it)."""
    poses = np.array([[-2.8, 0.0, 0.0], [-2.8, 0.5, 0.0]])  # both head for the source
    memory0 = np.array([[1.0, 2.0], [3.0, 4.0]])
    state = dataclasses.replace(
        SimState.start(poses, FilterState(memory0.copy())), alive=np.array([True, False])
    )
    given = state.ctrl_state.values.copy()

    def move(p, e, cs, space):
        cs.values[:] += 1.0  # in place
        return p + np.array([H, 0.0, 0.0]), np.full((2, 2), 1.0), np.ones((2, 2)), cs

    out = loop.block(World(), H, True, True, state, np.zeros((3, 2, 2)), move)
    np.testing.assert_array_equal(out.ctrl_state.values, [[4.0, 5.0], [3.0, 4.0]])
    np.testing.assert_array_equal(out.poses[1], poses[1])  # stopped where it was
    np.testing.assert_array_equal(state.ctrl_state.values, given)  # the caller's unchanged


def test_no_filter_at_the_step_runs_compiled_with_several_sources():
    """``tau <= h`` is no filter (K = 1, no memory kept), so such a controller runs in
    the compiled kernels in a world of two sources, where a real filter is refused
    (the SIMD kernels that keep a filter know one source), and equals the numpy engine
    to 1e-9 (the kernels' tolerance against the reference)."""
    world = World(stimulus=Stimulus((Source(), Source((1.0, 1.0), 2.0, 1.0))))
    p0 = np.tile(START, (20, 1))
    kw = dict(sigma=0.1, record=True)
    unfiltered = LinearController(filter=SensorFilter(H))
    a = simulate(world, unfiltered, p0, 2.0, H, 3, engine="compiled", **kw)
    b = simulate(world, unfiltered, p0, 2.0, H, 3, engine="numpy", **kw)
    np.testing.assert_allclose(a.poses, b.poses, rtol=0, atol=1e-9)
    assert a.state.ctrl_state is None
    with pytest.raises(BvphysError, match="do not support"):
        simulate(world, FILTERED, p0, 2.0, H, 3, engine="compiled", **kw)

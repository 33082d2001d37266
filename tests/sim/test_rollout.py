import numpy as np
import pytest

import bvphys.sim.rollout as simmod
from bvphys.errors import BvphysError
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

W = World()


def starts(b, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-3, 3, b), rng.uniform(-3, 3, b), rng.uniform(-3, 3, b)])


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
def test_rollout_shapes(backend):
    r = simulate(
        W,
        RBFController.fit_line(),
        starts(7),
        1.0,
        0.05,
        np.random.default_rng(0),
        backend=backend,
        sigma=0.05,
    )
    assert r.poses.shape == (21, 7, 3)
    assert r.readings.shape == (20, 7, 2)
    assert r.wheel_speeds.shape == (20, 7, 2)
    assert r.alive.shape == (21, 7)
    assert r.lost.shape == r.returns.shape == r.contacts.shape == (7,)
    assert np.all(r.wheel_speeds >= 0)


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
def test_same_seed_same_numbers_bit_for_bit(backend):
    a = simulate(
        W,
        LinearController(),
        starts(50),
        2.0,
        0.05,
        np.random.default_rng(42),
        backend=backend,
        sigma=0.08,
    )
    b = simulate(
        W,
        LinearController(),
        starts(50),
        2.0,
        0.05,
        np.random.default_rng(42),
        backend=backend,
        sigma=0.08,
    )
    c = simulate(
        W,
        LinearController(),
        starts(50),
        2.0,
        0.05,
        np.random.default_rng(43),
        backend=backend,
        sigma=0.08,
    )
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.returns, b.returns)
    assert not np.array_equal(a.poses, c.poses)


@pytest.mark.parametrize(
    ("noise_block", "min_steps"),
    [(2 * 30 * 7, 4), (1, 4), (1, 5), (1, 1)],  # 7 steps a block; the floor: 4, 5, 1
)
def test_noise_blocks_do_not_change_the_stream(monkeypatch, noise_block, min_steps):
    """The numpy engine's blocks of step noise (counter-based) are the same draws
    whatever their length, the floor `_MIN_BLOCK_STEPS` (which sets it for the largest
    batches) included: it is a cache setting, not a number of the model (the constants
    pass's equivalence argument for it names this test)."""
    args = (W, LinearController(), starts(30), 3.0, 0.05)
    ref = simulate(*args, np.random.default_rng(9), sigma=0.1, engine="numpy")
    monkeypatch.setattr(simmod, "_NOISE_BLOCK", noise_block)
    monkeypatch.setattr(simmod, "_MIN_BLOCK_STEPS", min_steps)
    other = simulate(*args, np.random.default_rng(9), sigma=0.1, engine="numpy")
    np.testing.assert_array_equal(ref.poses, other.poses)


def test_record_false_gives_the_same_end():
    args = (W, LinearController(), starts(30), 3.0, 0.05)
    full = simulate(*args, np.random.default_rng(1), sigma=0.05)
    short = simulate(*args, np.random.default_rng(1), sigma=0.05, record=False)
    np.testing.assert_array_equal(full.final_poses, short.final_poses)
    np.testing.assert_array_equal(full.lost, short.lost)
    np.testing.assert_array_equal(full.returns, short.returns)
    assert short.poses.shape == (2, 30, 3)


def test_terminate_freezes_lost_vehicles_and_stops_reward():
    # heading away from the source: lost after the first step
    p0 = np.array([[-2.0, 0.0, np.pi - 0.2], [-2.0, 0.0, 0.0]])
    r = simulate(W, LinearController(), p0, 1.0, 0.05, np.random.default_rng(0), terminate=True)
    assert r.lost[0] and not r.lost[1]
    assert not r.alive[1, 0]
    np.testing.assert_array_equal(r.poses[1, 0], r.poses[-1, 0])
    # only the first step (taken while alive) was rewarded
    np.testing.assert_allclose(r.returns[0], r.readings[0, 0].sum() * 0.05)
    np.testing.assert_allclose(r.returns[1], r.readings[:, 1].sum() * 0.05)


def test_per_vehicle_sigma():
    p0 = np.tile([-2.8, 0.0, 0.0], (4, 1))
    r = simulate(
        W,
        LinearController(),
        p0,
        1.0,
        0.05,
        np.random.default_rng(0),
        sigma=np.array([0.0, 0.0, 0.1, 0.1]),
    )
    np.testing.assert_array_equal(r.poses[:, 0], r.poses[:, 1])  # noise-free pair identical
    assert not np.array_equal(r.poses[:, 2], r.poses[:, 3])


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"sigma": -0.1}, "sigma"),
        ({"h": 0.0}, "time step"),
        ({"duration": -1.0}, "duration"),
        ({"poses0": np.zeros((3, 2))}, "shape"),
        ({"backend": "magic"}, "unknown backend"),
    ],
)
def test_bad_arguments(kwargs, fragment):
    args = {
        "world": W,
        "controller": LinearController(),
        "poses0": starts(3),
        "duration": 1.0,
        "h": 0.05,
        "rng": np.random.default_rng(0),
    }
    args.update(kwargs)
    with pytest.raises(BvphysError, match=fragment):
        simulate(**args)


def test_a_registered_backend_is_listed_and_made_by_its_factory():
    from bvphys.sim import backends

    made = []

    def factory(spec):
        made.append(spec)
        return backends.Kinematic(spec)

    backends.register_backend("kinematic-copy", factory)
    try:
        assert backends.backend_names()[-1] == "kinematic-copy"
        assert backends.check_backend("kinematic-copy") == "kinematic-copy"
        p0 = np.tile([-2.8, 1.2, 0.0], (4, 1))
        a = simulate(World(), LinearController(), p0, 1.0, 0.05, np.random.default_rng(1))
        b = simulate(
            World(),
            LinearController(),
            p0,
            1.0,
            0.05,
            np.random.default_rng(1),
            backend="kinematic-copy",
        )
        assert len(made) == 1
        np.testing.assert_array_equal(a.final_poses, b.final_poses)
    finally:
        del backends._REGISTRY["kinematic-copy"]


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        (
            {"backend": "sde", "controller": "contralateral"},
            "the sde backend is eqs. (3)-(5), derived for ipsilateral wiring (vehicle 3a); "
            "run a contralateral vehicle on --backend kinematic or physics",
        ),
        (
            {"backend": "sde", "world": "v_max"},
            "the sde backend is eqs. (3)-(5), which have no top wheel speed; set no "
            "vehicle.v_max, or run on --backend kinematic or physics",
        ),
        (
            {"backend": "physics", "engine": "compiled"},
            "the compiled kernels do not run the physics backend",
        ),
    ],
)
def test_backends_refuse_what_they_cannot_model_with_the_fix(kw, message):
    import dataclasses
    import re

    from bvphys.model.params import VehicleParams

    ctrl = LinearController()
    world = World()
    if kw.pop("controller", None) == "contralateral":
        ctrl = dataclasses.replace(ctrl, wiring="contralateral")
    if kw.pop("world", None) == "v_max":
        world = World(vehicle=VehicleParams(v_max=4.0))
    p0 = np.tile([-2.8, 1.2, 0.0], (2, 1))
    with pytest.raises(BvphysError, match=f"^{re.escape(message)}$"):
        simulate(world, ctrl, p0, 1.0, 0.05, np.random.default_rng(0), **kw)


def test_the_sde_backend_refuses_a_class_without_f_with_the_fix():
    import re

    from bvphys.model.steer import SteerController

    base = RBFController.fit_line()
    ctrl = SteerController(base.centres, base.width, base.weights, base.weights)
    msg = (
        "the sde backend (eqs. 3-5) needs an analytic connection function F(s) with F' and "
        f"F'' (capability 'connection': F, dF, d2F); the {ctrl.name} controller has none: "
        "run it on --backend kinematic or physics"
    )
    with pytest.raises(BvphysError, match=f"^{re.escape(msg)}$"):
        simulate(
            World(), ctrl, np.zeros((2, 3)), 1.0, 0.05, np.random.default_rng(0), backend="sde"
        )


def test_a_physics_step_needs_the_bodies_of_its_init():
    from bvphys.sim.backends import RunSpec, make_backend
    from bvphys.sim.state import SimState

    spec = RunSpec(World(), LinearController(), np.zeros(2), 0.05)
    with pytest.raises(
        BvphysError, match=r"^a physics state carries its bodies: make it with init$"
    ):
        make_backend("physics", spec).step(SimState.start(np.zeros((2, 3))), 1)


def test_common_noise_columns_on_the_numpy_loop():
    """``noise_index``: vehicles on one column draw the same noise (common random numbers)
    on the loop that draws with the compiled twin (the physics backend) as on the kernels."""
    p0 = np.tile([-2.8, 1.2, 0.0], (4, 1))
    for backend in ("physics", "kinematic"):
        roll = simulate(
            World(),
            LinearController(),
            p0,
            1.0,
            0.05,
            np.random.default_rng(3),
            sigma=0.1,
            backend=backend,
            noise_index=np.array([0, 0, 1, 1]),
        )
        f = roll.final_poses
        np.testing.assert_array_equal(f[0], f[1])
        np.testing.assert_array_equal(f[2], f[3])
        assert np.abs(f[0] - f[2]).max() > 1e-6, backend


def test_unknown_names_and_unmodelled_worlds_are_refused_with_their_lines():
    from bvphys.model.obstacles import Segment
    from bvphys.model.steer import SteerController

    p0 = np.zeros((2, 3))
    rng = np.random.default_rng(0)
    with pytest.raises(
        BvphysError, match=r"^unknown backend 'warp'; choose one of kinematic, sde, physics$"
    ):
        simulate(World(), LinearController(), p0, 1.0, 0.05, rng, backend="warp")
    with pytest.raises(
        BvphysError, match=r"^engine must be one of auto, numpy, compiled, got 'gpu'$"
    ):
        simulate(World(), LinearController(), p0, 1.0, 0.05, rng, engine="gpu")
    wall = World(obstacles=(Segment((1.0, -1.0), (1.0, 1.0)),))
    with pytest.raises(
        BvphysError,
        match=r"^the kinematic backend has no bodies to collide and would drive through this "
        r"world's 1 obstacle\(s\); use --backend physics \(or a world without obstacles\)$",
    ):
        simulate(wall, LinearController(), p0, 1.0, 0.05, rng)
    base = RBFController.fit_line()
    steer = SteerController(base.centres, base.width, base.weights, base.weights)
    with pytest.raises(
        BvphysError,
        match=r"^the compiled kernels do not support SteerController on the kinematic backend "
        r"here; use engine auto or numpy$",
    ):
        simulate(World(), steer, p0, 1.0, 0.05, rng, engine="compiled")


def test_the_seeker_runs_its_compiled_actor_and_the_numpy_one_alike():
    """The Bayesian seeker: under ``auto`` its compiled posterior update, under
    ``engine="numpy"`` the numpy one; the same poses to 1e-9 over a short run."""
    from bvphys.model.seeker import BayesSeeker

    seeker = BayesSeeker(box=(-0.6, 0.6, -0.6, 0.6), grid=21)
    p0 = np.tile([-2.8, 1.2, 0.0], (3, 1))
    kw = dict(sigma=0.1)
    a = simulate(World(), seeker, p0, 1.0, 0.05, np.random.default_rng(2), engine="numpy", **kw)
    b = simulate(World(), seeker, p0, 1.0, 0.05, np.random.default_rng(2), **kw)
    np.testing.assert_allclose(b.final_poses, a.final_poses, atol=1e-9, rtol=0)
    assert np.abs(a.final_poses - p0).max() > 0.1

import dataclasses

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.model.controllers import LinearController
from bvphys.model.obstacles import Circle, Segment
from bvphys.model.params import PhysicsParams
from bvphys.model.stimulus import Source, Stimulus
from bvphys.model.world import World
from bvphys.sim.backends import RunSpec, make_backend
from bvphys.sim.rollout import simulate
from tests.sim.physics_steps import Stepper

#: A nearly dark world: S ~ 0, so the naive line drives at its top speed F(0) = 4.
DARK = Stimulus((Source(g0=1e-6),))


def wall_world(**physics):
    return World(
        stimulus=DARK,
        obstacles=(Segment((-1.0, -1.0), (-1.0, 1.0), 0.02),),
        physics=PhysicsParams(**physics),
    )


def test_wall_stops_the_vehicle_at_top_speed_without_tunnelling():
    w = wall_world()
    p0 = np.array([[-2.0, 0.0, 0.0], [-2.0, 0.5, 0.0]])
    r = simulate(w, LinearController(), p0, 3.0, 0.05, np.random.default_rng(0), backend="physics")
    touch = -1.0 - 0.02 - w.physics.radius  # centre of a chassis resting on the wall
    dt = 0.05 / w.physics.substeps
    # never through: at most one sub-step's travel (4 dt) of overlap at impact
    assert np.all(r.poses[:, :, 0] <= touch + 4.0 * dt)
    # and pushed back out: it rests on the wall face at the end
    np.testing.assert_allclose(r.poses[-1, :, 0], touch, atol=2e-3)
    assert np.all(r.contacts > 0)
    assert np.max(r.wheel_speeds) == pytest.approx(4.0, abs=1e-5)  # the command
    # the body's own ground speed (from its path): 4 while free, ~0 against the wall
    speed = np.hypot(*np.diff(r.poses[:, :, :2], axis=0).transpose(2, 0, 1)) / 0.05
    np.testing.assert_allclose(speed[:4], 4.0, rtol=1e-6)  # 0.8 travelled of the 0.95 gap
    assert np.all(speed[-10:] < 1e-3)
    s = Stepper(w, LinearController(), np.zeros(1), 0.05, p0[:1])
    s.step()
    assert np.hypot(*s.batch.state()[0, 3:5]) == pytest.approx(4.0, rel=1e-6)  # velocity state


def test_contacts_only_for_vehicles_that_touch_and_no_vehicle_interaction():
    w = wall_world()
    p0 = np.array([[-2.0, 0.0, 0.0], [-2.0, 0.0, np.pi], [-2.0, 0.0, 0.0]])
    r = simulate(w, LinearController(), p0, 2.0, 0.05, np.random.default_rng(0), backend="physics")
    assert r.contacts[0] > 0 and r.contacts[1] == 0
    # two vehicles at the same start do not collide with each other: the same paths, up
    # to the rounding of their lanes' offsets (a collision would differ by millimetres)
    np.testing.assert_allclose(r.poses[:, 0], r.poses[:, 2], rtol=0, atol=1e-9)
    single = simulate(
        w, LinearController(), p0[:1], 2.0, 0.05, np.random.default_rng(0), backend="physics"
    )
    np.testing.assert_allclose(single.poses[:, 0], r.poses[:, 0], atol=1e-9)


def test_momentum_is_conserved_without_forces():
    """No drive (max force ~0) and no grip: the chassis keeps the speed it started with."""
    w = World(stimulus=DARK, physics=PhysicsParams(max_drive_force=1e-300, friction_limit=0.0))
    s = Stepper(w, LinearController(), np.zeros(1), 0.05, np.array([[0.0, 0.0, 0.3]]))
    s.step()
    v0 = s.batch.state()[0, 3:5].copy()
    for _ in range(20):
        s.step()
    np.testing.assert_allclose(s.batch.state()[0, 3:5], v0, rtol=1e-12)
    assert np.hypot(*v0) == pytest.approx(4.0, rel=1e-5)


def lateral_slip(friction_limit):
    """Sideways speed of a vehicle turning hard (source on its left), per unit speed."""
    w = World(physics=PhysicsParams(friction_limit=friction_limit))
    run = Stepper(w, LinearController(), np.zeros(1), 0.05, np.array([[0.0, -1.0, 0.0]]))
    slips = []
    for _ in range(10):
        run.step()
        st = run.batch.state()[0]
        c, s = np.cos(st[2]), np.sin(st[2])
        slips.append(abs(-st[3] * s + st[4] * c) / np.hypot(st[3], st[4]))
    return max(slips)


def test_friction_limit():
    assert lateral_slip(np.inf) < 0.1  # grip: the velocity follows the heading
    assert lateral_slip(0.0) > 0.5  # no grip: the vehicle slides while it turns


def test_bad_physics_input():
    with pytest.raises(BvphysError, match="mass"):
        PhysicsParams(mass=0.0)
    with pytest.raises(BvphysError, match="substeps"):
        PhysicsParams(substeps=0)
    w = World(obstacles=(Circle((-2.0, 0.0), 0.3),))
    with pytest.raises(BvphysError, match="inside an obstacle"):
        simulate(
            w,
            LinearController(),
            np.array([[-2.1, 0.0, 0.0]]),
            1.0,
            0.05,
            np.random.default_rng(0),
            backend="physics",
        )


def test_numpy_and_compiled_forces_agree():
    w = dataclasses.replace(wall_world(), stimulus=Stimulus())
    p0 = np.array([[-2.0, 0.3, 0.2], [-1.5, -0.5, 1.0]])
    a = Stepper(w, LinearController(), np.full(2, 0.05), 0.05, p0, kernels=False)
    b = Stepper(w, LinearController(), np.full(2, 0.05), 0.05, p0, kernels=True)
    for _ in range(30):  # the two steppers share their step noise
        pa, *_ = a.step()
        pb_, *_ = b.step()
    np.testing.assert_allclose(pa, pb_, atol=1e-9)


@pytest.mark.parametrize("horizon", [8.0, 100.0])
def test_lanes_are_apart_by_the_horizon_and_the_engine_picks_the_forces(horizon):
    """Each vehicle drives in its own lane of one space: neighbouring lanes are at least
    twice the top speed times the run's horizon apart, so no two vehicles can meet within
    it (at 100 time units that is 800 length units, more than the default lanes give).
    The wheel forces are compiled unless the numpy engine is asked for."""
    p0 = np.array([[-2.0, 0.3, 0.2], [-1.5, -0.5, 1.0], [-2.5, 0.0, 0.0]])
    spec = RunSpec(wall_world(), LinearController(), np.full(3, 0.05), 0.05, horizon=horizon)
    batch = make_backend("physics", spec).init(p0, np.random.default_rng(0)).space
    pitch = np.abs(np.diff(batch.offsets, axis=0)).max(axis=1)
    assert np.all(pitch >= 2 * max(4.0, batch.top_speed) * horizon)
    assert batch._kernels is True
    numpy_spec = dataclasses.replace(spec, engine="numpy")
    assert (
        make_backend("physics", numpy_spec).init(p0, np.random.default_rng(0)).space._kernels
        is False
    )

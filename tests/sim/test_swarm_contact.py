"""Vehicles that collide (physics backend, swarm worlds): nothing passes through anything.

- **Closest approach.** 100 vehicles for 20 s, at the top speed: no two chassis centres
  closer than ``2 r (1 - 1e-3)`` at any recorded step (the issue's bound). Why it can
  hold: pymunk finds a contact only at the end of a sub-step, so a disc of radius r
  would end its first sub-step of contact up to one sub-step's closing travel, ``2
  v_max dt``, inside another; each chassis shape carries a skin of ``v_max dt``
  (`bvphys.sim.physics.Space`), so the contact is found before the discs themselves
  overlap. The planted twin without the skin overlaps by about ``2 v_max dt - (slop)``,
  far past the bound, and is caught.
- **Head-on momentum.** Two vehicles with no wheel forces (drive bounded by 1e-12 N, no
  lateral grip) meet head on: the total momentum stays what it was. Allowance derived:
  the wheel forces may change it by at most ``4 * 1e-12 N * 0.5 s = 2e-12``; pymunk's
  impulses are equal and opposite, so rounding adds a few ulp of ``|p| ~ 1`` per
  sub-step: 500 sub-steps x 20 solver iterations x 2.2e-16 ~ 2e-12. We allow 1e-10. A
  planted twin (the same check on a vehicle hitting a fixed obstacle, which takes
  momentum) is caught.
- **Pushed into another.** A vehicle driven at top speed into one whose wheels hold
  still is stopped at the other's chassis, never passing it; the two then move as one
  at the speed where their servos balance (equal dead-beat gains: half the top speed).
  The twin without collisions passes straight through.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import bvphys
from bvphys.errors import BvphysError
from bvphys.model.controllers import LinearController
from bvphys.model.obstacles import Circle
from bvphys.model.params import PhysicsParams, VehicleParams
from bvphys.model.swarm import Swarm, VehicleLight, crowd_start
from bvphys.model.world import World
from bvphys.sim import physics
from bvphys.sim.crowd import Crowd
from bvphys.sim.physics import Space

V_MAX = 4.0
H = 0.01
#: F ~ 4 everywhere: full speed, no steering
STRAIGHT = LinearController(V_MAX * 1e-6, 1e6)
TABLE2 = (-2.8, 1.2, 0.0)


def _closest(poses: np.ndarray, n: int) -> float:
    """The smallest centre distance between two vehicles of one world over ``(T, M N, 3)``."""
    t, b, _ = poses.shape
    p = poses.reshape(t, b // n, n, 3)
    d = np.hypot(
        p[:, :, :, None, 0] - p[:, :, None, :, 0], p[:, :, :, None, 1] - p[:, :, None, :, 1]
    )
    d[:, :, np.arange(n), np.arange(n)] = np.inf
    return float(d.min())


def _inward(n: int) -> np.ndarray:
    """n vehicles on the crowd ring, each aimed at the source: they meet at the centre."""
    p = crowd_start(n, TABLE2)
    p[:, 2] = np.arctan2(-p[:, 1], -p[:, 0])
    return p


def _crowd_world(n: int, **kw) -> World:
    return World(vehicle=VehicleParams(v_max=V_MAX), swarm=Swarm(n, **kw))


@pytest.mark.parametrize(
    "controller, poses",
    [(STRAIGHT, _inward(100)), (LinearController(), crowd_start(100, TABLE2))],
    ids=["top-speed-pileup", "naive-crowd"],
)
def test_no_two_chassis_overlap(controller, poses) -> None:
    world = _crowd_world(100)
    r = bvphys.simulate(world, controller, poses, 20.0, H, rng=5, backend="physics", sigma=0.1)
    bound = 2 * world.physics.radius * (1 - 1e-3)
    assert _closest(r.poses, 100) >= bound
    assert r.contacts.max() > 0  # they did meet


def test_without_the_skin_they_overlap(monkeypatch: pytest.MonkeyPatch) -> None:
    """The planted twin: chassis shapes of the bare radius (no skin)."""
    monkeypatch.setattr(physics, "SKIN", 0.0)
    world = _crowd_world(100)
    r = bvphys.simulate(world, STRAIGHT, _inward(100), 2.0, H, rng=5, backend="physics")
    assert _closest(r.poses, 100) < 2 * world.physics.radius * (1 - 1e-3)


def _coast(world: World, poses: np.ndarray, wheels: np.ndarray, steps: int) -> np.ndarray:
    """Velocities ``(steps + 1, B, 3)`` (vx, vy, omega) of bodies rolling from ``poses``
    at ``wheels`` and then left to coast (no wheel forces, no grip)."""
    sp = Space(world, V_MAX, H, poses)
    out = [np.zeros((poses.shape[0], 3))]
    out[0][:, 0] = wheels.mean(axis=1) * np.cos(poses[:, 2])
    out[0][:, 1] = wheels.mean(axis=1) * np.sin(poses[:, 2])
    for _ in range(steps):
        sp.drive(wheels)
        out.append(sp.state()[:, 3:])
    return np.array(out)


FREE = PhysicsParams(max_drive_force=1e-12, friction_limit=0.0)


def test_head_on_collision_conserves_momentum() -> None:
    world = World(swarm=Swarm(2), physics=FREE)
    poses = np.array([[-0.3, 0.0, 0.0], [0.3, 0.0, math.pi]])
    wheels = np.array([[2.0, 2.0], [1.0, 1.0]])
    v = _coast(world, poses, wheels, 50)
    p = FREE.mass * v[:, :, :2].sum(axis=1)  # (T, 2) total momentum
    assert np.max(np.abs(p - p[0])) < 1e-10
    # they met (plastic: elasticity 0) and move on together at the mean velocity
    assert np.allclose(v[-1, :, 0], 0.5, atol=1e-6)


def test_momentum_check_catches_a_body_that_takes_momentum() -> None:
    """The planted twin: the same vehicle into a fixed obstacle loses its momentum."""
    world = World(obstacles=(Circle((0.3, 0.0), 0.03),), physics=FREE)
    poses = np.array([[-0.3, 0.0, 0.0]])
    v = _coast(world, poses, np.array([[2.0, 2.0]]), 50)
    p = FREE.mass * v[:, :, :2].sum(axis=1)
    assert np.max(np.abs(p - p[0])) > 0.5


@pytest.mark.parametrize("collide", [True, False])
def test_a_vehicle_pushed_into_another_is_stopped(collide: bool) -> None:
    world = World(vehicle=VehicleParams(v_max=V_MAX), swarm=Swarm(2, collide=collide))
    poses = np.array([[-0.5, 0.0, 0.0], [0.0, 0.0, 0.0]])
    sp = Space(world, V_MAX, H, poses)
    wheels = np.array([[V_MAX, V_MAX], [0.0, 0.0]])
    gap = []
    for _ in range(100):  # 1 s: 4 length units of travel unopposed
        p = sp.drive(wheels)
        gap.append(p[1, 0] - p[0, 0])
    if collide:
        assert min(gap) >= 2 * world.physics.radius * (1 - 1e-3)
        vx = sp.state()[:, 3]
        # stopped against the other: the two move as one, at the speed where the
        # servos' pulls balance (equal gains: the mean of the commands, 2)
        assert abs(vx[0] - vx[1]) < 1e-6
        assert abs(vx[0] - 0.5 * V_MAX) < 1e-3
    else:  # the twin without collisions drives through
        assert min(gap) < 0


def test_crowd_worlds_move_as_each_world_alone() -> None:
    """World m of a batch of M equals a run of that world by itself, drawing the noise
    columns it has in the batch: bit for bit (one pymunk space per world)."""
    world = _crowd_world(5, light=VehicleLight())
    one = crowd_start(5, TABLE2)
    poses = np.concatenate([one, one + [0.05, 0.0, 0.1], one - [0.0, 0.05, 0.2]])
    ctrl = LinearController()
    both = bvphys.simulate(world, ctrl, poses, 2.0, H, rng=2, backend="physics")
    for m in range(3):
        rows = np.arange(5 * m, 5 * m + 5)
        alone = bvphys.simulate(
            world, ctrl, poses[rows], 2.0, H, rng=2, backend="physics", noise_index=rows
        )
        assert np.array_equal(alone.poses, both.poses[:, rows])


def test_crowd_copy_is_its_own() -> None:
    world = _crowd_world(3)
    c = Crowd(world, V_MAX, H, np.concatenate([crowd_start(3, TABLE2)] * 2))
    twin = c.copy()
    c.drive(np.full((6, 2), 2.0))
    assert not np.array_equal(c.poses(), twin.poses())
    assert np.array_equal(twin.poses(), np.concatenate([crowd_start(3, TABLE2)] * 2))


def test_what_cannot_model_a_swarm_refuses_it() -> None:
    world = _crowd_world(4)
    p = crowd_start(4, TABLE2)
    for backend in ("kinematic", "sde"):
        with pytest.raises(BvphysError, match="touch or see each other"):
            bvphys.simulate(world, LinearController(), p, 1.0, H, rng=0, backend=backend)
    with pytest.raises(BvphysError, match="whole number of worlds"):
        bvphys.simulate(world, LinearController(), p[:3], 1.0, H, rng=0, backend="physics")
    with pytest.raises(BvphysError, match="inside each other"):
        bvphys.simulate(world, LinearController(), np.zeros((4, 3)), 1.0, H, rng=0,
                        backend="physics")  # fmt: skip
    with pytest.raises(BvphysError, match="without terminate"):
        bvphys.simulate(world, LinearController(), p, 1.0, H, rng=0, backend="physics",
                        terminate=True)  # fmt: skip
    # a swarm whose vehicles neither touch nor see each other runs anywhere
    dark = World(vehicle=VehicleParams(v_max=V_MAX), swarm=Swarm(4, collide=False))
    a = bvphys.simulate(dark, LinearController(), p, 1.0, H, rng=0, backend="kinematic")
    b = bvphys.simulate(World(vehicle=VehicleParams(v_max=V_MAX)), LinearController(), p, 1.0,
                        H, rng=0, backend="kinematic")  # fmt: skip
    assert np.array_equal(a.poses, b.poses)


def _ladder_classes() -> list:
    """One controller of every ladder class (the learnt ones at their naive start), the
    recurrent vehicle and Braitenberg's contralateral wiring."""
    from bvphys.io.ladder import RUNGS, LadderParams
    from bvphys.learn import ladder as learn
    from bvphys.model.recurrent import RecurrentController
    from bvphys.model.seeker import BayesSeeker

    world = World(vehicle=VehicleParams(v_max=V_MAX))
    recipe = LadderParams().recipe(8.0)
    out = [LinearController(), LinearController(wiring="contralateral")]
    out += [learn.controller(r, world, learn.theta0(r, world, recipe), {}) for r in RUNGS]
    out += [BayesSeeker.for_world(world, grid=21), RecurrentController()]
    return out


@pytest.mark.parametrize("ctrl", _ladder_classes(), ids=lambda c: type(c).__name__)
def test_every_class_drives_a_swarm_vehicle_unchanged(ctrl) -> None:
    """In a lit crowd of 6 (two worlds of 3) each class runs as it is, and world 1 moves
    as it does alone (the classes' own states, compiled actors included, stay per row)."""
    world = _crowd_world(3, light=VehicleLight())
    one = crowd_start(3, TABLE2)
    poses = np.concatenate([one, one + [0.1, 0.0, 0.3]])
    both = bvphys.simulate(world, ctrl, poses, 1.0, 0.05, rng=1, backend="physics", sigma=0.1)
    alone = bvphys.simulate(world, ctrl, poses[3:], 1.0, 0.05, rng=1, backend="physics",
                            sigma=0.1, noise_index=np.arange(3, 6))  # fmt: skip
    assert np.array_equal(both.poses[:, 3:], alone.poses)
    assert np.all(np.isfinite(both.poses)) and not np.array_equal(both.poses[0], both.poses[-1])

"""The compiled free bodies are pymunk's step, bit for bit (issue 37: physics at speed).

Where nothing has a shape, the physics backend (engine ``auto``) steps the bodies in
`bvphys.kernels.bodies.free_substeps` instead of pymunk. Held to pymunk itself: the
same runs with the bodies in a pymunk space give the same poses exactly (several
physics settings, a swarm whose vehicles see each other's light, start at rest). The
planted twin, the integrator's other order (velocities first: the explicit-Euler
mistake), is caught.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import bvphys
from bvphys.model.controllers import LinearController
from bvphys.model.params import PhysicsParams
from bvphys.model.swarm import Swarm, VehicleLight
from bvphys.model.world import World
from bvphys.sim import bodies, physics
from bvphys.sim.freebodies import FreeBodies

WORLDS = [
    World(),
    World(
        physics=PhysicsParams(
            start_at_rest=True,
            max_drive_force=0.3,
            friction_limit=0.2,
            servo_gain=0.7,
            lateral_gain=1.3,
            substeps=7,
        )
    ),  # fmt: skip
    World(swarm=Swarm(6, collide=False, light=VehicleLight())),
]


def _starts(b: int = 120) -> np.ndarray:
    rng = np.random.default_rng(0)
    return np.column_stack([rng.uniform(-3, 3, (b, 2)), rng.uniform(-3, 3, b)])


def _in_pymunk(monkeypatch: pytest.MonkeyPatch) -> None:
    def space(self, poses0):  # the bodies in a pymunk space, as engine numpy has them
        sp = self.spec
        return physics.Space(sp.world, 0.0, sp.h, poses0, sp.horizon, True)

    monkeypatch.setattr(bodies.PhysicsBody, "space", space)


@pytest.mark.parametrize("world", WORLDS, ids=["default", "odd-physics", "lit-swarm"])
def test_free_bodies_are_pymunk_bit_for_bit(world, monkeypatch) -> None:
    kw = {"backend": "physics", "sigma": 0.1}
    ours = bvphys.simulate(world, LinearController(), _starts(), 8.0, 0.05, rng=1, **kw)
    assert isinstance(ours.state.space, FreeBodies)
    _in_pymunk(monkeypatch)
    theirs = bvphys.simulate(world, LinearController(), _starts(), 8.0, 0.05, rng=1, **kw)
    assert isinstance(theirs.state.space, physics.Space)
    assert np.array_equal(ours.poses, theirs.poses)
    assert np.array_equal(ours.state.space.state(), theirs.state.space.state())


def _explicit(st, v_cmd, half_d, k, k_lat, max_drive, friction_limit, m_inv, i_inv, dt, n):
    """The planted twin: the same forces, the velocities updated before the positions."""
    for b in range(st.shape[0]):
        x, y, th, vx, vy, om = st[b]
        for _ in range(n):
            c, s = math.cos(th), math.sin(th)
            v_long, v_lat = vx * c + vy * s, -vx * s + vy * c
            fl = min(max(k * (v_cmd[b, 0] - (v_long - om * half_d)), -max_drive), max_drive)
            fr = min(max(k * (v_cmd[b, 1] - (v_long + om * half_d)), -max_drive), max_drive)
            g = min(max(-k_lat * v_lat, -friction_limit), friction_limit)
            fx = (fl + fr) * c - 2.0 * g * s
            fy = (fl + fr) * s + 2.0 * g * c
            vx, vy = vx + fx * m_inv * dt, vy + fy * m_inv * dt
            om = om + half_d * (fr - fl) * i_inv * dt
            x, y, th = x + vx * dt, y + vy * dt, th + om * dt
        st[b] = (x, y, th, vx, vy, om)


def test_the_other_integration_order_is_caught(monkeypatch) -> None:
    import bvphys.sim.freebodies as fb

    kw = {"backend": "physics", "sigma": 0.1}
    monkeypatch.setattr(fb, "free_substeps", _explicit)
    twin = bvphys.simulate(World(), LinearController(), _starts(8), 2.0, 0.05, rng=1, **kw)
    _in_pymunk(monkeypatch)
    theirs = bvphys.simulate(World(), LinearController(), _starts(8), 2.0, 0.05, rng=1, **kw)
    assert np.abs(twin.poses - theirs.poses).max() > 1e-6


def test_free_bodies_place_and_copy() -> None:
    fb = FreeBodies(World(), 4.0, 0.05, _starts(4))
    fb.drive(np.full((4, 2), 2.0))
    twin = fb.copy()
    fb.place(np.array([1]), np.array([[0.5, 0.5, 0.1]]))
    assert np.array_equal(fb.state()[1], [0.5, 0.5, 0.1, 0.0, 0.0, 0.0])
    assert not np.array_equal(twin.state()[1], fb.state()[1])
    assert fb.contact_counts().tolist() == [0, 0, 0, 0]

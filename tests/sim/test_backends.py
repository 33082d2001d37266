"""The backends' registry (`bvphys.sim.backends`): the names it offers, the bodies an
agent can drive (the environments' seam: `make_body`), a user's backend registered with
and without a body, and the one-line refusal of an unknown name. The bodies' numbers
are the unicycle's and the sensors' own (tested there); here each body is checked to be
the one its spec asks for, built from that spec. Deterministic."""

from __future__ import annotations

import re

import numpy as np
import pytest

import bvphys.sim.backends as backends
from bvphys.errors import BvphysError
from bvphys.model.controllers import LinearController
from bvphys.model.drive import unicycle_step
from bvphys.model.params import VehicleParams
from bvphys.model.sensors import true_readings
from bvphys.model.world import World
from bvphys.sim.backends import RunSpec, body_names, make_body, register_backend

WORLD = World(vehicle=VehicleParams(wheelbase=0.06))
SPEC = RunSpec(WORLD, LinearController(), np.full(3, 0.05), 0.04)
POSES = np.array([[-2.0, 0.3, 0.2], [1.0, -1.0, 2.0], [0.5, 0.5, -1.0]])
WHEELS = np.array([[1.0, 2.0], [0.5, 0.0], [3.0, 3.0]])


def test_the_built_in_backends_and_those_with_a_body() -> None:
    assert backends.backend_names()[:3] == ("kinematic", "sde", "physics")
    assert body_names()[:2] == ("kinematic", "physics")  # the sde has no body to drive
    assert "sde" not in body_names()


def test_the_kinematic_body_is_the_unicycle_and_the_sensors_of_its_spec() -> None:
    body = make_body("kinematic", SPEC)
    got = body.move(POSES, None, WHEELS)
    np.testing.assert_array_equal(got, unicycle_step(POSES, WHEELS, 0.06, 0.04))
    clean = body.sense(POSES, None, np.zeros((3, 2)))  # no noise: the true readings
    np.testing.assert_array_equal(clean, true_readings(WORLD.stimulus, POSES, WORLD.vehicle.delta))


def test_the_physics_body_is_built_from_its_spec() -> None:
    from bvphys.sim.bodies import PhysicsBody

    body = make_body("physics", SPEC)
    assert isinstance(body, PhysicsBody) and body.spec is SPEC


def test_a_body_without_a_backend_is_refused_with_the_choices() -> None:
    message = "unknown backend with a body 'sde'; choose one of " + ", ".join(body_names())
    with pytest.raises(BvphysError, match=f"^{re.escape(message)}$"):
        make_body("sde", SPEC)


def test_a_users_backend_with_and_without_a_body(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(backends, "_REGISTRY", dict(backends._REGISTRY))
    monkeypatch.setattr(backends, "_BODIES", dict(backends._BODIES))
    seen: list[RunSpec] = []

    class Mine:
        def __init__(self, spec: RunSpec) -> None:
            seen.append(spec)

    register_backend("mine", Mine)  # type: ignore[arg-type]
    assert "mine" in backends.backend_names() and "mine" not in body_names()
    register_backend("mine_body", Mine, Mine)  # type: ignore[arg-type]
    assert body_names()[-1] == "mine_body"
    assert isinstance(make_body("mine_body", SPEC), Mine) and seen == [SPEC]

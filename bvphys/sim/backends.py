"""The simulator backends behind one registry.

A backend is a factory ``make(world, controller, sigma (B,), h, poses0 (B, 3), horizon,
sensor)`` returning ``(step, contacts)``: ``step(poses (B, 3), eps (B, 2)) -> (new_poses (B, 3),
readings (B, 2), wheels (B, 2))`` advances one control step of ``h`` with the step's
standard normals ``eps``, and ``contacts() -> (B,)`` counts the control steps each
vehicle spent touching an obstacle. ``horizon`` (time units) is the longest time the
vehicles will drive; only the physics backend uses it (to space its collision lanes).
``sensor`` is the controller's :class:`~bvphys.model.filters.FilterBank` (None without a
filter): each step the raw readings pass through it and F acts on what comes out; the
step still returns the raw readings.

=============  =============================================================
name           model
=============  =============================================================
``kinematic``  noisy readings, ``v_i = max(F(s_i), 0)``, Euler unicycle step
``sde``        the closed-loop SDE of eqs. (3)-(5), Euler–Maruyama
``physics``    pymunk rigid bodies with wheel forces and obstacles
=============  =============================================================

:func:`register_backend` adds one; :func:`backend_names` is the one list of names
(the CLI's choices, the scenario checks).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.controllers import Controller
from bvphys.model.filters import FilterBank
from bvphys.model.sensors import noisy_readings
from bvphys.model.world import World
from bvphys.sim.kinematic import kinematic_step
from bvphys.sim.sde import filtered_sde_step, sde_step

FloatArray = NDArray[np.float64]

#: ``step(poses (B,3), eps (B,2)) -> (new_poses (B,3), readings (B,2), wheels (B,2))``
Stepper = Callable[[FloatArray, FloatArray], tuple[FloatArray, FloatArray, FloatArray]]
#: ``contacts() -> (B,)`` control steps spent touching an obstacle.
Contacts = Callable[[], NDArray[np.int64]]
#: ``make(world, controller, sigma (B,), h, poses0 (B,3), horizon, sensor) -> (step, contacts)``
BackendFactory = Callable[
    [World, Controller, FloatArray, float, FloatArray, float, FilterBank | None],
    tuple[Stepper, Contacts],
]

#: ``horizon`` for runs of no set length (the live viewer, the environments): time units.
UNBOUNDED_HORIZON = 1e6

_REGISTRY: dict[str, BackendFactory] = {}
#: Backends the compiled kernels (:mod:`bvphys.kernels`) can run.
COMPILED = ("kinematic", "sde")


def register_backend(name: str, factory: BackendFactory) -> None:
    """Make ``factory`` available as backend ``name``."""
    _REGISTRY[name] = factory


def backend_names() -> tuple[str, ...]:
    """The registered backends, in registration order."""
    return tuple(_REGISTRY)


def check_backend(name: str, where: str = "backend") -> str:
    """``name`` if it is a registered backend, else a one-line error naming the choices."""
    if name not in _REGISTRY:
        raise BvphysError(f"unknown {where} {name!r}; choose one of {', '.join(_REGISTRY)}")
    return name


def make_stepper(
    backend: str,
    world: World,
    controller: Controller,
    sigma: FloatArray,
    h: float,
    poses0: FloatArray,
    horizon: float = 60.0,
    sensor: FilterBank | None = None,
) -> tuple[Stepper, Contacts]:
    """The step function of ``backend`` and its contact counter (see the module docstring)."""
    make = _REGISTRY[check_backend(backend)]
    return make(world, controller, sigma, h, poses0, horizon, sensor)


def no_contacts(b: int) -> Contacts:
    """A contact counter that always says zero ``(B,)`` (backends without obstacles)."""

    def contacts() -> NDArray[np.int64]:
        return np.zeros(b, dtype=np.int64)

    return contacts


def _kinematic(
    world: World,
    controller: Controller,
    sigma: FloatArray,
    h: float,
    poses0: FloatArray,
    _: float,
    sensor: FilterBank | None,
) -> tuple[Stepper, Contacts]:
    stim, veh, noise = world.stimulus, world.vehicle, world.noise

    def step(p: FloatArray, eps: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return kinematic_step(stim, controller, veh, noise, sigma, p, eps, h, sensor)

    return step, no_contacts(poses0.shape[0])


def _sde(
    world: World,
    controller: Controller,
    sigma: FloatArray,
    h: float,
    poses0: FloatArray,
    _: float,
    sensor: FilterBank | None,
) -> tuple[Stepper, Contacts]:
    stim, veh, noise = world.stimulus, world.vehicle, world.noise

    def step(p: FloatArray, eps: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        readings = noisy_readings(stim, veh, noise, sigma, p, eps, h)
        if sensor is not None:  # the 5-D SDE (bvphys.sim.sde.filtered_sde_step)
            new, wheels = filtered_sde_step(controller, veh, sensor, p, readings, h)
            return new, readings, wheels
        return (
            sde_step(stim, controller, veh, noise, sigma, p, eps, h),
            readings,
            veh.wheel_speeds(controller, readings),
        )

    return step, no_contacts(poses0.shape[0])


def _physics(
    world: World,
    controller: Controller,
    sigma: FloatArray,
    h: float,
    poses0: FloatArray,
    horizon: float,
    sensor: FilterBank | None,
) -> tuple[Stepper, Contacts]:
    from bvphys.sim.physics import PhysicsBatch  # pymunk only when asked for

    batch = PhysicsBatch(world, controller, sigma, h, poses0, horizon=horizon, sensor=sensor)
    return batch.step, batch.contact_counts


register_backend("kinematic", _kinematic)
register_backend("sde", _sde)
register_backend("physics", _physics)

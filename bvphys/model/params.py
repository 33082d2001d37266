"""The model's parameters as frozen dataclasses, and the step count.

The paper's defaults (and ``MODEL.md``'s choices for what the paper leaves out) live
here, once, as dataclass defaults. Scenario files override them
(`bvphys.io.scenario`). Derived values are properties, never stored copies.

- `vehicle` (key delta; default 0.1): sensor separation (length)
- `vehicle` (key wheelbase; default 0.045): wheel separation d (length); MODEL.md fit
- `vehicle` (key v_max; default none): top wheel speed (speed); the ladder's body: 4
- `noise` (key sigma; default 0.0): noise intensity (stimulus * sqrt(time)), eq. (1)
- `noise` (key form; default constant): sigma(s) = sigma * (offset + slope * s)
- `physics` (key mass, ...): the rigid-body backend (`PhysicsParams`)

The time step and duration (``[sim]``) are scenario settings
(`bvphys.io.scenario.SimParams`); `steps_for` is the one step count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.floats import as_float64

#: Largest noise intensity (and noise-form coefficient) accepted: stimulus sqrt(time).
#: Beyond it every reading is noise and the arithmetic overflows.
MAX_SIGMA = 1e3
#: Largest chassis mass accepted (mass units): the servo and friction gains scale with it.
MAX_MASS = 1e6
#: Largest length accepted for the vehicle's geometry, and farthest start from the
#: origin (length units). At 1e3 the paper's field across the sensors, delta |grad S| ~
#: 2 delta g0 / (eta r^3) ~ 3e-9, is some 1e7 times below the reading noise at sigma =
#: 0.01: farther out no stimulus matters, and a number like 1e300 only overflows.
MAX_LENGTH = 1e3
#: Largest top wheel speed accepted (speed units).
MAX_SPEED = 1e3


def positive(name: str, value: float) -> None:
    """Reject a non-positive (or non-finite) value of parameter ``name``."""
    if not (math.isfinite(value) and value > 0):
        raise BvphysError(f"{name} must be a positive number, got {value}")


def choice(name: str, value: object, choices: tuple[str, ...]) -> None:
    """Reject a ``value`` of setting ``name`` that is not one of ``choices`` (the one
    validator of names: scenarios, training settings, environment settings)."""
    if value not in choices:
        raise BvphysError(f"unknown {name} {value!r}; choose one of {', '.join(choices)}")


def at_most(name: str, value: float, top: float) -> None:
    """Reject a value of parameter ``name`` larger than ``top`` in size."""
    if not abs(value) <= top:
        raise BvphysError(f"{name} must be at most {top:g} in size, got {value}")


def non_negative(name: str, value: float) -> None:
    """Reject a negative (or non-finite) value of parameter ``name``."""
    if not (math.isfinite(value) and value >= 0):
        raise BvphysError(f"{name} must be >= 0 (a finite number), got {value}")


@dataclass(frozen=True)
class VehicleParams:
    """Geometry of vehicle 3a (Fig. 1).

    Attributes:
        delta: distance between the two sensors (length units). Paper: 0.1.
        wheelbase: distance d between the wheels (length units). Not printed in the
            paper; 0.045 is MODEL.md's fit to the naive-controller tables.
        clip_wheels: each wheel speed is ``max(F(s), 0)`` (and the sde backend's forward
            displacement is clipped at 0), as MODEL.md fixes; false gives the unclipped
            model of eq. (5), for the kinematic-vs-sde comparison (the compiled kernels
            clip, so an unclipped run takes the numpy path).
        v_max: the top wheel speed (speed units), or None for no top (the paper's
            experiments clip at 0 alone). MODEL.md's ladder gives every class the same
            body with ``v_max = 4``, the naive line's top speed F(0). Applies only with
            ``clip_wheels``.
    """

    delta: float = 0.1
    wheelbase: float = 0.045
    clip_wheels: bool = True
    v_max: float | None = None

    def wheel_speeds(self, controller: Any, readings: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(B, 2)`` wheel commands of ``readings (B, 2)``: ``max(F(s), 0)`` (MODEL.md: no
        backward motion), or ``F(s)`` itself with ``clip_wheels = false``."""
        return self.clip(controller.F(readings))

    def clip(self, commands: NDArray[np.float64]) -> NDArray[np.float64]:
        """The wheel speeds ``(B, 2)`` the body turns for commands ``(B, 2)`` (speed
        units): ``max(command, 0)`` (no backward motion) and at most ``v_max`` where it
        is set, or as commanded with ``clip_wheels = false``."""
        if not self.clip_wheels:
            return commands
        if self.v_max is None:
            return np.maximum(commands, 0.0)
        return np.clip(commands, 0.0, self.v_max)

    def __post_init__(self) -> None:
        positive("vehicle.delta", self.delta)
        positive("vehicle.wheelbase", self.wheelbase)
        at_most("vehicle.delta", self.delta, MAX_LENGTH)
        at_most("vehicle.wheelbase", self.wheelbase, MAX_LENGTH)
        if self.v_max is not None:
            positive("vehicle.v_max", self.v_max)
            at_most("vehicle.v_max", self.v_max, MAX_SPEED)


@dataclass(frozen=True)
class NoiseParams:
    """Sensor noise intensity ``sigma(s) = sigma * (offset + slope * s)`` (eqs. 1-2).

    ``form`` picks ``(offset, slope)``: ``constant`` = (1, 0) (the paper's default),
    ``proportional`` = (0, 1), ``affine`` = the given ``offset`` and ``slope``.
    Discretised with step h the reading is ``S + sigma(S) * eps / sqrt(h)``,
    ``eps ~ N(0, 1)`` (MODEL.md).
    """

    #: noise intensity (the paper's sigma; 0 = noise-free)
    sigma: float = 0.0
    #: `constant` (offset 1, slope 0), `proportional` (0, 1) or `affine` (offset and slope below)
    form: Literal["constant", "proportional", "affine"] = "constant"
    #: the affine form's constant part
    offset: float = 1.0
    #: the affine form's part proportional to the true stimulus
    slope: float = 0.0

    def __post_init__(self) -> None:
        non_negative("noise.sigma", self.sigma)
        at_most("noise.sigma", self.sigma, MAX_SIGMA)
        at_most("noise.offset", self.offset, MAX_SIGMA)
        at_most("noise.slope", self.slope, MAX_SIGMA)
        if self.form not in ("constant", "proportional", "affine"):
            raise BvphysError(
                f"noise.form must be constant, proportional or affine, got {self.form!r}"
            )

    @property
    def coefficients(self) -> tuple[float, float]:
        """``(offset, slope)`` of the shape ``g(s) = offset + slope * s``."""
        if self.form == "constant":
            return (1.0, 0.0)
        if self.form == "proportional":
            return (0.0, 1.0)
        return (self.offset, self.slope)

    def shape(self, s: NDArray[np.float64]) -> NDArray[np.float64]:
        """``g(s)`` with ``sigma(s) = sigma * g(s)``; same shape as ``s``."""
        c0, c1 = self.coefficients
        return c0 + c1 * s

    def dshape(self, s: NDArray[np.float64]) -> NDArray[np.float64]:
        """``g'(s)``; same shape as ``s``."""
        return np.full_like(as_float64(s), self.coefficients[1])


#: Table II: success when the true stimulus is at least this (within ~0.9 of the source).
SUCCESS_THRESHOLD = 3.3
#: Largest chassis radius (length units): a disc wider than the arena of the stimulus
#: (the source's field is 1/17 of its peak 8 units out) is no vehicle.
MAX_RADIUS = 10.0
#: Most physics sub-steps per control step: the servo is dead-beat in one sub-step, and
#: 1000 resolve a 4 units/s vehicle to 0.2 mm at h = 0.05.
MAX_SUBSTEPS = 1000
#: Most steps one run may take (a guard against a tiny h or a huge duration).
MAX_STEPS = 10_000_000
#: Most vehicles one batch may hold (memory: a few hundred MB unrecorded).
MAX_BATCH = 10_000_000


def steps_for(duration: float, h: float) -> int:
    """``round(duration / h)``, at least 1; refuses more than `MAX_STEPS`."""
    n = duration / h
    if not n <= MAX_STEPS:
        raise BvphysError(
            f"duration {duration} with step h = {h} is {n:.3g} steps, more than the "
            f"{MAX_STEPS} one run may take; use a larger h or a shorter duration"
        )
    return max(1, int(round(n)))


@dataclass(frozen=True)
class PhysicsParams:
    """Constants of the pymunk backend (SI-like: length units, seconds, kg).

    - `mass` (default 0.5): chassis mass m (kg)
    - `radius` (default 0.03): chassis disc radius (length); the collision shape
    - `substeps` (default 10): physics sub-steps per control step h (at least; more among
      obstacles for fast controllers)
    - `servo_gain` (default 1.0): drive gain as a fraction of the dead-beat gain ``m / (2
      dt)`` (1 = stiff: the wheel reaches its command in one sub-step); force per wheel ``k
      (v_cmd - u_wheel)``
    - `max_drive_force` (default inf): bound on each wheel's drive force (N)
    - `friction_limit` (default inf): bound on each wheel's lateral friction force (N); 0 =
      no grip, the vehicle slides freely
    - `lateral_gain` (default 1.0): lateral friction as a fraction of the dead-beat gain;
      cancels the wheel's sideways velocity
    - `elasticity` (default 0.0): restitution of chassis-obstacle contacts
    - `contact_friction` (default 0.5): Coulomb friction of chassis-obstacle contacts
    - `start_at_rest` (default false): start from rest instead of rolling at the first
      commanded speeds (the kinematic model's start)

    The moment of inertia is ``m (d/2)^2`` (mass at the wheels): with it the same
    gain is dead-beat for both the forward and the turning mode.
    """

    mass: float = 0.5
    radius: float = 0.03
    substeps: int = 10
    servo_gain: float = 1.0
    max_drive_force: float = math.inf
    friction_limit: float = math.inf
    lateral_gain: float = 1.0
    elasticity: float = 0.0
    contact_friction: float = 0.5
    start_at_rest: bool = False

    def __post_init__(self) -> None:
        positive("physics.mass", self.mass)
        at_most("physics.mass", self.mass, MAX_MASS)
        positive("physics.radius", self.radius)
        at_most("physics.radius", self.radius, MAX_RADIUS)
        if not 1 <= self.substeps <= MAX_SUBSTEPS:
            raise BvphysError(
                f"physics.substeps must be in 1..{MAX_SUBSTEPS} (a sub-step shorter than "
                f"h / {MAX_SUBSTEPS} resolves nothing the servo does), got {self.substeps}"
            )
        if not 0 < self.servo_gain <= 2:
            raise BvphysError(
                f"physics.servo_gain must be in (0, 2] (stability), got {self.servo_gain}"
            )
        if not 0 <= self.lateral_gain <= 2:
            raise BvphysError(f"physics.lateral_gain must be in [0, 2], got {self.lateral_gain}")
        non_negative("physics.friction_limit", min(self.friction_limit, 1e300))
        positive("physics.max_drive_force", min(self.max_drive_force, 1e300))
        non_negative("physics.elasticity", self.elasticity)
        non_negative("physics.contact_friction", self.contact_friction)

"""The world a vehicle lives in, as data: stimulus, body, noise, obstacles, physics.

`World` bundles everything but the controller; every simulator takes one. The
loss criterion of Section II-A (`heading_ok`) is a property of the world's
stimulus, so it lives here too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from bvphys.model.obstacles import Obstacle
from bvphys.model.params import NoiseParams, PhysicsParams, VehicleParams
from bvphys.model.sensors import add_noise, true_readings
from bvphys.model.stimulus import Stimulus
from bvphys.model.swarm import Swarm, light_readings

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class World:
    """Everything about the environment and the vehicle body, apart from the controller.

    Attributes:
        stimulus: the field S(x) (one or several sources).
        vehicle: sensor separation delta and wheelbase d (length units).
        noise: the sensor noise form and default intensity sigma (eqs. 1-2).
        obstacles: static shapes (only the physics backend collides with them).
        physics: constants of the rigid-body backend.
        swarm: several vehicles per world that collide and may see each other's light
            (`bvphys.model.swarm`; only the physics backend models them), or None:
            every vehicle alone in its world.
    """

    stimulus: Stimulus = field(default_factory=Stimulus)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    noise: NoiseParams = field(default_factory=NoiseParams)
    obstacles: tuple[Obstacle, ...] = ()
    physics: PhysicsParams = field(default_factory=PhysicsParams)
    swarm: Swarm | None = None

    @property
    def interacts(self) -> bool:
        """Whether its vehicles touch or see each other (a swarm that `Swarm.interacts`)."""
        return self.swarm is not None and self.swarm.interacts

    @property
    def fixed_light(self) -> bool:
        """Whether the world's own stimulus shines (always, outside a dark swarm)."""
        return self.swarm is None or self.swarm.fixed_light

    @property
    def centre(self) -> tuple[float, float]:
        """The primary source's centre ``(cx, cy)`` (length units): episode starts are
        placed around it and aimed at it."""
        return self.stimulus.sources[0].centre


def sensed(world: World, poses: FloatArray) -> FloatArray:
    """``(B, 2)`` the noise-free readings (left, right) at poses ``(B, 3)``: the fixed
    light (`Stimulus`, where it shines) plus, in a swarm, the other vehicles' light
    (`bvphys.model.swarm.light_readings`)."""
    delta = world.vehicle.delta
    if world.swarm is None:
        return true_readings(world.stimulus, poses, delta)
    own = light_readings(world.swarm, poses, delta)
    if world.swarm.fixed_light:
        own = own + true_readings(world.stimulus, poses, delta)
    return own


def sensed_noisy(
    world: World, sigma: FloatArray | float, poses: FloatArray, eps: FloatArray, h: float
) -> FloatArray:
    """``(B, 2)`` the noisy readings (eqs. 1-2) of the field `sensed` gives, with
    standard normals ``eps (B, 2)``, intensity ``sigma`` (scalar or ``(B,)``) and step
    ``h``."""
    return add_noise(sensed(world, poses), sigma, world.noise, eps, h)


def still_on(world: World, poses: FloatArray) -> BoolArray:
    """``(B,)`` the loss criterion of the world at poses ``(B, 3)``: `heading_ok` on the
    fixed light; all true where no fixed light shines (nothing to lose)."""
    if not world.fixed_light:
        return np.ones(poses.shape[0], dtype=bool)
    return heading_ok(world.stimulus, poses)


def heading_ok(stimulus: Stimulus, poses: FloatArray) -> BoolArray:
    """``(B,)``: heading within 90 degrees of the stimulus gradient (``e_h . grad S >= 0``)
    at poses ``(B, 3)``; a vehicle for which it is false has *lost* the source."""
    gx, gy = stimulus.grad(poses[:, 0], poses[:, 1])
    return np.cos(poses[:, 2]) * gx + np.sin(poses[:, 2]) * gy >= 0.0

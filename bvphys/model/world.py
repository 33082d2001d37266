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
from bvphys.model.stimulus import Stimulus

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
    """

    stimulus: Stimulus = field(default_factory=Stimulus)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    noise: NoiseParams = field(default_factory=NoiseParams)
    obstacles: tuple[Obstacle, ...] = ()
    physics: PhysicsParams = field(default_factory=PhysicsParams)

    @property
    def centre(self) -> tuple[float, float]:
        """The primary source's centre ``(cx, cy)`` (length units): episode starts are
        placed around it and aimed at it."""
        return self.stimulus.sources[0].centre


def heading_ok(stimulus: Stimulus, poses: FloatArray) -> BoolArray:
    """``(B,)``: heading within 90 degrees of the stimulus gradient (``e_h . grad S >= 0``)
    at poses ``(B, 3)``; a vehicle for which it is false has *lost* the source."""
    gx, gy = stimulus.grad(poses[:, 0], poses[:, 1])
    return np.cos(poses[:, 2]) * gx + np.sin(poses[:, 2]) * gy >= 0.0

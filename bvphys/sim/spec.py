"""A run's constants: one frozen `RunSpec` (the parameters ``step`` is given)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bvphys.model.protocol import Controller
from bvphys.model.world import World

FloatArray = NDArray[np.float64]

#: ``horizon`` for runs of no set length (the live viewer, the environments): time units.
UNBOUNDED_HORIZON = 1e6


@dataclass(frozen=True)
class RunSpec:
    """Everything constant over a run (the parameters passed into ``step``).

    Attributes:
        world: stimulus, body, noise form, obstacles, physics constants.
        controller: the controller (its parameters; its state is the run's).
        sigma: ``(B,)`` noise intensities.
        h: control step (time units).
        terminate: stop lost vehicles (training episodes) instead of letting them drive on.
        moving_only: count eq. (11)'s reward only while ``v > 0`` (the paper).
        horizon: the longest time the vehicles will drive (time units; physics lanes).
        noise_index: ``(B,)`` the noise column of each vehicle (common random numbers), or
            None for column b.
        engine: ``auto`` | ``numpy`` | ``compiled`` (see `bvphys.sim.simulate`).
        threads: threads for the compiled kernels.
        lane_extent: the farthest start from the origin the physics lanes are laid out
            for (length units), or None for the batch's own (`bvphys.sim.physics.Lanes`).
    """

    world: World
    controller: Controller
    sigma: FloatArray
    h: float
    terminate: bool = False
    moving_only: bool = True
    horizon: float = UNBOUNDED_HORIZON
    noise_index: NDArray[np.intp] | None = None
    engine: str = "auto"
    threads: int = 1
    lane_extent: float | None = None

    @property
    def batch_size(self) -> int:
        return int(self.sigma.shape[0])

    @property
    def n_noise(self) -> int:
        """Columns of standard normals drawn per step (``max(noise_index) + 1`` or B)."""
        if self.noise_index is None:
            return self.batch_size
        return int(self.noise_index.max()) + 1

"""One physics control step at a time through the backend's own ``init`` / ``step``."""

from __future__ import annotations

import numpy as np

from bvphys.kernels import Record
from bvphys.sim.backends import RunSpec, make_backend


class Stepper:
    """The physics backend for B vehicles, stepped one control step per call; ``batch``
    is its :class:`~bvphys.sim.physics.Space` (the bodies)."""

    def __init__(self, world, controller, sigma, h, poses0, horizon=60.0, kernels=True, seed=0):
        spec = RunSpec(
            world,
            controller,
            np.asarray(sigma, float),
            h,
            horizon=horizon,
            engine="auto" if kernels else "numpy",
        )
        self.backend = make_backend("physics", spec)
        # steppers of one seed share their step noise (init draws the key)
        self.state = self.backend.init(np.asarray(poses0, float), np.random.default_rng(seed))
        self.batch = self.state.space
        b = poses0.shape[0]
        self._rec = Record(
            np.empty((1, b, 3)), np.empty((1, b, 2)), np.empty((1, b, 2)), np.empty((1, b), bool)
        )

    def step(self):
        """``(poses (B, 3), readings (B, 2), wheels (B, 2))`` after one step (the state's
        step noise)."""
        self.state = self.backend.step(self.state, 1, self._rec)
        return self.state.poses, self._rec.readings[0].copy(), self._rec.wheels[0].copy()

"""The physics backend's bodies where nothing can touch them, stepped by a compiled twin.

In a world without obstacles (and outside a colliding swarm) a vehicle has no shape:
pymunk only integrates it. `FreeBodies` keeps the B bodies' state in one array and
runs a whole control step's sub-steps in `bvphys.kernels.bodies.free_substeps`, the
same wheel forces and the same integrator expressions as pymunk's step, so it is the
pymunk backend bit for bit (tested) at a fraction of the cost (four pymunk calls per
sub-step become one kernel call per control step). The physics backend uses it where
the engine is ``auto`` and the world allows; ``engine = "numpy"`` keeps pymunk (the
reference).
"""

from __future__ import annotations

import copy

import numpy as np
from numpy.typing import NDArray

from bvphys.kernels.bodies import free_substeps
from bvphys.model.world import World
from bvphys.sim.contact import servo_gains

FloatArray = NDArray[np.float64]


class FreeBodies:
    """B shape-free vehicle bodies (module docstring); the interface of
    `bvphys.sim.physics.Space`.

    Args:
        world: the body and physics constants (no obstacles, no colliding swarm).
        top: unused (no contact to size sub-steps for); kept for the interface.
        h: control step (time units).
        poses0: start poses ``(B, 3)``.
    """

    def __init__(self, world: World, top: float, h: float, poses0: FloatArray) -> None:
        p = world.physics
        self.world, self.h, self.top_speed = world, h, top
        self.b = poses0.shape[0]
        self.substeps = p.substeps
        self.dt = h / self.substeps
        self.half_d = 0.5 * world.vehicle.wheelbase
        self.k, self.k_lat = servo_gains(p, self.dt)
        self.m_inv = 1.0 / p.mass
        self.i_inv = 1.0 / (p.mass * self.half_d**2)
        self.max_drive, self.friction_limit = p.max_drive_force, p.friction_limit
        self._st = np.zeros((self.b, 6))
        # as pymunk stores a body placed at (x + 0, y + 0) (the lanes' zero offset)
        self._st[:, 0] = poses0[:, 0] + 0.0
        self._st[:, 1] = poses0[:, 1] + 0.0
        self._st[:, 2] = poses0[:, 2]
        self._rolling = world.physics.start_at_rest

    def copy(self) -> FreeBodies:
        new = copy.copy(self)
        new._st = self._st.copy()
        return new

    def check_horizon(self, t: float) -> None:
        """No lanes: any duration is fine."""

    def state(self) -> FloatArray:
        """``(B, 6)``: x, y, theta, vx, vy, omega."""
        return self._st.copy()

    def poses(self) -> FloatArray:
        return self._st[:, :3].copy()

    def current_poses(self) -> FloatArray:
        return self.poses()

    def drive(self, wheels: FloatArray) -> FloatArray:
        """One control step with commanded wheel speeds ``(B, 2)``; returns poses ``(B, 3)``."""
        if not self._rolling:  # start rolling at the first commands, as Space does
            v = 0.5 * (wheels[:, 0] + wheels[:, 1])
            om = (wheels[:, 1] - wheels[:, 0]) / (2 * self.half_d)
            th = self._st[:, 2]
            self._st[:, 3], self._st[:, 4], self._st[:, 5] = v * np.cos(th), v * np.sin(th), om
            self._rolling = True
        free_substeps(
            self._st, np.ascontiguousarray(wheels, dtype=np.float64), self.half_d, self.k,
            self.k_lat, self.max_drive, self.friction_limit, self.m_inv, self.i_inv, self.dt,
            self.substeps,
        )  # fmt: skip
        return self.poses()

    def place(self, index: NDArray[np.intp], poses: FloatArray) -> None:
        """Move vehicles ``index`` to ``poses (k, 3)`` at rest."""
        idx = np.asarray(index, dtype=np.intp)
        self._st[idx, 0] = poses[:, 0] + 0.0
        self._st[idx, 1] = poses[:, 1] + 0.0
        self._st[idx, 2] = poses[:, 2]
        self._st[idx, 3:] = 0.0
        self._rolling = True  # a placed vehicle starts at rest, as in Space

    def contact_counts(self) -> NDArray[np.int64]:
        """``(B,)`` zeros: nothing to touch."""
        return np.zeros(self.b, dtype=np.int64)

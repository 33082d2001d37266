"""M swarm worlds stepped together: one pymunk space per world.

A `Crowd` is what the physics backend's bodies are where vehicles collide with each
other (`bvphys.model.swarm`): a batch of B = M N vehicles is M worlds of N, world m
the vehicles ``m N ... (m + 1) N - 1``, each world a `bvphys.sim.physics.Space` of
its own holding its N chassis discs (and its own copy of the obstacles). A world's space
is built and stepped exactly as a run of that world alone builds and steps it, so world
m of a crowd moves as one world run by itself does, bit for bit (the contact solver
visits a space's contacts in an order that depends on every shape in it: worlds sharing
one space as lanes would not keep that).

The wheel forces of all M worlds are one kernel call per world and sub-step (N vehicles
each); the loop runs over worlds, never over vehicles.
"""

from __future__ import annotations

import copy

import numpy as np
from numpy.typing import NDArray

from bvphys.model.world import World
from bvphys.sim.physics import Space

FloatArray = NDArray[np.float64]


class Crowd:
    """M worlds of N colliding vehicles (module docstring); the interface of
    `bvphys.sim.physics.Space`, batch-first over worlds x vehicles.

    Args:
        world: the world (its ``swarm.size`` is N).
        top: the largest wheel speed commanded (speed units; sets the sub-steps).
        h: control step (time units).
        poses0: ``(M N, 3)`` start poses.
        horizon: unused by the worlds (one world needs no lanes); kept for the interface.
        kernels: compute the wheel forces in the compiled kernel.
    """

    def __init__(
        self,
        world: World,
        top: float,
        h: float,
        poses0: FloatArray,
        horizon: float = 60.0,
        kernels: bool = True,
    ) -> None:
        assert world.swarm is not None
        self.world, self.h, self.top_speed, self.horizon = world, h, top, horizon
        self.n = n = world.swarm.size
        self.m = world.swarm.worlds(poses0.shape[0])
        self.b = poses0.shape[0]
        self.worlds = [
            Space(world, top, h, poses0[i * n : (i + 1) * n], horizon, kernels)
            for i in range(self.m)
        ]
        self.substeps = self.worlds[0].substeps
        self.dt = self.worlds[0].dt

    def _cut(self, arr: FloatArray) -> list[FloatArray]:
        n = self.n
        return [arr[i * n : (i + 1) * n] for i in range(self.m)]

    def copy(self) -> Crowd:
        """A crowd of its own (each world's space copied, `Space.copy`)."""
        new = copy.copy(self)
        new.worlds = [w.copy() for w in self.worlds]
        return new

    def check_horizon(self, t: float) -> None:
        """One world per space has no lanes to outrun: any duration is fine."""

    def state(self) -> FloatArray:
        """``(B, 6)``: x, y, theta, vx, vy, omega."""
        return np.concatenate([w.state() for w in self.worlds])

    def poses(self) -> FloatArray:
        return self.state()[:, :3]

    def drive(self, wheels: FloatArray) -> FloatArray:
        """One control step with commanded wheel speeds ``(B, 2)``; returns poses ``(B, 3)``."""
        return np.concatenate([w.drive(c) for w, c in zip(self.worlds, self._cut(wheels))])

    def current_poses(self) -> FloatArray:
        """``(B, 3)`` poses now."""
        return np.concatenate([w.current_poses() for w in self.worlds])

    def place(self, index: NDArray[np.intp], poses: FloatArray) -> None:
        """Move vehicles ``index`` (batch rows) to ``poses (k, 3)`` at rest."""
        index = np.asarray(index, dtype=np.intp)
        for m, w in enumerate(self.worlds):
            mine = (index // self.n) == m
            if mine.any():
                w.place(index[mine] - m * self.n, poses[mine])

    def contact_counts(self) -> NDArray[np.int64]:
        """``(B,)`` control steps in which each vehicle touched an obstacle or another
        vehicle."""
        return np.concatenate([w.contact_counts() for w in self.worlds])

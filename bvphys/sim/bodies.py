"""The physics backend's body in the closed loop, and which bodies a run gets.

`PhysicsBody` senses at the bodies' own poses (the fixed light and, in a swarm, the
other vehicles' light) and moves them one control step. Its ``space`` makes a run's
bodies: a `bvphys.sim.physics.Space` (pymunk; lanes among obstacles), a
`bvphys.sim.crowd.Crowd` (one pymunk space per world where vehicles collide), or,
where nothing has a shape and the engine is not ``numpy``, the compiled twin of pymunk's
step `bvphys.sim.freebodies.FreeBodies` (the same numbers, bit for bit).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.model.world import sensed_noisy
from bvphys.sim.contact import Lanes, colliding, top_speed
from bvphys.sim.crowd import Crowd
from bvphys.sim.physics import Space
from bvphys.sim.spec import RunSpec

FloatArray = NDArray[np.float64]


class PhysicsBody:
    """The physics backend's body in the closed loop (module docstring): ``sense`` at the
    bodies' own poses, ``move`` one control step of the bodies the run holds."""

    def __init__(self, spec: RunSpec) -> None:
        self.spec = spec

    def space(self, poses0: FloatArray) -> Any:
        """The bodies of a new run at ``poses0 (B, 3)``: a `Space`, a
        `bvphys.sim.crowd.Crowd` of one space per world where vehicles collide, or,
        where nothing has a shape and the engine is not ``numpy``, the compiled twin
        of pymunk's step `bvphys.sim.freebodies.FreeBodies`."""
        sp = self.spec
        w = sp.world
        collide = colliding(w)
        needs = bool(w.obstacles) or collide
        top = top_speed(w, sp.controller, sp.sigma, sp.h) if needs else 0.0
        if not needs and sp.engine != "numpy":
            from bvphys.sim.freebodies import FreeBodies  # pymunk's step, compiled

            return FreeBodies(w, top, sp.h, poses0)
        if collide:
            return Crowd(w, top, sp.h, poses0, sp.horizon, sp.engine != "numpy")
        lanes = Lanes(sp.noise_index, sp.lane_extent)
        return Space(w, top, sp.h, poses0, sp.horizon, sp.engine != "numpy", lanes)

    def sense(self, poses: FloatArray, space: Any, eps: FloatArray) -> FloatArray:
        w, sp = self.spec.world, self.spec
        now = space.current_poses()  # the bodies' own state is the truth
        return sensed_noisy(w, sp.sigma, now, eps, sp.h)

    def move(self, poses: FloatArray, space: Any, wheels: FloatArray) -> FloatArray:
        return space.drive(wheels)

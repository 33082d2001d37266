"""A controller written outside bvphys, as a user writes one: no bvphys import, no base
class, only ``init`` and ``act`` (and, to be trained, ``theta`` / ``bounds`` /
``with_theta``). The tests drive it through every door a controller has.

``Smoothed`` low-pass filters each reading with its own memory (the state: a plain
array) and drives each wheel with the line ``a (s0 - s~)``: the naive line on averaged
readings. It starts its memory at the first readings.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class Smoothed:
    """``v_i = a (s0 - s~_i)``, ``s~ <- s~ + k (s - s~)`` per sensor (k per step)."""

    a: float = 1.0
    s0: float = 4.0
    k: float = 0.2

    def init(self, readings: np.ndarray, h: float) -> np.ndarray:
        return np.array(readings, dtype=float)

    def act(self, state: np.ndarray, readings: np.ndarray, h: float):  # type: ignore[no-untyped-def]
        new = state + self.k * (readings - state)
        return self.a * (self.s0 - new), new

    # what the trainer's CMA-ES needs (capability "parameters")
    @property
    def theta(self) -> np.ndarray:
        return np.array([self.a, self.s0])

    @property
    def bounds(self) -> np.ndarray:
        return np.array([[0.05, 5.0], [2.0, 6.0]])

    def with_theta(self, theta: np.ndarray) -> Smoothed:
        return replace(self, a=float(theta[0]), s0=float(theta[1]))


class Memoryless:
    """The naive line ``4 - s`` with no state at all, as a plain class."""

    def init(self, readings, h):  # type: ignore[no-untyped-def]
        return None

    def act(self, state, readings, h):  # type: ignore[no-untyped-def]
        return 4.0 - readings, None

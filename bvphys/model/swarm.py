"""Swarms: several vehicles in one world, which collide and may see each other's light.

MODEL.md, "Swarms": a world may hold N vehicles. Their chassis discs (radius
``physics.radius``) collide with each other and with the obstacles (the physics backend
alone models contact; the kinematic and sde backends refuse such a world). Optionally
each vehicle emits light: vehicle j is a source

    S_j(x) = g_v / (1 + eta_v |x - x_j|^2)

moving with its centre ``x_j`` (default ``g_v = 1``, a quarter of the paper's fixed
light, and ``eta_v = 10``: half height at ``1 / sqrt(10) ~ 0.32``). A sensor reads the
fixed light (where the world keeps it, ``fixed_light``) plus every *other* vehicle's
light of its own world; a vehicle never senses its own. The noise law is unchanged:
``sigma(S)`` at the summed S (eqs. 1-2).

A batch of B vehicles in swarm worlds of N is ``M = B / N`` worlds, world m holding the
vehicles ``m N ... (m + 1) N - 1`` (batch-first over worlds x vehicles). Worlds never
see or touch each other.

The crowd start (`crowd_start`): N vehicles equally spaced on the circle through the
Table II start around the source, each the Table II start rotated about the source, so
that N = 1 is the Table II start itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.params import positive
from bvphys.model.sensors import sensor_positions
from bvphys.model.stimulus import MAX_FIELD

FloatArray = NDArray[np.float64]

#: Most vehicles one world may hold (the light sums are O(N^2) per world and step).
MAX_SWARM = 1000


@dataclass(frozen=True)
class VehicleLight:
    """The light every vehicle of a swarm emits: ``g0 / (1 + eta |x - x_j|^2)``.

    Attributes:
        g0: peak of one vehicle's light at its centre (stimulus units), > 0.
        eta: its fall-off rate (1 / length^2), > 0.
    """

    g0: float = 1.0
    eta: float = 10.0

    def __post_init__(self) -> None:
        for name in ("g0", "eta"):
            v = getattr(self, name)
            positive(f"swarm.light.{name}", v)
            if v > MAX_FIELD:
                raise BvphysError(f"swarm.light.{name} must be at most {MAX_FIELD:g}, got {v}")


@dataclass(frozen=True)
class Swarm:
    """N vehicles per world (module docstring).

    Attributes:
        size: vehicles per world N (a batch holds B = M N of them, M worlds).
        collide: the chassis discs collide with each other (physics backend).
        light: the light each vehicle emits, or None for dark vehicles.
        fixed_light: whether the world's own stimulus shines (false: the vehicles see
            only each other's light; no vehicle is then ever *lost*, the loss criterion
            being a heading off the fixed source).
    """

    size: int = 1
    collide: bool = True
    light: VehicleLight | None = None
    fixed_light: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.size, int) and 1 <= self.size <= MAX_SWARM):
            raise BvphysError(f"swarm.size must be an integer in 1..{MAX_SWARM}, got {self.size}")
        if not self.fixed_light and self.light is None:
            raise BvphysError(
                "a swarm without the fixed light needs swarm.light: otherwise the vehicles "
                "sense nothing at all"
            )

    @property
    def interacts(self) -> bool:
        """Whether a vehicle's motion depends on the others (contact or light)."""
        return self.size > 1 and (self.collide or self.light is not None)

    def worlds(self, batch: int) -> int:
        """M, the worlds a batch of ``batch`` vehicles makes; refuses a batch that is
        not a whole number of worlds."""
        if batch % self.size:
            raise BvphysError(
                f"a swarm world holds {self.size} vehicles; a batch of {batch} is not a "
                "whole number of worlds"
            )
        return batch // self.size

    def light_peak(self) -> float:
        """The most light the other vehicles can shed on one sensor (stimulus units):
        ``(N - 1) g_v``, all of them at the sensor."""
        return 0.0 if self.light is None else (self.size - 1) * self.light.g0


def light_readings(swarm: Swarm, poses: FloatArray, delta: float) -> FloatArray:
    """``(B, 2)`` the other vehicles' light at each vehicle's two sensors (left, right)
    for poses ``(B, 3)`` of ``M = B / N`` worlds; zeros without ``swarm.light``.

    Each world's sum is one ``(N, 2, N)`` array operation (no loop over vehicles); a
    vehicle's own light is left out.
    """
    b = poses.shape[0]
    if swarm.light is None or swarm.size == 1:
        return np.zeros((b, 2))
    n, m = swarm.size, swarm.worlds(b)
    xl, yl, xr, yr = sensor_positions(poses[:, 0], poses[:, 1], poses[:, 2], delta)
    sx = np.stack([xl, xr], axis=1)  # (B, 2): left, right
    sy = np.stack([yl, yr], axis=1)
    dx = sx.reshape(m, n, 2, 1) - poses[:, 0].reshape(m, 1, 1, n)  # (M, N, 2, N)
    dy = sy.reshape(m, n, 2, 1) - poses[:, 1].reshape(m, 1, 1, n)
    lit = swarm.light.g0 / (1.0 + swarm.light.eta * (dx * dx + dy * dy))
    own = np.eye(n, dtype=bool)[None, :, None, :]
    out: FloatArray = np.where(own, 0.0, lit).sum(axis=3).reshape(b, 2)
    return out


def nearest(xy: FloatArray, n: int) -> FloatArray:
    """``(..., M, N)`` each vehicle's distance to the nearest other vehicle of its world,
    for centres ``xy (..., M N, 2)`` of worlds of ``n`` (length units; inf alone)."""
    p = xy.reshape(*xy.shape[:-2], -1, n, 2)
    d = np.hypot(p[..., :, None, 0] - p[..., None, :, 0], p[..., :, None, 1] - p[..., None, :, 1])
    d[..., np.arange(n), np.arange(n)] = np.inf
    out: FloatArray = d.min(axis=-1)
    return out


def crowd_start(
    n: int, first: tuple[float, float, float], centre: tuple[float, float] = (0.0, 0.0)
) -> FloatArray:
    """``(n, 3)`` start poses: the pose ``first`` rotated about ``centre`` by ``2 pi k /
    n``, k = 0..n-1 (MODEL.md's crowd start: equally spaced on the circle through
    ``first``, each at the same angle to the line to the source; k = 0 is ``first``)."""
    if n < 1:
        raise BvphysError(f"a crowd needs at least one vehicle, got {n}")
    phi = 2.0 * math.pi * np.arange(n) / n
    x0, y0 = first[0] - centre[0], first[1] - centre[1]
    c, s = np.cos(phi), np.sin(phi)
    theta = np.angle(np.exp(1j * (first[2] + phi)))
    return np.column_stack([centre[0] + c * x0 - s * y0, centre[1] + s * x0 + c * y0, theta])


__all__ = [
    "MAX_SWARM",
    "Swarm",
    "VehicleLight",
    "crowd_start",
    "light_readings",
    "nearest",
]

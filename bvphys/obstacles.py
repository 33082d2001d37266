"""Static obstacles and the physical constants of the rigid-body backend (no pymunk here).

Obstacles are plain frozen dataclasses, built from a scenario's ``[[obstacles]]``
array of tables. All lengths in world length units, angles in radians:

=========  ====================================================  ======================
type       keys                                                  shape
=========  ====================================================  ======================
segment    ``a = [x, y]``, ``b = [x, y]``, ``radius``             a wall (capsule)
box        ``centre = [x, y]``, ``size = [w, h]``, ``angle``      a rotated rectangle
circle     ``centre = [x, y]``, ``radius``                       a disc
polygon    ``points = [[x, y], ...]`` (convex, >= 3 points)      a convex polygon
=========  ====================================================  ======================

An ``arena`` (``[arena] half_width, half_height``) adds four walls around the origin.
Sensors are not occluded: light passes through obstacles (they only stop the body).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bvphys.config import from_mapping, non_negative, positive
from bvphys.errors import BvphysError

Point = tuple[float, float]


@dataclass(frozen=True)
class Segment:
    """A wall from ``a`` to ``b`` with half-thickness ``radius``."""

    a: Point
    b: Point
    radius: float = 0.02

    def __post_init__(self) -> None:
        positive("segment radius", self.radius)
        if math.dist(self.a, self.b) < 1e-9:
            raise BvphysError(f"degenerate segment: its ends {self.a} and {self.b} coincide")

    def vertices(self) -> list[Point]:
        return [self.a, self.b]


@dataclass(frozen=True)
class Box:
    """A rectangle of ``size = (width, height)`` centred at ``centre``, rotated by ``angle``."""

    centre: Point
    size: Point
    angle: float = 0.0

    def __post_init__(self) -> None:
        if not (self.size[0] > 0 and self.size[1] > 0):
            raise BvphysError(f"degenerate box: size must be positive, got {self.size}")

    def vertices(self) -> list[Point]:
        w, h = self.size[0] / 2, self.size[1] / 2
        c, s = math.cos(self.angle), math.sin(self.angle)
        cx, cy = self.centre
        return [
            (cx + c * px - s * py, cy + s * px + c * py)
            for px, py in ((-w, -h), (w, -h), (w, h), (-w, h))
        ]


@dataclass(frozen=True)
class Circle:
    """A disc of ``radius`` at ``centre``."""

    centre: Point
    radius: float

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise BvphysError(f"degenerate circle: radius must be > 0, got {self.radius}")

    def vertices(self) -> list[Point]:
        return [self.centre]


@dataclass(frozen=True)
class Polygon:
    """A convex polygon through ``points`` (counter-clockwise or clockwise)."""

    points: tuple[Point, ...]

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[0] < 3:
            raise BvphysError("degenerate polygon: it needs at least 3 points")
        area = 0.5 * abs(
            np.dot(pts[:, 0], np.roll(pts[:, 1], -1)) - np.dot(pts[:, 1], np.roll(pts[:, 0], -1))
        )
        if area < 1e-9:
            raise BvphysError("degenerate polygon: its points are collinear (zero area)")
        d = np.roll(pts, -1, axis=0) - pts
        cross = d[:, 0] * np.roll(d[:, 1], -1) - d[:, 1] * np.roll(d[:, 0], -1)
        if not (np.all(cross >= -1e-12) or np.all(cross <= 1e-12)):
            raise BvphysError("polygon must be convex; split a concave one into convex pieces")

    def vertices(self) -> list[Point]:
        return list(self.points)


Obstacle = Segment | Box | Circle | Polygon

_TYPES: dict[str, type[Any]] = {
    "segment": Segment,
    "box": Box,
    "circle": Circle,
    "polygon": Polygon,
}


def obstacle_from_mapping(table: Any, where: str) -> Obstacle:
    """One ``[[obstacles]]`` table -> an obstacle; ``type`` selects the kind."""
    if not isinstance(table, dict) or "type" not in table:
        raise BvphysError(f"{where} needs a type: one of {', '.join(_TYPES)}")
    kind = table["type"]
    if kind not in _TYPES:
        raise BvphysError(f"{where}.type must be one of {', '.join(_TYPES)}, got {kind!r}")
    rest = {k: v for k, v in table.items() if k != "type"}
    obstacle: Obstacle = from_mapping(_TYPES[kind], rest, where)
    return obstacle


def arena_walls(half_width: float, half_height: float, radius: float = 0.05) -> list[Segment]:
    """Four walls around ``[-half_width, half_width] x [-half_height, half_height]``."""
    positive("arena.half_width", half_width)
    positive("arena.half_height", half_height)
    w, h = half_width, half_height
    corners = [(-w, -h), (w, -h), (w, h), (-w, h)]
    return [Segment(corners[i], corners[(i + 1) % 4], radius) for i in range(4)]


def bounds(obstacles: tuple[Obstacle, ...]) -> tuple[float, float, float, float] | None:
    """``(xmin, ymin, xmax, ymax)`` over all obstacles (with their radii), or None."""
    if not obstacles:
        return None
    xs: list[float] = []
    ys: list[float] = []
    for ob in obstacles:
        r = getattr(ob, "radius", 0.0)
        for vx, vy in ob.vertices():
            xs += [vx - r, vx + r]
            ys += [vy - r, vy + r]
    return min(xs), min(ys), max(xs), max(ys)


@dataclass(frozen=True)
class PhysicsParams:
    """Constants of the pymunk backend (SI-like: length units, seconds, kg).

    ==================  =========  ==============================================
    key                 default    meaning
    ==================  =========  ==============================================
    mass                0.5        chassis mass m (kg)
    radius              0.03       chassis disc radius (length); the collision shape
    substeps            10         physics sub-steps per control step h
    servo_gain          1.0        drive gain as a fraction of the dead-beat gain
                                   ``m / (2 dt)`` (1 = stiff: the wheel reaches its
                                   command in one sub-step); force per wheel
                                   ``k (v_cmd - u_wheel)``
    max_drive_force     inf        bound on each wheel's drive force (N)
    friction_limit      inf        bound on each wheel's lateral friction force (N);
                                   0 = no grip, the vehicle slides freely
    lateral_gain        1.0        lateral friction as a fraction of the dead-beat
                                   gain; cancels the wheel's sideways velocity
    elasticity          0.0        restitution of chassis-obstacle contacts
    contact_friction    0.5        Coulomb friction of chassis-obstacle contacts
    start_at_rest       false      start from rest instead of rolling at the first
                                   commanded speeds (the kinematic model's start)
    ==================  =========  ==============================================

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
        positive("physics.radius", self.radius)
        if self.substeps < 1:
            raise BvphysError(f"physics.substeps must be >= 1, got {self.substeps}")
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

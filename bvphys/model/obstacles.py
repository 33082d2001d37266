"""Static obstacles as geometry (no pymunk here): shapes, distances, the arena, bounds.

Obstacles are plain frozen dataclasses, built from a scenario's ``[[obstacles]]``
array of tables. All lengths in world length units, angles in radians:

- `segment` (keys ``a = [x, y]``, ``b = [x, y]``, ``radius``): a wall (capsule)
- `box` (keys ``centre = [x, y]``, ``size = [w, h]``, ``angle``): a rotated rectangle
- `circle` (keys ``centre = [x, y]``, ``radius``): a disc
- `polygon` (keys ``points = [[x, y], ...]`` (convex, >= 3 points)): a convex polygon

An ``arena`` (``[arena] half_width, half_height``) adds four walls around the origin.
`distance` is the signed distance to a shape's surface (the physics backend's
pymunk shapes are built from the same data, and a test holds the two against each other).
Sensors are not occluded: light passes through obstacles (they only stop the body).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.floats import as_float64
from bvphys.model.params import MAX_LENGTH, positive

Point = tuple[float, float]
FloatArray = NDArray[np.float64]


def _finite(what: str, *values: float) -> None:
    if not all(math.isfinite(v) and abs(v) <= MAX_LENGTH for v in values):
        raise BvphysError(
            f"{what} must be finite numbers of at most {MAX_LENGTH:g} in size, got {list(values)}"
        )


@dataclass(frozen=True)
class Segment:
    """A wall from ``a`` to ``b`` with half-thickness ``radius``."""

    #: one end (x, y), length units
    a: Point
    #: the other end
    b: Point
    #: half-thickness (length units), > 0
    radius: float = 0.02

    def __post_init__(self) -> None:
        _finite("segment ends", *self.a, *self.b)
        positive("segment radius", self.radius)
        if math.dist(self.a, self.b) < 1e-9:
            raise BvphysError(f"degenerate segment: its ends {self.a} and {self.b} coincide")

    def vertices(self) -> list[Point]:
        return [self.a, self.b]


@dataclass(frozen=True)
class Box:
    """A rectangle of ``size = (width, height)`` centred at ``centre``, rotated by ``angle``."""

    #: its centre (x, y), length units
    centre: Point
    #: (width, height), both > 0
    size: Point
    #: rotation (rad, counter-clockwise)
    angle: float = 0.0

    def __post_init__(self) -> None:
        _finite("box centre, size and angle", *self.centre, *self.size, self.angle)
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

    #: its centre (x, y), length units
    centre: Point
    #: its radius (length units), > 0
    radius: float

    def __post_init__(self) -> None:
        _finite("circle centre and radius", *self.centre, self.radius)
        if not self.radius > 0:
            raise BvphysError(f"degenerate circle: radius must be > 0, got {self.radius}")

    def vertices(self) -> list[Point]:
        return [self.centre]


@dataclass(frozen=True)
class Polygon:
    """A convex polygon through ``points`` (counter-clockwise or clockwise)."""

    #: at least 3 vertices (x, y) of a convex polygon, either orientation
    points: tuple[Point, ...]

    def __post_init__(self) -> None:
        pts = as_float64(self.points)
        if not np.all(np.isfinite(pts)):
            raise BvphysError("polygon points must be finite numbers")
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

OBSTACLE_TYPES: dict[str, type[Any]] = {
    "segment": Segment,
    "box": Box,
    "circle": Circle,
    "polygon": Polygon,
}


def _segment_distance(xy: FloatArray, a: Point, b: Point) -> FloatArray:
    """``(n,)`` distance from points ``xy (n, 2)`` to the segment ``a``-``b``."""
    ab = np.subtract(b, a)
    t = np.clip(((xy - a) @ ab) / float(ab @ ab), 0.0, 1.0)
    return np.asarray(np.hypot(*(xy - (np.asarray(a) + t[:, None] * ab)).T))


def distance(ob: Obstacle, xy: FloatArray) -> FloatArray:
    """``(n,)`` signed distance (length units) from points ``xy (n, 2)`` to the obstacle's
    surface: positive outside, negative inside (segments count their radius)."""
    xy = as_float64(xy).reshape(-1, 2)
    if isinstance(ob, Segment):
        return _segment_distance(xy, ob.a, ob.b) - ob.radius
    if isinstance(ob, Circle):
        return np.asarray(np.hypot(*(xy - ob.centre).T) - ob.radius)
    pts = ob.vertices()
    edges = np.stack(
        [_segment_distance(xy, pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]
    )
    v = np.asarray(pts)
    d = np.roll(v, -1, axis=0) - v
    cross = d[:, 0][:, None] * (xy[:, 1][None] - v[:, 1][:, None]) - d[:, 1][:, None] * (
        xy[:, 0][None] - v[:, 0][:, None]
    )
    inside = np.all(cross >= 0, axis=0) | np.all(cross <= 0, axis=0)
    near = edges.min(axis=0)
    return np.where(inside, -near, near)


def start_inside_obstacle(
    obstacles: tuple[Obstacle, ...], poses0: FloatArray, radius: float
) -> tuple[float, float] | None:
    """The first start position of ``poses0 (B, 3)`` whose chassis disc (``radius``)
    overlaps an obstacle, or None. Pure geometry: loading a scenario needs no pymunk."""
    if not obstacles:
        return None
    xy = as_float64(poses0)[:, :2]
    clash = np.zeros(xy.shape[0], dtype=bool)
    for ob in obstacles:
        clash |= distance(ob, xy) < radius
    if not np.any(clash):
        return None
    i = int(np.argmax(clash))
    return float(xy[i, 0]), float(xy[i, 1])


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

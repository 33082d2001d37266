"""What the physics bodies collide with, and how fast they may go.

The pymunk space's contact constants, the obstacles' shapes, the lanes (`Lanes`), the
checks of a world's start poses, and `top_speed`: the largest wheel speed a controller
commands, which sets the sub-steps so that no chassis tunnels through a wall or another
chassis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pymunk
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.obstacles import Box, Circle, Obstacle, Polygon, Segment, bounds
from bvphys.model.params import PhysicsParams
from bvphys.model.protocol import has, require
from bvphys.model.world import World

FloatArray = NDArray[np.float64]

#: Collision slop of the space (length): overlap allowed before contacts push back.
COLLISION_SLOP = 1e-4
#: Solver iterations per step.
ITERATIONS = 20
#: Lanes per row of the lanes' grid (obstacles, outside a swarm).
LANE_COLS = 64
#: Contact skin of colliding vehicles, in sub-steps' travel at the top speed (`Space`).
SKIN = 1.0
#: Share of a contact's overlap (beyond the slop) pushed out per sub-step where vehicles
#: collide: pymunk's default (10% per 1/60 s) leaves a pile of 100 vehicles, pressed
#: together by their wheel servos, overlapping by millimetres (measured: 2.3 mm at 20
#: solver iterations; 0.3 keeps the closest approach above ``2 r (1 - 1e-3)``).
CROWD_BIAS = 0.3
#: Shape-filter group shared by all chassis: shapes of one group never collide.
VEHICLE_GROUP = 1


def servo_gains(p: PhysicsParams, dt: float) -> tuple[float, float]:
    """``(k, k_lat)``: the drive servo's and the lateral friction's gains (force per
    speed) at sub-step ``dt``, each its fraction of the dead-beat gain ``m / (2 dt)``."""
    return p.servo_gain * p.mass / (2 * dt), p.lateral_gain * p.mass / (2 * dt)


def check_apart(poses: FloatArray, radius: float) -> None:
    """Refuse start poses ``(N, 3)`` of one world whose chassis discs overlap."""
    d = np.hypot(*(poses[:, None, :2] - poses[None, :, :2]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    if d.size and d.min() < 2 * radius:
        i, j = np.unravel_index(int(np.argmin(d)), d.shape)
        raise BvphysError(
            f"start positions {i} and {j} are {d[i, j]:.3g} apart, closer than two chassis "
            f"radii ({2 * radius:g}): the vehicles would start inside each other"
        )


def obstacle_shapes(
    ob: Obstacle, body: pymunk.Body, off: tuple[float, float]
) -> list[pymunk.Shape]:
    ox, oy = off
    if isinstance(ob, Segment):
        return [
            pymunk.Segment(
                body, (ob.a[0] + ox, ob.a[1] + oy), (ob.b[0] + ox, ob.b[1] + oy), ob.radius
            )
        ]
    if isinstance(ob, Circle):
        return [pymunk.Circle(body, ob.radius, (ob.centre[0] + ox, ob.centre[1] + oy))]
    if isinstance(ob, Box | Polygon):
        return [pymunk.Poly(body, [(x + ox, y + oy) for x, y in ob.vertices()])]
    raise TypeError(f"unknown obstacle {ob!r}")  # pragma: no cover


def top_speed(world: World, controller: Any, sigma: FloatArray, h: float) -> float:
    """The largest wheel speed (speed units) ``controller`` commands over the readings it
    can see: the stimulus range ``[0, peak]`` widened by four noise standard deviations
    ``4 sigma_max / sqrt(h)`` (the noise form taken at its largest), capped by the
    body's ``v_max``; the controller's ``top_speed`` (capability ``top_speed``), or
    the body's ``v_max`` alone where it declares none. Neither is refused. In a swarm
    the range reaches up to the fixed peak plus every other vehicle's light."""
    cap = world.vehicle.v_max
    if not has(controller, "top_speed"):
        if cap is None:
            require(controller, "top_speed", "the physics backend's sub-steps (obstacles, swarms)")
        return float(cap)  # type: ignore[arg-type]
    peak = world.stimulus.peak if world.fixed_light else 0.0
    if world.swarm is not None:
        peak += world.swarm.light_peak()
    g = np.max(np.abs(world.noise.shape(np.array([0.0, peak]))))
    spread = 4.0 * float(np.max(sigma, initial=0.0)) * g / math.sqrt(h)
    return min(float(controller.top_speed(-spread, peak + spread)), cap or math.inf)


def colliding(world: World) -> bool:
    """Whether the world's vehicles collide with each other (a swarm of N > 1 with
    ``collide``): each world is then a pymunk space of its own (`bvphys.sim.crowd`)."""
    sw = world.swarm
    return sw is not None and sw.collide and sw.size > 1


@dataclass(frozen=True)
class Lanes:
    """How a `Space` lays out its lanes (obstacles, no swarm): vehicle b in lane
    ``noise_index[b]`` (default b), the pitch sized for starts up to ``extent`` from the
    origin (length units; default the batch's own farthest start). A shard of a batch
    given its columns and the whole batch's extent gets the lanes, and so the
    arithmetic, the whole batch has (`bvphys.sim.shards`)."""

    noise_index: NDArray[np.intp] | None = None
    extent: float | None = None

    def columns(self, b: int) -> NDArray[np.intp]:
        return np.arange(b) if self.noise_index is None else np.asarray(self.noise_index)


def lane_offsets(
    world: World, lanes: Lanes, top: float, poses0: FloatArray, horizon: float
) -> FloatArray:
    """``(B, 2)`` each vehicle's lane offset (length units): lane k at ``(k % LANE_COLS, k
    // LANE_COLS)`` times a pitch far beyond any path within ``horizon`` at speed
    ``max(4, top)``, so that no vehicle reaches another lane's obstacles. The grid's
    width is fixed (not the batch's square root), so a vehicle's lane does not depend
    on how the batch is split."""
    v_max = max(4.0, top)
    box = bounds(world.obstacles)
    assert box is not None
    starts = lanes.extent
    if starts is None:
        starts = float(np.abs(poses0[:, :2]).max())
    extent = max(max(abs(v) for v in box), starts)
    pitch = 2.0 * (extent + v_max * horizon) + 10.0
    idx = lanes.columns(poses0.shape[0])
    return np.column_stack([(idx % LANE_COLS) * pitch, (idx // LANE_COLS) * pitch]).astype(float)

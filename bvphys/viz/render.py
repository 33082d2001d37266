"""pygame-ce rendering of vehicles over the stimulus field: offscreen or in a window.

`Renderer` draws one frame from poses ``(B, 3)``: the stimulus heat map with the
success level set ``S = threshold`` drawn on it (both computed once and cached as a
Surface), obstacles as the physics backend has them (segments with their radius, boxes,
circles, polygons, arena walls), trails (one ``pygame.draw.lines`` call per vehicle),
each vehicle at a readable size (a body of at least ``MIN_BODY_PX`` pixels coloured by
its outcome so far: reached / lost / still going, two wheels, a heading line, both
sensors), an orange ring on vehicles touching an obstacle (or, in a swarm, another
vehicle; a swarm's trails each in a colour of their own), the source, a title and a
status line (time, sigma).

``render_mode="rgb_array"`` (Gymnasium's convention) draws to an offscreen
``pygame.Surface`` and `Renderer.rgb_array` returns ``(H, W, 3)`` uint8;
``render_mode="human"`` opens a window. pygame is imported only here, and only when a
Renderer is made: headless runs never need a display.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.obstacles import Box, Circle, Polygon, Segment, bounds, distance
from bvphys.model.params import SUCCESS_THRESHOLD
from bvphys.model.swarm import nearest
from bvphys.model.world import World

FloatArray = NDArray[np.float64]

#: Anchor colours of the heat map (dark blue -> purple -> orange -> pale yellow).
_ANCHORS = np.array(
    [[8, 10, 40], [60, 20, 110], [170, 50, 90], [240, 140, 40], [252, 240, 170]], dtype=float
)
BACKGROUND = (20, 20, 20)
OBSTACLE = (150, 150, 160)
TRAIL = (120, 200, 255)
CHASSIS = (255, 255, 255)
SENSOR = (255, 60, 60)
SOURCE = (255, 40, 40)
#: Vehicle colours by outcome so far.
REACHED = (80, 230, 110)  # true stimulus >= the success threshold now
LOST = (255, 90, 90)  # its heading has been more than 90 degrees off the source
GOING = (255, 255, 255)  # neither yet
CONTACT = (255, 170, 0)  # touching an obstacle (flashed)
SUCCESS_LINE = (235, 235, 235)  # the level set S = threshold (the success radius)
WHEEL = (30, 30, 30)
#: Trail colours of a swarm's vehicles (one per vehicle, cycling).
PALETTE = (
    (120, 200, 255),
    (255, 180, 80),
    (140, 240, 140),
    (240, 120, 200),
    (250, 250, 120),
    (170, 140, 255),
    (100, 230, 220),
    (255, 130, 110),
)
#: Smallest chassis radius drawn (pixels), whatever the window size.
MIN_BODY_PX = 6


def colormap(v: FloatArray) -> NDArray[np.uint8]:
    """Map values in [0, 1] to RGB ``(..., 3)`` uint8 by piecewise-linear anchors."""
    v = np.clip(np.asarray(v, dtype=float), 0.0, 1.0) * (len(_ANCHORS) - 1)
    i = np.minimum(v.astype(int), len(_ANCHORS) - 2)
    f = (v - i)[..., None]
    return (_ANCHORS[i] * (1 - f) + _ANCHORS[i + 1] * f).astype(np.uint8)


def _pygame() -> Any:
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    return pygame


class Renderer:
    """Draws frames of a world. ``extent = (xmin, xmax, ymin, ymax)`` in world units;
    default: the start region [-3.2, 3.2]^2, grown to fit the obstacles."""

    def __init__(
        self,
        world: World,
        size: tuple[int, int] = (640, 480),
        extent: tuple[float, float, float, float] | None = None,
        render_mode: str = "rgb_array",
        caption: str = "bvphys",
        threshold: float = SUCCESS_THRESHOLD,
    ) -> None:
        if render_mode not in ("rgb_array", "human"):
            raise BvphysError(f"render_mode must be rgb_array or human, got {render_mode!r}")
        self.pg = pg = _pygame()
        self.world, self.size, self.mode = world, size, render_mode
        self.threshold = threshold
        if extent is None:
            lo, hi = -3.2, 3.2
            box = bounds(world.obstacles)
            if box is not None:
                lo = min(lo, box[0] - 0.2, box[1] - 0.2)
                hi = max(hi, box[2] + 0.2, box[3] + 0.2)
            extent = (lo, hi, lo, hi)
        w, h = size
        xmin, xmax, ymin, ymax = extent
        # one scale for both axes (no distortion), the world centred in the frame
        self.scale = min(w / (xmax - xmin), h / (ymax - ymin))
        self.cx, self.cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
        pg.font.init()  # no pg.init(): that would also open audio devices
        if render_mode == "human":
            if os.environ.get("SDL_VIDEODRIVER") == "dummy" or not (
                os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
            ):
                raise BvphysError(
                    "no display available for a window: set DISPLAY (or run "
                    "under Xvfb), or use `bvphys render` to write a file"
                )
            try:
                pg.display.init()
                self.window = pg.display.set_mode(size)
            except pg.error as exc:
                raise BvphysError(f"cannot open a window: {exc}") from None
            pg.display.set_caption(caption)
        self.surface = pg.Surface(size)
        self.font = pg.font.Font(None, 20)
        self._heat = self._heatmap()

    # -- geometry -------------------------------------------------------------------
    def to_screen(self, xy: FloatArray) -> NDArray[np.int64]:
        """World ``(..., 2)`` -> pixel ``(..., 2)`` (x right, y up in the world; down on screen)."""
        xy = np.asarray(xy, dtype=float)
        px = (xy[..., 0] - self.cx) * self.scale + self.size[0] / 2
        py = self.size[1] / 2 - (xy[..., 1] - self.cy) * self.scale
        return np.stack([px, py], axis=-1).round().astype(np.int64)

    def to_world(self, px: FloatArray) -> FloatArray:
        px = np.asarray(px, dtype=float)
        x = (px[..., 0] - self.size[0] / 2) / self.scale + self.cx
        y = (self.size[1] / 2 - px[..., 1]) / self.scale + self.cy
        return np.stack([x, y], axis=-1)

    def _heatmap(self) -> Any:
        w, h = self.size
        cols, rows = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5, indexing="ij")
        xy = self.to_world(np.stack([cols, rows], axis=-1))
        stim = self.world.stimulus
        if not self.world.fixed_light:  # a dark swarm world: only the vehicles shine
            return self.pg.surfarray.make_surface(
                np.broadcast_to(np.array(BACKGROUND, dtype=np.uint8), (w, h, 3)).copy()
            )
        s = stim.value(xy[..., 0], xy[..., 1])
        rgb = colormap(s / max(stim.peak, 1e-12))  # (W, H, 3)
        # the success level set: pixels within about one pixel's change of S of it
        gx, gy = stim.grad(xy[..., 0], xy[..., 1])
        line = np.abs(s - self.threshold) <= 0.75 * np.hypot(gx, gy) / self.scale
        rgb[line] = SUCCESS_LINE
        return self.pg.surfarray.make_surface(rgb)

    # -- drawing --------------------------------------------------------------------
    def draw(
        self,
        poses: FloatArray,
        wheels: FloatArray | None = None,
        trails: FloatArray | None = None,
        t: float = 0.0,
        sigma: float | None = None,
        v_max: float = 4.0,
        colors: NDArray[np.uint8] | None = None,
        title: str | None = None,
    ) -> Any:
        """Draw one frame: poses ``(B, 3)``, wheel speeds ``(B, 2)``, trails ``(L, B, 2)``,
        body colours ``(B, 3)`` (default: `GOING`), a title line at the top."""
        pg, surf = self.pg, self.surface
        surf.blit(self._heat, (0, 0))
        self._draw_obstacles()
        poses = np.atleast_2d(poses)
        if trails is not None and trails.shape[0] > 1:
            pts = self.to_screen(trails)
            own = self.world.swarm is not None  # a colour per vehicle tells them apart
            for b in range(pts.shape[1]):
                col = PALETTE[b % len(PALETTE)] if own else TRAIL
                pg.draw.lines(surf, col, False, pts[:, b].tolist(), 1)
        if self.world.fixed_light:
            cx, cy = self.to_screen(np.array(self.world.stimulus.primary_centre))
            pg.draw.circle(surf, SOURCE, (int(cx), int(cy)), 4)
        self._draw_vehicles(poses, wheels, v_max, colors)
        label = f"t = {t:5.2f}" + ("" if sigma is None else f"   sigma = {sigma:.3f}")
        y = 8
        if title:
            surf.blit(self.font.render(title, True, (255, 255, 255)), (8, y))
            y += 18
        surf.blit(self.font.render(label, True, (255, 255, 255)), (8, y))
        if self.mode == "human":
            self.window.blit(surf, (0, 0))
            pg.display.flip()
        return surf

    def touching(self, poses: FloatArray) -> NDArray[np.bool_]:
        """``(B,)``: the chassis overlaps (or touches, within 5 mm) an obstacle or, in a
        swarm whose vehicles collide, another vehicle of its world (within 5 mm plus the
        contact skin, a sub-step's travel: `bvphys.sim.physics.Space`)."""
        xy = np.atleast_2d(poses)[:, :2]
        r = self.world.physics.radius
        hit = np.zeros(len(xy), dtype=bool)
        if self.world.obstacles:
            gap = np.min([distance(ob, xy) for ob in self.world.obstacles], axis=0)
            hit |= gap <= r + 5e-3
        sw = self.world.swarm
        if sw is not None and sw.collide and sw.size > 1 and len(xy) % sw.size == 0:
            hit |= (nearest(xy, sw.size) <= 2 * r + 1e-2).reshape(-1)
        return hit

    def _draw_obstacles(self) -> None:
        pg, surf = self.pg, self.surface
        for ob in self.world.obstacles:
            if isinstance(ob, Segment):
                a, b = self.to_screen(np.array([ob.a, ob.b]))
                pg.draw.line(
                    surf, OBSTACLE, a.tolist(), b.tolist(), max(1, int(2 * ob.radius * self.scale))
                )
            elif isinstance(ob, Circle):
                c = self.to_screen(np.array(ob.centre))
                pg.draw.circle(surf, OBSTACLE, c.tolist(), max(1, int(ob.radius * self.scale)))
            elif isinstance(ob, Box | Polygon):
                pg.draw.polygon(surf, OBSTACLE, self.to_screen(np.array(ob.vertices())).tolist())

    def _draw_vehicles(
        self,
        poses: FloatArray,
        wheels: FloatArray | None,
        v_max: float,
        colors: NDArray[np.uint8] | None,
    ) -> None:
        pg, surf = self.pg, self.surface
        veh = self.world.vehicle
        r_px = max(MIN_BODY_PX, int(self.world.physics.radius * self.scale))
        r_w = r_px / self.scale  # the drawn body radius in world units
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        ep = np.stack([-s, c], axis=1)
        eh = np.stack([c, s], axis=1)
        xy = poses[:, :2]
        centre = self.to_screen(xy)
        nose = self.to_screen(xy + 1.6 * r_w * eh)
        s_left = self.to_screen(xy + max(0.5 * veh.delta, 0.7 * r_w) * ep + 0.8 * r_w * eh)
        s_right = self.to_screen(xy - max(0.5 * veh.delta, 0.7 * r_w) * ep + 0.8 * r_w * eh)
        wheel_ends = [
            self.to_screen(xy + side * r_w * ep + sign * 0.55 * r_w * eh)
            for side in (1.0, -1.0)
            for sign in (1.0, -1.0)
        ]
        body = np.tile(GOING, (poses.shape[0], 1)) if colors is None else np.asarray(colors)
        wc = None if wheels is None else colormap(np.clip(np.asarray(wheels) / v_max, 0, 1))
        touch = self.touching(poses)
        thick = max(2, r_px // 3)
        for b in range(poses.shape[0]):
            for k, (a, e) in enumerate(((0, 1), (2, 3))):
                col = WHEEL if wc is None else wc[b, k].tolist()
                pg.draw.line(surf, col, wheel_ends[a][b].tolist(), wheel_ends[e][b].tolist(), thick)
            pg.draw.circle(surf, body[b].tolist(), centre[b].tolist(), r_px)
            pg.draw.circle(surf, CHASSIS, centre[b].tolist(), r_px, 1)
            pg.draw.line(surf, (20, 20, 20), centre[b].tolist(), nose[b].tolist(), 2)
            pg.draw.circle(surf, SENSOR, s_left[b].tolist(), 2)
            pg.draw.circle(surf, SENSOR, s_right[b].tolist(), 2)
            if touch[b]:
                pg.draw.circle(surf, CONTACT, centre[b].tolist(), r_px + 3, 2)

    def rgb_array(self) -> NDArray[np.uint8]:
        """The last frame as ``(H, W, 3)`` uint8."""
        return np.ascontiguousarray(self.pg.surfarray.array3d(self.surface).transpose(1, 0, 2))

    def close(self) -> None:
        if self.mode == "human":
            self.pg.display.quit()


def outcome_colors(world: World, poses: FloatArray, alive: NDArray[np.bool_], threshold: float):
    """``(B, 3)`` body colours of poses ``(B, 3)``: `REACHED` where the true stimulus
    is >= ``threshold``, else `LOST` where ``alive`` is false, else `GOING`;
    and the count reached."""
    s = world.stimulus.value(poses[:, 0], poses[:, 1])
    reached = s >= threshold
    out = np.tile(np.array(GOING, dtype=np.uint8), (poses.shape[0], 1))
    out[~alive] = LOST
    out[reached] = REACHED
    return out, int(reached.sum())


def frames_of_rollout(
    renderer: Renderer,
    poses: FloatArray,
    wheels: FloatArray | None,
    h: float,
    sigma: float | None,
    every: int = 1,
    trail: int = 100,
    alive: NDArray[np.bool_] | None = None,
    label: str | None = None,
) -> list[NDArray[np.uint8]]:
    """RGB frames ``(H, W, 3)`` of a recorded path ``poses (T+1, B, 3)``, every ``every``
    steps, with trails of the last ``trail`` poses (0: none); with ``alive (T+1, B)`` the
    bodies take their outcome colours and the title, led by ``label``, counts the vehicles
    within the success level set."""
    frames = []
    n, b = poses.shape[0], poses.shape[1]
    for k in range(0, n, every):
        w = None if wheels is None or wheels.shape[0] == 0 else wheels[min(k, wheels.shape[0] - 1)]
        tr = poses[max(0, k - trail) : k + 1, :, :2] if trail > 0 else None
        colors, title = None, label
        if alive is not None:
            colors, reached = outcome_colors(renderer.world, poses[k], alive[k], renderer.threshold)
            title = (
                f"{label + ': ' if label else ''}{reached}/{b} within S >= {renderer.threshold:g}"
            )
        renderer.draw(poses[k], w, tr, k * h, sigma, colors=colors, title=title)
        frames.append(renderer.rgb_array())
    return frames

"""pygame-ce rendering of vehicles over the stimulus field: offscreen or in a window.

:class:`Renderer` draws one frame from poses ``(B, 3)``: the stimulus heat map (computed
once and cached as a Surface), obstacles, trails (one ``pygame.draw.lines`` call per
vehicle), each vehicle (chassis disc, heading, both sensors, and its two wheels coloured
by commanded speed), the source, and a clock and sigma in the corner.

``render_mode="rgb_array"`` (Gymnasium's convention) draws to an offscreen
``pygame.Surface`` and :meth:`Renderer.rgb_array` returns ``(H, W, 3)`` uint8;
``render_mode="human"`` opens a window. pygame is imported only here, and only when a
Renderer is made: headless runs never need a display.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.obstacles import Box, Circle, Polygon, Segment, bounds
from bvphys.sim.rollout import World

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
    ) -> None:
        if render_mode not in ("rgb_array", "human"):
            raise BvphysError(f"render_mode must be rgb_array or human, got {render_mode!r}")
        self.pg = pg = _pygame()
        self.world, self.size, self.mode = world, size, render_mode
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
        s = self.world.stimulus.value(xy[..., 0], xy[..., 1])
        rgb = colormap(s / max(self.world.stimulus.peak, 1e-12))  # (W, H, 3)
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
    ) -> Any:
        """Draw one frame: poses ``(B, 3)``, wheel speeds ``(B, 2)``, trails ``(L, B, 2)``."""
        pg, surf = self.pg, self.surface
        surf.blit(self._heat, (0, 0))
        self._draw_obstacles()
        if trails is not None and trails.shape[0] > 1:
            pts = self.to_screen(trails)
            for b in range(pts.shape[1]):
                pg.draw.lines(surf, TRAIL, False, pts[:, b].tolist(), 1)
        cx, cy = self.to_screen(np.array(self.world.stimulus.primary_centre))
        pg.draw.circle(surf, SOURCE, (int(cx), int(cy)), 4)
        self._draw_vehicles(np.atleast_2d(poses), wheels, v_max)
        label = f"t = {t:5.2f}" + ("" if sigma is None else f"   sigma = {sigma:.3f}")
        surf.blit(self.font.render(label, True, (255, 255, 255)), (8, 8))
        if self.mode == "human":
            self.window.blit(surf, (0, 0))
            pg.display.flip()
        return surf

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

    def _draw_vehicles(self, poses: FloatArray, wheels: FloatArray | None, v_max: float) -> None:
        pg, surf = self.pg, self.surface
        veh = self.world.vehicle
        r_px = max(3, int(self.world.physics.radius * self.scale))
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        ep = np.stack([-s, c], axis=1)
        eh = np.stack([c, s], axis=1)
        centre = self.to_screen(poses[:, :2])
        look = max(veh.delta, 2.5 * r_px / self.scale)
        nose = self.to_screen(poses[:, :2] + look * eh)
        half = max(0.5 * veh.delta, 1.2 * r_px / self.scale)
        s_left = self.to_screen(poses[:, :2] + half * ep + 0.5 * look * eh)
        s_right = self.to_screen(poses[:, :2] - half * ep + 0.5 * look * eh)
        wl = self.to_screen(poses[:, :2] + half * ep)
        wr = self.to_screen(poses[:, :2] - half * ep)
        if wheels is not None:
            wc = colormap(np.clip(np.asarray(wheels) / v_max, 0, 1))
        for b in range(poses.shape[0]):
            pg.draw.circle(surf, CHASSIS, centre[b].tolist(), r_px, 1)
            pg.draw.line(surf, CHASSIS, centre[b].tolist(), nose[b].tolist(), 1)
            pg.draw.circle(surf, SENSOR, s_left[b].tolist(), 2)
            pg.draw.circle(surf, SENSOR, s_right[b].tolist(), 2)
            if wheels is not None:
                pg.draw.circle(surf, wc[b, 0].tolist(), wl[b].tolist(), 2)
                pg.draw.circle(surf, wc[b, 1].tolist(), wr[b].tolist(), 2)

    def rgb_array(self) -> NDArray[np.uint8]:
        """The last frame as ``(H, W, 3)`` uint8."""
        return np.ascontiguousarray(self.pg.surfarray.array3d(self.surface).transpose(1, 0, 2))

    def close(self) -> None:
        if self.mode == "human":
            self.pg.display.quit()


def frames_of_rollout(
    renderer: Renderer,
    poses: FloatArray,
    wheels: FloatArray | None,
    h: float,
    sigma: float | None,
    every: int = 1,
    trail: int = 100,
) -> list[NDArray[np.uint8]]:
    """RGB frames ``(H, W, 3)`` of a recorded path ``poses (T+1, B, 3)``, every ``every``
    steps, with trails of the last ``trail`` poses."""
    frames = []
    n = poses.shape[0]
    for k in range(0, n, every):
        w = None if wheels is None or wheels.shape[0] == 0 else wheels[min(k, wheels.shape[0] - 1)]
        tr = poses[max(0, k - trail) : k + 1, :, :2]
        renderer.draw(poses[k], w, tr, k * h, sigma)
        frames.append(renderer.rgb_array())
    return frames

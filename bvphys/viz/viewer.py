"""``bvphys render`` (a rollout to GIF / MP4 / PNG frames) and ``bvphys view`` (live window).

Both take a scenario (its world and step) and a :class:`Setup`: the controller, start
pose, sigma, duration and backend to show (the CLI builds it from the scenario).

Keys in the live window: space pause, right arrow step (while paused), + / - speed up or
slow down, up / down raise or lower sigma by 0.01, t toggle trails, r reset, q or Esc quit.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.errors import BvphysError
from bvphys.io.scenario import Scenario
from bvphys.model.controllers import Controller
from bvphys.sim.backends import UNBOUNDED_HORIZON, make_stepper
from bvphys.sim.rollout import simulate


@dataclass
class Setup:
    """What to show: the controller, the start pose ``(x, y, theta)``, the noise
    intensity sigma, the duration (time units) and the backend."""

    controller: Controller
    start: tuple[float, float, float]
    sigma: float
    duration: float
    backend: str


def render_to_file(
    scenario: Scenario,
    st: Setup,
    out: Path,
    vehicles: int,
    fps: float,
    seed: int,
    size: tuple[int, int] = (640, 480),
) -> str:
    """Simulate ``vehicles`` from the scenario's start and write the animation to ``out``."""
    from bvphys.viz.render import Renderer, frames_of_rollout
    from bvphys.viz.video import output_kind, write_video

    output_kind(out)  # reject a bad extension before any work
    if vehicles < 1:
        raise BvphysError(f"--vehicles must be >= 1, got {vehicles}")
    if not fps > 0:
        raise BvphysError(f"--fps must be > 0, got {fps}")
    h = scenario.sim.h
    p0 = np.tile(np.asarray(st.start, float), (vehicles, 1))
    roll = simulate(
        scenario.world,
        st.controller,
        p0,
        st.duration,
        h,
        np.random.default_rng(np.random.SeedSequence(seed)),
        backend=st.backend,
        sigma=st.sigma,
    )
    every = max(1, int(round(1.0 / (fps * h))))
    renderer = Renderer(scenario.world, size)
    frames = frames_of_rollout(renderer, roll.poses, roll.wheel_speeds, h, st.sigma, every)
    return write_video(frames, out, fps)


def view(
    scenario: Scenario,
    st: Setup,
    seed: int,
    vehicles: int = 20,
    size: tuple[int, int] = (800, 700),
    max_frames: int | None = None,
) -> int:
    """The live window; returns the number of frames shown. Closes cleanly on quit."""
    from bvphys.viz.render import Renderer

    renderer = Renderer(
        scenario.world, size, render_mode="human", caption=f"bvphys — {scenario.name}"
    )
    pg = renderer.pg
    h = scenario.sim.h
    sigma = st.sigma
    rng = np.random.default_rng(np.random.SeedSequence(seed))

    def reset() -> tuple[Any, np.ndarray, list[np.ndarray], float]:
        p0 = np.tile(np.asarray(st.start, float), (vehicles, 1))
        step, _ = make_stepper(
            st.backend,
            scenario.world,
            st.controller,
            np.full(vehicles, sigma),
            h,
            p0,
            UNBOUNDED_HORIZON,
        )
        return step, p0, [p0[:, :2].copy()], 0.0

    step, poses, trail, t = reset()
    wheels = None
    paused, show_trails, speed = False, True, 1
    clock = pg.time.Clock()
    frames = 0
    running = True
    try:
        while running:
            do_step = not paused
            for ev in pg.event.get():
                if ev.type == pg.QUIT:
                    running = False
                elif ev.type == pg.KEYDOWN:
                    if ev.key in (pg.K_q, pg.K_ESCAPE):
                        running = False
                    elif ev.key == pg.K_SPACE:
                        paused = not paused
                    elif ev.key == pg.K_RIGHT and paused:
                        do_step = True
                    elif ev.key in (pg.K_PLUS, pg.K_EQUALS, pg.K_KP_PLUS):
                        speed = min(speed * 2, 64)
                    elif ev.key in (pg.K_MINUS, pg.K_KP_MINUS):
                        speed = max(speed // 2, 1)
                    elif ev.key in (pg.K_UP, pg.K_DOWN):
                        sigma = max(0.0, sigma + (0.01 if ev.key == pg.K_UP else -0.01))
                        step, _ = make_stepper(
                            st.backend,
                            scenario.world,
                            st.controller,
                            np.full(vehicles, sigma),
                            h,
                            poses,
                            UNBOUNDED_HORIZON,
                        )
                    elif ev.key == pg.K_t:
                        show_trails = not show_trails
                    elif ev.key == pg.K_r:
                        step, poses, trail, t = reset()
            if do_step:
                for _ in range(speed):
                    poses, _, wheels = step(poses, rng.standard_normal((vehicles, 2)))
                    t += h
                    trail.append(poses[:, :2].copy())
                trail = trail[-300:]
            tr = np.array(trail) if show_trails else None
            renderer.draw(poses, wheels, tr, t, sigma)
            frames += 1
            if max_frames is not None and frames >= max_frames:
                break
            clock.tick(30)
    finally:
        renderer.close()
    return frames

"""``bvphys render`` (a rollout to GIF / MP4 / PNG frames) and ``bvphys view`` (live window).

Both take a scenario (its world and step) and a `Setup`: one or two controllers
(side by side, on the same starts and noise draws), the start pose, sigma, duration and
backend to show (the CLI builds it from the scenario and its options). Vehicles are
coloured by outcome (reached S >= 3.3 / lost / still going) and each panel's title counts
those within the success level set, which is drawn.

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
from bvphys.kernels import Record
from bvphys.model.params import SUCCESS_THRESHOLD
from bvphys.model.protocol import Controller
from bvphys.sim.backends import Backend, RunSpec, make_backend
from bvphys.sim.rollout import simulate
from bvphys.sim.state import SimState

#: Most frames a render writes unless ``every`` is given (a 20 s run at h = 0.05 has 400
#: steps: 200 frames, about 2-3 MB as a 640x480 GIF).
MAX_FRAMES = 200


@dataclass
class Panel:
    """One side of the picture: a controller, its label and (to show several noise
    levels side by side) its own sigma (None: the setup's)."""

    label: str
    controller: Controller
    sigma: float | None = None


@dataclass
class Setup:
    """What to show: one panel per controller (two side by side to compare, on the same
    starts and noise draws), the start pose ``(x, y, theta)``, the noise intensity sigma,
    the duration (time units), the backend, the success threshold, trails or not."""

    panels: list[Panel]
    start: tuple[float, float, float]
    sigma: float
    duration: float
    backend: str
    threshold: float = SUCCESS_THRESHOLD
    trails: bool = True

    def sigma_of(self, panel: Panel) -> float:
        """The noise intensity a panel shows."""
        return self.sigma if panel.sigma is None else panel.sigma

    def describe(self) -> str:
        names = " vs ".join(p.label for p in self.panels)
        sigmas = sorted({self.sigma_of(p) for p in self.panels})
        x, y, th = self.start
        return (
            f"{names}, sigma = {', '.join(f'{s:g}' for s in sigmas)}, backend {self.backend}, "
            f"start ({x:g}, {y:g}, {th:g}), {self.duration:g} s"
        )


def render_to_file(
    scenario: Scenario,
    st: Setup,
    out: Path,
    vehicles: int,
    fps: float,
    seed: int,
    size: tuple[int, int] = (640, 480),
    every: int | None = None,
) -> str:
    """Simulate ``vehicles`` per panel from the start (every panel on the same draws) and
    write the animation to ``out``; one frame every ``every`` steps (default: the step
    nearest ``1 / fps``). Returns a line saying what was written, and its size."""
    from bvphys.viz.render import Renderer, frames_of_rollout
    from bvphys.viz.video import output_kind, write_video

    output_kind(out)  # reject a bad extension before any work
    if vehicles < 1:
        raise BvphysError(f"--vehicles must be >= 1, got {vehicles}")
    if not fps > 0:
        raise BvphysError(f"--fps must be > 0, got {fps}")
    h = scenario.sim.h
    p0 = np.tile(np.asarray(st.start, float), (vehicles, 1))
    n_steps = int(round(st.duration / h))
    # one frame per 1 / fps of simulated time, but at most MAX_FRAMES frames by default
    step = every or max(1, int(round(1.0 / (fps * h))), -(-n_steps // MAX_FRAMES))
    width = size[0] // len(st.panels)
    per_panel = []
    for panel in st.panels:
        roll = simulate(
            scenario.world,
            panel.controller,
            p0,
            st.duration,
            h,
            np.random.default_rng(np.random.SeedSequence(seed)),  # the same draws
            backend=st.backend,
            sigma=st.sigma_of(panel),
        )
        renderer = Renderer(scenario.world, (width, size[1]), threshold=st.threshold)
        per_panel.append(
            frames_of_rollout(
                renderer,
                roll.poses,
                roll.wheel_speeds,
                h,
                st.sigma_of(panel),
                step,
                trail=100 if st.trails else 0,
                alive=roll.alive,
                label=panel.label,
            )
        )
    frames = [np.concatenate(group, axis=1) for group in zip(*per_panel)]
    said = write_video(frames, out, fps)
    mb = out.stat().st_size / 1e6 if out.is_file() else 0.0
    size_text = f", {mb:.1f} MB" if out.is_file() else ""
    return f"{said}{size_text}, one frame per {step * h:g} s simulated: {st.describe()}"


class LiveRun:
    """The live window's simulation: one backend per panel, all on the same starts and
    noise draws, advanced one control step at a time through the backends' ``step``
    (the same step as `simulate`: with the same seed the panels follow exactly
    the vehicles a ``simulate`` call with ``default_rng(SeedSequence(seed))`` gives)."""

    def __init__(self, scenario: Scenario, st: Setup, seed: int, vehicles: int) -> None:
        self.scenario, self.setup, self.seed, self.vehicles = scenario, st, seed, vehicles
        self.sigma = st.sigma
        self.h = scenario.sim.h
        self.p0 = np.tile(np.asarray(st.start, float), (vehicles, 1))
        self._rec = Record(
            np.empty((1, vehicles, 3)),
            np.empty((1, vehicles, 2)),
            np.empty((1, vehicles, 2)),
            np.empty((1, vehicles), dtype=bool),
        )
        self.reset()

    def _backends(self) -> list[Backend]:
        world = self.scenario.world
        return [
            make_backend(
                self.setup.backend,
                RunSpec(world, p.controller, np.full(self.vehicles, self.panel_sigma(p)), self.h),
            )
            for p in self.setup.panels
        ]

    def panel_sigma(self, panel: Panel) -> float:
        """A panel's noise now: its own (or the setup's), moved by the keys' changes."""
        return max(0.0, self.setup.sigma_of(panel) + self.sigma - self.setup.sigma)

    def reset(self) -> None:
        """Back to the start: every panel's initial state (a settled filter's draw) from
        the seed's first child and the step noise's key from the seed's stream, as
        simulate does, so all panels drive on the same draws."""
        self.engines = self._backends()
        self.states: list[SimState] = []
        for e in self.engines:
            rng = np.random.default_rng(np.random.SeedSequence(self.seed))
            self.states.append(e.init(self.p0, rng))
        self.wheels: list[Any] = [None] * len(self.engines)
        self.trails = [[self.p0[:, :2].copy()] for _ in self.engines]
        self.t = 0.0

    def set_sigma(self, sigma: float) -> None:
        """Drive on from the same states with another noise intensity."""
        self.sigma = max(0.0, sigma)
        self.engines = self._backends()

    def advance(self) -> None:
        """One control step of every panel (the same draws: one key, one step count)."""
        for i, engine in enumerate(self.engines):
            self.states[i] = engine.step(self.states[i], 1, self._rec)
            self.wheels[i] = self._rec.wheels[0].copy()
            self.trails[i] = [*self.trails[i][-299:], self.states[i].poses[:, :2].copy()]
        self.t += self.h


def view(
    scenario: Scenario,
    st: Setup,
    seed: int,
    vehicles: int = 20,
    size: tuple[int, int] = (800, 700),
    max_frames: int | None = None,
) -> int:
    """The live window, one panel per controller side by side (the same starts and noise
    draws, `LiveRun`); returns the number of frames shown. Closes cleanly on quit."""
    from bvphys.viz.render import Renderer, outcome_colors

    window = Renderer(
        scenario.world, size, render_mode="human", caption=f"bvphys — {st.describe()}"
    )
    pg = window.pg
    width = size[0] // len(st.panels)
    panels = [Renderer(scenario.world, (width, size[1]), threshold=st.threshold) for _ in st.panels]
    live = LiveRun(scenario, st, seed, vehicles)
    paused, show_trails, speed = False, st.trails, 1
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
                        live.set_sigma(live.sigma + (0.01 if ev.key == pg.K_UP else -0.01))
                    elif ev.key == pg.K_t:
                        show_trails = not show_trails
                    elif ev.key == pg.K_r:
                        live.reset()
            if do_step:
                for _ in range(speed):
                    live.advance()
            for i, (panel, r) in enumerate(zip(st.panels, panels)):
                pose, alive = live.states[i].poses, live.states[i].alive
                colors, reached = outcome_colors(scenario.world, pose, alive, st.threshold)
                r.draw(
                    pose,
                    live.wheels[i],
                    np.array(live.trails[i]) if show_trails else None,
                    live.t,
                    live.panel_sigma(panel),
                    colors=colors,
                    title=f"{panel.label}: {reached}/{vehicles} within S >= {st.threshold:g}",
                )
                window.window.blit(r.surface, (i * width, 0))
            pg.display.flip()
            frames += 1
            if max_frames is not None and frames >= max_frames:
                break
            clock.tick(30)
    finally:
        window.close()
    return frames

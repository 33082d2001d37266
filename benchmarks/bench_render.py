"""Offscreen rendering speed: 100 vehicles with trails at 640x480 (frames per second),
one panel and the compare mode's two 320x480 panels (outcome colours, titles).

``python benchmarks/bench_render.py``; prints figures, asserts nothing.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import numpy as np  # noqa: E402

from bvphys.model.controllers import LinearController  # noqa: E402
from bvphys.model.world import World  # noqa: E402
from bvphys.sim.rollout import simulate  # noqa: E402
from bvphys.viz.render import Renderer, frames_of_rollout  # noqa: E402


def main() -> None:
    b = 100
    p0 = np.tile([-2.8, 1.2, 0.0], (b, 1))
    roll = simulate(World(), LinearController(), p0, 8.0, 0.05, np.random.default_rng(0), sigma=0.1)
    for panels in (1, 2):
        rs = [Renderer(World(), (640 // panels, 480)) for _ in range(panels)]
        t = time.perf_counter()
        per = [
            frames_of_rollout(
                r,
                roll.poses,
                roll.wheel_speeds,
                0.05,
                0.1,
                1,
                trail=100,
                alive=roll.alive,
                label="naive",
            )
            for r in rs
        ]
        frames = [np.concatenate(g, axis=1) for g in zip(*per)]
        dt = time.perf_counter() - t
        print(
            f"{b} vehicles per panel, trails of 100 poses, 640x480 in {panels} panel(s), "
            f"outcome colours, with the RGB arrays: {len(frames) / dt:.0f} frames/s"
        )


if __name__ == "__main__":
    main()

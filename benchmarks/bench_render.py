"""Offscreen rendering speed: 100 vehicles with trails at 640x480 (frames per second).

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
from bvphys.viz.render import Renderer  # noqa: E402


def main() -> None:
    b = 100
    p0 = np.tile([-2.8, 1.2, 0.0], (b, 1))
    roll = simulate(World(), LinearController(), p0, 8.0, 0.05, np.random.default_rng(0), sigma=0.1)
    r = Renderer(World(), (640, 480))
    n = roll.poses.shape[0]
    for trail in (100,):
        t = time.perf_counter()
        frames = 0
        for k in range(n):
            r.draw(
                roll.poses[k],
                roll.wheel_speeds[min(k, n - 2)],
                roll.poses[max(0, k - trail) : k + 1, :, :2],
                k * 0.05,
                0.1,
            )
            r.rgb_array()
            frames += 1
        dt = time.perf_counter() - t
        print(
            f"{b} vehicles, trails of {trail} poses, 640x480, with rgb_array: "
            f"{frames / dt:.0f} frames/s"
        )
    t = time.perf_counter()
    for k in range(n):
        r.draw(roll.poses[k], None, roll.poses[max(0, k - 100) : k + 1, :, :2], k * 0.05)
    print(f"draw only (no array copy): {n / (time.perf_counter() - t):.0f} frames/s")


if __name__ == "__main__":
    main()

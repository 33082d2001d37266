"""The compiled kernels with and without a sensor filter (issue 17: within 15%).

``python benchmarks/bench_filter.py``: M vehicle-steps/s, one thread, RBF controller
(and the line), B = 10,000, random starts, sigma = 0.05, 8 s; best of 3 timed runs
after a warm-up, for the kinematic and sde backends, unfiltered and with tau = 0.8 s.
Also the numpy engine with the filter, for scale. Prints figures only.
"""

from __future__ import annotations

import time

import numpy as np

from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.filters import SensorFilter
from bvphys.model.world import World
from bvphys.sim.episodes import start_poses
from bvphys.sim.rollout import simulate

B = 10_000
T_F = 8.0


def rate(ctrl: object, backend: str, engine: str, repeats: int = 3) -> float:
    world = World()
    poses = start_poses(np.random.default_rng(0), B, world)
    best = np.inf
    for k in range(repeats + 1):  # the first run warms up
        t = time.perf_counter()
        simulate(
            world,
            ctrl,
            poses,
            T_F,
            0.05,
            np.random.default_rng(k),
            sigma=0.05,
            backend=backend,
            record=False,
            engine=engine,
        )  # type: ignore[arg-type]
        if k:
            best = min(best, time.perf_counter() - t)
    return B * round(T_F / 0.05) / best / 1e6


def main() -> None:
    base = RBFController.fit_line(line=LinearController(a=0.3))
    f = SensorFilter(0.8)
    ctrls = {
        "rbf": (base, RBFController(base.centres, base.width, base.weights, filter=f)),
        "line": (LinearController(a=0.3), LinearController(a=0.3, filter=f)),
    }
    print(
        f"{'controller':10s} {'backend':9s} {'plain':>8s} {'filtered':>9s} {'ratio':>6s} "
        f"{'numpy+filter':>13s}"
    )
    for name, (plain, filt) in ctrls.items():
        for backend in ("kinematic", "sde"):
            a = rate(plain, backend, "compiled")
            b = rate(filt, backend, "compiled")
            c = rate(filt, backend, "numpy", repeats=1)
            print(f"{name:10s} {backend:9s} {a:8.1f} {b:9.1f} {b / a:6.2f} {c:13.1f}", flush=True)


if __name__ == "__main__":
    main()

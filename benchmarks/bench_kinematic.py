"""Vehicle-steps per second of the backends, and the time of a Table I + II evaluation.

Run by hand: ``python benchmarks/bench_kinematic.py [--batch 10000] [--steps 100]``.
Prints figures; it asserts nothing (targets live in the issues). One core: set
``OMP_NUM_THREADS=1`` etc. if your numpy is threaded (it is not, for these ops).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bvphys.analysis.evaluate import evaluate_tables
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate


def rate(backend: str, controller, b: int, steps: int) -> float:
    rng = np.random.default_rng(0)
    p0 = np.column_stack([rng.uniform(-3, 3, b), rng.uniform(-3, 3, b), rng.uniform(-3, 3, b)])
    h = 0.05
    simulate(World(), controller, p0, 2 * h, h, rng, backend=backend, sigma=0.05, record=False)
    t = time.perf_counter()
    simulate(World(), controller, p0, steps * h, h, rng, backend=backend, sigma=0.05, record=False)
    return b * steps / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--batch", type=int, default=10_000)
    ap.add_argument("--steps", type=int, default=100)
    args = ap.parse_args()
    rbf = RBFController.fit_line()
    for backend in ("kinematic", "sde"):
        for name, ctrl in (("naive", LinearController()), ("rbf", rbf)):
            r = rate(backend, ctrl, args.batch, args.steps)
            print(f"{backend:9s} {name:5s} B={args.batch:6d}: {r / 1e6:6.2f} M vehicle-steps/s")
    sig = [0.01 * i for i in range(11)]
    t = time.perf_counter()
    evaluate_tables(World(), LinearController(), sig, 8.0, 4000, 2000, 0.05, 1)
    print(
        f"Table I + Table II evaluation (11x4000 + 11x2000 vehicles, 8 s): "
        f"{time.perf_counter() - t:.2f} s"
    )


if __name__ == "__main__":
    main()

"""Speed of the reference (numpy) and compiled (numba) paths against the random-number
ceiling, and the time of one `paper`-preset training run.

``python benchmarks/bench_speed.py [--full]``. For B = 1,000, 10,000 and 100,000 vehicles
with the RBF controller it prints vehicle-steps per second of both paths and both
backends, the ceiling measured in the same run (the fill rate of
``Generator.standard_normal`` into a preallocated ``(B, 2)`` array, divided by two: two
normals per vehicle-step) and the ratios; the compiled path with 2 threads (the same
numbers as one) and in 2 processes (independent batches, as a sweep runs); and the
wall time of one paper-preset training run (500 iterations x 660 episodes x 160 steps),
and the Bayesian seeker (issue 24: its posterior update is the ladder's hot loop): 4000
vehicles x 8 s on one core, grid 97 x 97, compiled and (on 200 vehicles) numpy.
``--full`` also times the 210-run Fig. 2 sweep and the full reproduction (minutes).
Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time

from bvphys.experiments.speed import table  # noqa: E402
from bvphys.io.scenario import parse_scenario  # noqa: E402
from bvphys.io.training import train_params  # noqa: E402
from bvphys.learn.trainer import Trainer  # noqa: E402


def seeker() -> None:
    """Time the Bayesian seeker's step, compiled and numpy (hypothesis updates / s)."""
    import numpy as np

    from bvphys.model.params import VehicleParams
    from bvphys.model.seeker import BayesSeeker
    from bvphys.model.world import World
    from bvphys.sim.rollout import simulate

    world = World(vehicle=VehicleParams(v_max=4.0))
    sk = BayesSeeker.for_world(world)
    start = (-2.8, 1.2, 0.0)
    simulate(world, sk, np.tile(start, (8, 1)), 0.2, 0.05, 0, sigma=0.1)  # compile
    for engine, b in (("compiled", 4000), ("numpy", 200)):
        t = time.perf_counter()
        simulate(world, sk, np.tile(start, (b, 1)), 8.0, 0.05, 0, sigma=0.1, engine=engine)
        dt = time.perf_counter() - t
        cells = b * 160 * sk.size
        print(
            f"bayes seeker, {engine}, B = {b} x 8 s, grid {sk.grid}^2: {dt:.1f} s "
            f"({cells / dt / 1e6:.0f} M hypothesis updates/s, {b * 160 / dt:.0f} vehicle-steps/s)"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--full", action="store_true")
    args = ap.parse_args()
    for line in table((1_000, 10_000, 100_000), threads=2):
        print(line, flush=True)
    sc = parse_scenario({"noise": {"sigma": 0.08}})
    with tempfile.TemporaryDirectory() as tmp:
        Trainer(sc, train_params({"iterations": 2}), 0, tmp).run()  # compile
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        Trainer(sc, train_params({}, "paper"), 0, tmp).run()
        print(
            f"one paper-preset training run (52.8 M vehicle-steps): {time.perf_counter() - t:.2f} s"
        )
    seeker()
    if args.full:
        for cmd in (["sweep", "paper/fig2"], ["reproduce"]):
            with tempfile.TemporaryDirectory() as tmp:
                t = time.perf_counter()
                subprocess.run(
                    [sys.executable, "-m", "bvphys", *cmd, "--out", tmp, "--quiet"],
                    check=True,
                    stdout=subprocess.DEVNULL,
                )
                print(f"bvphys {' '.join(cmd)}: {time.perf_counter() - t:.0f} s")


if __name__ == "__main__":
    main()

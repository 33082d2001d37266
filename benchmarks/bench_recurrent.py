"""Vehicle-steps per second of the recurrent vehicle (numpy, no compiled twin yet)
beside the RBF controller (compiled kernels) and the steering class, the same run:
B vehicles, 8 s of 0.05 steps, sigma = 0.1, the ladder's body.

    python benchmarks/bench_recurrent.py [--vehicles 1000]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from datetime import date

import numpy as np

from bvphys import RBFController, World, simulate
from bvphys.model.filters import SensorFilter
from bvphys.model.params import VehicleParams
from bvphys.model.recurrent import RecurrentController
from bvphys.model.steer import SteerController


def rate(ctrl: object, b: int, world: World, repeats: int = 3) -> float:
    p0 = np.tile([-2.8, 1.2, 0.0], (b, 1))
    simulate(world, ctrl, p0, 0.5, 0.05, 0, sigma=0.1, record=False)  # compile / warm
    best = float("inf")
    for r in range(repeats):
        t = time.perf_counter()
        simulate(world, ctrl, p0, 8.0, 0.05, r, sigma=0.1, record=False)
        best = min(best, time.perf_counter() - t)
    return b * 160 / best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, default=1000)
    b = ap.parse_args().vehicles
    world = World(vehicle=VehicleParams(v_max=4.0))
    print(f"{date.today()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    paper = World()  # no top speed: the RBF runs in the SIMD kernels
    for name, ctrl, w in (
        ("rbf, paper body (compiled kernels)", RBFController.fit_line(), paper),
        ("rbf, ladder body (v_max = 4)", RBFController.fit_line(), world),
        ("steer, filtered (compiled twin)", SteerController.naive(filter=SensorFilter(0.4)), world),
        ("recurrent, 4 + 2 units (numpy)", RecurrentController(), world),
        ("recurrent, 16 + 2 units (numpy)", RecurrentController(hidden=16), world),
    ):
        print(f"  {name:<36} B = {b}: {rate(ctrl, b, w) / 1e6:8.2f} M vehicle-steps/s")


if __name__ == "__main__":
    main()

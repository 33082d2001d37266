"""Vehicle-steps per second of the recurrent vehicle, on the numpy engine and with its
compiled step (`bvphys.kernels.recurrent`, inside the numpy loop of the kinematic
body), one network for all and a row of weights each (a CMA-ES generation), beside the
RBF controller (compiled kernels) and the steering class, the same run: B vehicles, 8 s
of 0.05 steps, sigma = 0.1, the ladder's body; and the network's step alone (``act``).

    python benchmarks/bench_recurrent.py [--vehicles 1000]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from datetime import date
from typing import Any

import numpy as np

from bvphys import RBFController, World, simulate
from bvphys.kernels.twins import actor_twin
from bvphys.model.filters import SensorFilter
from bvphys.model.params import VehicleParams
from bvphys.model.recurrent import RecurrentController
from bvphys.model.steer import SteerController

ENGINES = ("numpy", "compiled")


def rate(ctrl: object, b: int, world: World, engine: str = "auto", repeats: int = 3) -> float:
    p0 = np.tile([-2.8, 1.2, 0.0], (b, 1))
    kw = dict(sigma=0.1, record=False, engine=engine)
    simulate(world, ctrl, p0, 0.5, 0.05, 0, **kw)  # compile / warm
    best = float("inf")
    for r in range(repeats):
        t = time.perf_counter()
        simulate(world, ctrl, p0, 8.0, 0.05, r, **kw)
        best = min(best, time.perf_counter() - t)
    return b * 160 / best


def act_rate(ctrl: Any, b: int, steps: int = 200) -> float:
    """Vehicle-steps per second of ``ctrl.act`` alone on fixed readings."""
    s = np.random.default_rng(1).uniform(0.0, 4.0, (b, 2))
    state = ctrl.init(s, 0.05)
    _, state = ctrl.act(state, s, 0.05)  # compile / warm
    t = time.perf_counter()
    for _ in range(steps):
        _, state = ctrl.act(state, s, 0.05)
    return b * steps / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, default=1000)
    b = ap.parse_args().vehicles
    world = World(vehicle=VehicleParams(v_max=4.0))
    print(f"{date.today()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    paper = World()  # no top speed: the RBF runs in the SIMD kernels
    print(f"whole run, B = {b} (M vehicle-steps/s)")
    for name, ctrl, w in (
        ("rbf, paper body (compiled kernels)", RBFController.fit_line(), paper),
        ("rbf, ladder body (v_max = 4)", RBFController.fit_line(), world),
        ("steer, filtered (compiled twin)", SteerController.naive(filter=SensorFilter(0.4)), world),
    ):
        print(f"  {name:<44} {rate(ctrl, b, w) / 1e6:8.2f}")
    rng = np.random.default_rng(0)
    print(f"recurrent vehicle, B = {b}: whole run numpy / compiled step; the step alone")
    for hidden, fb in ((4, False), (8, True), (16, True)):
        net = RecurrentController.for_world(world, hidden=hidden, feedback=fb)
        net = net.with_theta(net.theta + rng.normal(0.0, 0.3, net.theta.size))
        per = -(-b // 16)  # 16 candidates' rows, at least b vehicles in all
        rows = net.stack(net.theta + rng.normal(0.0, 0.1, (16, net.theta.size)), per)
        for what, ctrl, n in ((f"{hidden} units{' + feedback' if fb else ''}", net, b),
                              ("  a row of weights each", rows, 16 * per)):  # fmt: skip
            whole = [rate(ctrl, n, world, e) for e in ENGINES]
            step = [act_rate(c, n) for c in (ctrl, actor_twin(ctrl))]
            print(f"  {what:<28} {whole[0] / 1e6:6.2f} / {whole[1] / 1e6:6.2f}    "
                  f"step {step[0] / 1e6:6.2f} / {step[1] / 1e6:6.2f}")  # fmt: skip


if __name__ == "__main__":
    main()

"""Speed measurements shared by ``bvphys bench`` and ``benchmarks/bench_speed.py``.

:func:`ceiling` is the random-number limit: the fill rate of
``Generator.standard_normal`` into a preallocated ``(B, 2)`` array, halved (two normals per
vehicle-step). :func:`rate` is vehicle-steps per second of one backend and engine with
a perturbed RBF controller from random poses (compilation excluded).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from bvphys.controllers import RBFController
from bvphys.simulate import World, simulate

#: Each figure is the best of this many timed runs (the machine is shared; the best run
#: is the one least disturbed).
REPEATS = 3


def ceiling(b: int, reps: int) -> float:
    """Vehicle-steps per second allowed by drawing the noise alone."""
    rng = np.random.default_rng(0)
    out = np.empty((b, 2))
    rng.standard_normal(out=out)
    best = np.inf
    for _ in range(REPEATS):
        t = time.perf_counter()
        for _ in range(reps):
            rng.standard_normal(out=out)
        best = min(best, time.perf_counter() - t)
    return reps * b * 2 / best / 2


def rate(backend: str, engine: str, b: int, steps: int, threads: int = 1) -> float:
    """Vehicle-steps per second of ``simulate`` with B vehicles for ``steps`` steps."""
    base = RBFController.fit_line()
    ctrl = base.with_weights(base.weights_array + np.linspace(-0.2, 0.2, base.n))
    rng = np.random.default_rng(0)
    p0 = np.column_stack([rng.uniform(-3, 3, b), rng.uniform(-3, 3, b), rng.uniform(-3, 3, b)])
    kw: dict[str, Any] = dict(
        backend=backend, sigma=0.05, record=False, engine=engine, threads=threads
    )
    simulate(World(), ctrl, p0, 0.1, 0.05, rng, **kw)  # warm up / compile
    best = np.inf
    for _ in range(REPEATS):
        t = time.perf_counter()
        simulate(World(), ctrl, p0, steps * 0.05, 0.05, rng, **kw)
        best = min(best, time.perf_counter() - t)
    return b * steps / best


def table(batches: tuple[int, ...], threads: int = 2) -> list[str]:
    """Lines of the speed table (M vehicle-steps/s) for the given batch sizes."""
    lines = [
        f"{'B':>7} {'ceiling':>9} {'kin np':>8} {'kin nb':>8} {f'kin nb x{threads}':>9} "
        f"{'sde np':>8} {'sde nb':>8} {'kin/ceil':>8} {'sde/ceil':>8}   (M vehicle-steps/s)"
    ]
    for b in batches:
        steps = max(20, 2_000_000 // b)
        c = ceiling(b, steps)
        kn = rate("kinematic", "numpy", b, max(10, steps // 4))
        kf = rate("kinematic", "numba", b, steps)
        k2 = rate("kinematic", "numba", b, steps, threads=threads)
        sn = rate("sde", "numpy", b, max(10, steps // 4))
        sf = rate("sde", "numba", b, steps)
        lines.append(
            f"{b:7d} {c / 1e6:9.1f} {kn / 1e6:8.2f} {kf / 1e6:8.2f} {k2 / 1e6:9.2f} "
            f"{sn / 1e6:8.2f} {sf / 1e6:8.2f} {kf / c:8.2f} {sf / c:8.2f}"
        )
    return lines

"""Speed measurements shared by ``bvphys bench`` and ``benchmarks/bench_speed.py``.

`ceiling` is the random-number limit: the fill rate of
``Generator.standard_normal`` into a preallocated ``(B, 2)`` array, halved (two normals per
vehicle-step). `rate` is vehicle-steps per second of one backend and engine with
a perturbed RBF controller from random poses (compilation excluded), or with
``per_candidate`` an `RBFBatch` of B rows of weights (one
controller per vehicle, as CMA-ES and SPSA batches run); with ``threads`` the same run
(same numbers) on more threads; `rate_processes` runs independent batches (their
own seeds) in several processes at once, as a sweep does.
"""

from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from bvphys.model.controllers import RBFBatch, RBFController
from bvphys.model.protocol import Controller
from bvphys.sim.rollout import World, simulate

#: Each figure is the best of this many timed runs (the machine is shared; the best run
#: is the one least disturbed).
REPEATS = 5
#: Vehicle-steps per timed run (long enough for the noise drawn a block ahead to pay).
WORK = 4_000_000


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


def controller(b: int, per_candidate: bool, rng: np.random.Generator) -> Controller:
    """The timed controller: the paper's RBF line perturbed (weights +- 0.2), or B
    candidates of it (weights + N(0, 0.2^2) each)."""
    base = RBFController.fit_line()
    if per_candidate:
        return RBFBatch.stack(base, base.weights_array + rng.normal(0.0, 0.2, (b, base.n)))
    return base.with_weights(base.weights_array + np.linspace(-0.2, 0.2, base.n))


def _timed_runs(
    backend: str,
    engine: str,
    b: int,
    steps: int,
    threads: int,
    seed: int,
    repeats: int,
    per_candidate: bool = False,
) -> float:
    """Best wall time (s) of ``repeats`` runs of B vehicles for ``steps`` steps."""
    rng = np.random.default_rng(seed)
    ctrl = controller(b, per_candidate, rng)
    p0 = np.column_stack([rng.uniform(-3, 3, b), rng.uniform(-3, 3, b), rng.uniform(-3, 3, b)])
    kw: dict[str, Any] = dict(
        backend=backend, sigma=0.05, record=False, engine=engine, threads=threads
    )
    simulate(World(), ctrl, p0, 0.1, 0.05, rng, **kw)  # warm up / compile
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        simulate(World(), ctrl, p0, steps * 0.05, 0.05, rng, **kw)
        best = min(best, time.perf_counter() - t)
    return best


def rate(
    backend: str, engine: str, b: int, steps: int, threads: int = 1, per_candidate: bool = False
) -> float:
    """Vehicle-steps per second of ``simulate`` with B vehicles for ``steps`` steps."""
    wall = _timed_runs(backend, engine, b, steps, threads, 0, REPEATS, per_candidate)
    return b * steps / wall


def _worker(args: tuple[str, int, int, int]) -> float:
    backend, b, steps, seed = args
    _timed_runs(backend, "compiled", b, min(steps, 20), 1, seed, 1)  # load the kernels
    _BARRIER.wait()  # all processes start the timed runs together
    t = time.perf_counter()
    _timed_runs(backend, "compiled", b, steps, 1, seed, REPEATS)
    return time.perf_counter() - t


_BARRIER: Any = None


def _init(barrier: Any) -> None:
    global _BARRIER
    _BARRIER = barrier


def rate_processes(backend: str, b: int, steps: int, procs: int = 2) -> float:
    """Total vehicle-steps per second of ``procs`` processes, each running its own batch
    of B vehicles (its own seed) on one core, started together."""
    ctx = multiprocessing.get_context("spawn")
    barrier = ctx.Barrier(procs)
    with ProcessPoolExecutor(procs, mp_context=ctx, initializer=_init, initargs=(barrier,)) as ex:
        walls = list(ex.map(_worker, [(backend, b, steps, s) for s in range(procs)]))
    return procs * REPEATS * b * steps / max(walls)


#: One measured row: backend, batch size, rates (vehicle-steps per second), threads.
Row = dict[str, float | int | str]


def measure(batches: tuple[int, ...], threads: int = 2) -> list[Row]:
    """One row per backend and batch size: vehicle-steps per second of the ceiling, the
    numpy reference, the compiled kernels on one core, with ``threads`` threads (the
    same numbers) and in ``threads`` processes (independent batches), and the kernels
    with one controller per vehicle on one core (``kernels_per_candidate``)."""
    rows: list[Row] = []
    for backend in ("kinematic", "sde"):
        for b in batches:
            steps = max(20, WORK // b)
            rows.append(
                {
                    "backend": backend,
                    "batch": b,
                    "ceiling": ceiling(b, steps),
                    "numpy": rate(backend, "numpy", b, max(10, steps // 8)),
                    "kernels": rate(backend, "compiled", b, steps),
                    "kernels_threads": rate(backend, "compiled", b, steps, threads=threads),
                    "kernels_processes": rate_processes(backend, b, steps, threads),
                    "kernels_per_candidate": rate(
                        backend, "compiled", b, steps, per_candidate=True
                    ),
                    "threads": threads,
                }
            )
    return rows


def table(
    batches: tuple[int, ...],
    threads: int = 2,
    rows: list[dict[str, float | int | str]] | None = None,
) -> list[str]:
    """Lines of the speed table (M vehicle-steps/s) of `measure`'s rows (measured
    here when not given): the ceiling; numpy and numba, one core; numba with ``threads``
    threads (the same numbers) and in ``threads`` processes (independent batches); the
    ratios; one controller per vehicle (``cand``), and per batch size the per-candidate
    sde's slowdown against the per-candidate kinematic."""
    rows = measure(batches, threads) if rows is None else rows
    n = threads
    head = (
        "B",
        "ceiling",
        "np",
        "nb",
        f"nb {n}thr",
        f"nb {n}proc",
        "nb cand",
        "/ceil",
        f"{n}thr",
        f"{n}proc",
    )
    lines = [
        "M vehicle-steps/s; np = numpy reference, nb = compiled, one core unless stated;",
        f"/ceil = nb / ceiling; {n}thr, {n}proc = speed-up over nb; nb cand = one",
        "controller per vehicle (an RBFBatch, as CMA-ES and SPSA run)",
    ]
    for backend in ("kinematic", "sde"):
        lines.append(f"{backend}:")
        lines.append(" ".join(f"{h:>9}" for h in head))
        for r in (r for r in rows if r["backend"] == backend):
            vals = [float(r[k]) for k in ("ceiling", "numpy", "kernels", "kernels_threads")]
            vals.append(float(r["kernels_processes"]))
            vals.append(float(r["kernels_per_candidate"]))
            c, nb = vals[0], vals[2]
            lines.append(
                f"{int(r['batch']):9d} "
                + " ".join(f"{v / 1e6:9.2f}" for v in vals)
                + f" {nb / c:9.2f} {vals[3] / nb:9.2f} {vals[4] / nb:9.2f}"
            )
    cand = {(r["backend"], r["batch"]): float(r["kernels_per_candidate"]) for r in rows}
    for b in sorted({int(r["batch"]) for r in rows}):
        if ("kinematic", b) in cand and ("sde", b) in cand:
            slow = cand["kinematic", b] / cand["sde", b]
            lines.append(f"B = {b}: per-candidate kinematic / per-candidate sde = {slow:.2f}")
    return lines

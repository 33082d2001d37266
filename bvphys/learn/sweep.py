"""Many training runs over sigma x seed on any ``concurrent.futures.Executor``.

Local processes by default (:class:`concurrent.futures.ProcessPoolExecutor`, all cores),
or a Dask cluster: ``distributed.Client(address).get_executor()`` behaves as an Executor.
Each run trains in ``OUT/runs/sigma_S/seed_K/`` and writes ``result.json`` there as soon
as it finishes (atomically); a restarted sweep skips runs whose result is there. A run
that raises is retried once, then reported in ``OUT/sweep.json`` under ``failed`` —
never dropped silently.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.errors import BvphysError
from bvphys.io.files import read_json, write_json
from bvphys.io.progress import bar
from bvphys.model.seeding import seed_of


@dataclass(frozen=True)
class RunSpec:
    """One training run of a sweep: the scenario's TOML data, sigma, seed index, directory."""

    raw: dict[str, Any]
    sigma: float
    index: int
    seed: int
    out: str
    preset: str | None
    overrides: tuple[tuple[str, Any], ...] = ()

    @property
    def key(self) -> str:
        return f"sigma_{self.sigma:.3f}/seed_{self.index:02d}"


def run_one(spec: RunSpec) -> dict[str, Any]:
    """Train one run (in a worker) and write its ``result.json``; returns the result."""
    from bvphys.analysis.equilibrium import equilibrium
    from bvphys.io.scenario import parse_scenario
    from bvphys.learn.trainer import train_or_load

    scenario = parse_scenario(spec.raw).with_sigma(spec.sigma)
    out = Path(spec.out)
    ctrl = train_or_load(scenario, out, spec.seed, spec.preset, **dict(spec.overrides))
    eq = equilibrium(ctrl)
    result = {
        "sigma": spec.sigma,
        "index": spec.index,
        "seed": spec.seed,
        "controller": ctrl.to_json(),
        "equilibrium": eq.s,
        "method": eq.method,
    }
    write_json(out / "result.json", result)
    return result


def seeds_for(root: int, sigmas: Sequence[float], runs: int) -> list[list[int]]:
    """Independent seeds per (sigma, run) spawned from one root ``SeedSequence``."""
    ss = np.random.SeedSequence(root)
    children = ss.spawn(len(sigmas) * runs)
    return [[seed_of(children[i * runs + j]) for j in range(runs)] for i in range(len(sigmas))]


def make_executor(
    scheduler: str | None, workers: int | None, timeout: float = 10.0
) -> tuple[cf.Executor, Any]:
    """A local process pool, or a Dask client's executor (returns it and the client);
    ``timeout`` seconds to reach the scheduler."""
    if scheduler is None:
        return cf.ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1), None
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover
        raise BvphysError(
            "--scheduler needs dask.distributed: pip install 'bvphys[dask]'"
        ) from None
    try:
        client = Client(scheduler, timeout=f"{timeout}s")
    except (OSError, TimeoutError) as exc:
        raise BvphysError(
            f"cannot reach the Dask scheduler at {scheduler} ({exc}); check the "
            "address and that the scheduler is running"
        ) from None
    return client.get_executor(pure=False), client  # pure=False: a retry is a new task


def sweep(
    raw: dict[str, Any],
    sigmas: Sequence[float],
    runs: int,
    out: Path,
    seed: int,
    executor: cf.Executor,
    preset: str | None = None,
    overrides: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run (or finish) the sweep; returns and writes ``out/sweep.json``."""
    from bvphys.kernels.scalar import HAVE_NUMBA

    if HAVE_NUMBA:  # fill the compiled-kernel cache once, before the workers need it
        from bvphys.kernels.runner import warm_up

        warm_up()
    seeds = seeds_for(seed, sigmas, runs)
    specs = [
        RunSpec(
            raw,
            float(s),
            j,
            seeds[i][j],
            str(out / "runs" / f"sigma_{s:.3f}" / f"seed_{j:02d}"),
            preset,
            tuple(sorted((overrides or {}).items())),
        )
        for i, s in enumerate(sigmas)
        for j in range(runs)
    ]
    results: dict[str, dict[str, Any]] = {}
    todo = []
    for spec in specs:
        done = Path(spec.out) / "result.json"
        if done.is_file():
            try:
                results[spec.key] = read_json(done, "run result")
                continue
            except BvphysError:
                pass
        todo.append(spec)
    failed: dict[str, str] = {}
    attempts = {spec.key: 0 for spec in todo}
    pending = {executor.submit(run_one, spec): spec for spec in todo}
    for spec in todo:
        attempts[spec.key] = 1
    progress = iter(bar(range(len(todo)), "sweep", total=len(todo)))
    while pending:
        done_set, _ = cf.wait(list(pending), return_when=cf.FIRST_COMPLETED)
        for fut in done_set:
            spec = pending.pop(fut)
            try:
                results[spec.key] = fut.result()
                next(progress, None)
            except Exception as exc:  # noqa: BLE001 - a worker failure of any kind
                if attempts[spec.key] < 2:
                    attempts[spec.key] += 1
                    pending[executor.submit(run_one, spec)] = spec
                else:
                    failed[spec.key] = "".join(traceback.format_exception_only(exc)).strip()
                    next(progress, None)
    summary = {
        "sigmas": list(sigmas),
        "runs": runs,
        "seed": seed,
        "preset": preset,
        "results": [results[s.key] for s in specs if s.key in results],
        "failed": failed,
    }
    write_json(out / "sweep.json", summary)
    return summary


def equilibrium_table(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """Per sigma: mean, min and max equilibrium stimulus over the runs (Fig. 2)."""
    rows = []
    for s in summary["sigmas"]:
        vals = [
            r["equilibrium"]
            for r in summary["results"]
            if abs(r["sigma"] - s) < 1e-12 and r["equilibrium"] is not None
        ]
        n_all = sum(1 for r in summary["results"] if abs(r["sigma"] - s) < 1e-12)
        if vals:
            rows.append(
                {
                    "sigma": s,
                    "mean": float(np.mean(vals)),
                    "min": float(np.min(vals)),
                    "max": float(np.max(vals)),
                    "runs": n_all,
                    "with_zero": len(vals),
                }
            )
        else:
            rows.append(
                {"sigma": s, "mean": None, "min": None, "max": None, "runs": n_all, "with_zero": 0}
            )
    return rows

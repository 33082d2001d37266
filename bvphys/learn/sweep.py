"""Many training runs over sigma x seed on any ``concurrent.futures.Executor``.

Local processes by default (`concurrent.futures.ProcessPoolExecutor`, all cores),
or a Dask cluster: ``distributed.Client(address).get_executor()`` behaves as an Executor.
Each run trains in ``OUT/runs/sigma_S/seed_K/`` and writes ``result.json`` there as soon
as it finishes (atomically); a restarted sweep skips runs whose result is there and
resumes half-trained runs from their checkpoints. A run that raises is retried once,
then reported in ``OUT/sweep.json`` under ``failed`` — never dropped silently; a worker
that dies breaks a local pool, which is rebuilt and the lost runs retried (see
`sweep`).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import os
import socket
import traceback
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from bvphys.errors import BvphysError
from bvphys.io.files import read_json, write_json
from bvphys.io.progress import bar, warn
from bvphys.model.seeding import seed_of


@dataclass(frozen=True)
class SweepRun:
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


def run_one(spec: SweepRun) -> dict[str, Any]:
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


def checked_result(doc: Any, spec: SweepRun, where: Path) -> dict[str, Any]:
    """A run's ``result.json`` as `run_one` writes it, for this very run (its
    sigma, index and seed), its controller a valid one and its equilibrium that
    controller's (recomputed: 601 evaluations of F); anything else is refused."""
    from bvphys.analysis.equilibrium import equilibrium
    from bvphys.model import registry

    keys = ("sigma", "index", "seed", "controller", "equilibrium", "method")
    if not isinstance(doc, dict) or any(k not in doc for k in keys):
        raise BvphysError(f"{where} is not a run's result (it lacks {', '.join(keys)})")
    if (doc["sigma"], doc["index"], doc["seed"]) != (spec.sigma, spec.index, spec.seed):
        raise BvphysError(f"{where} is another run's result")
    ctrl = registry.from_json(doc["controller"], f"{where} controller")
    try:
        eq = equilibrium(ctrl)
    except (AttributeError, TypeError, ValueError) as exc:
        raise BvphysError(f"{where}: its controller has no connection function F(s)") from exc
    # the same root to 1e-9 (a worker on another machine may round F's last bits apart)
    got = doc["equilibrium"]
    same = (got is None) == (eq.s is None) and (
        eq.s is None
        or (
            isinstance(got, int | float)
            and not isinstance(got, bool)
            and abs(got - eq.s) <= 1e-9 * max(1.0, abs(eq.s))
        )
    )
    if not same or doc["method"] != eq.method:
        raise BvphysError(f"{where}: its equilibrium is not its controller's")
    return dict(doc)


def seeds_for(root: int, sigmas: Sequence[float], runs: int) -> list[list[int]]:
    """Independent seeds per (sigma, run) spawned from one root ``SeedSequence``."""
    ss = np.random.SeedSequence(root)
    children = ss.spawn(len(sigmas) * runs)
    return [[seed_of(children[i * runs + j]) for j in range(runs)] for i in range(len(sigmas))]


@dataclass
class Pool:
    """Where a sweep's runs go: an executor, how many runs it has in flight at once
    (``slots``; None: all of them), and, for a local process pool, how to build a new one
    when a worker dies (``rebuild``). ``client`` is the Dask client, if any."""

    executor: cf.Executor
    slots: int | None = None
    rebuild: Callable[[], cf.Executor] | None = None
    client: Any = None

    def renew(self) -> None:
        """Replace a broken executor by a fresh one (local pools only)."""
        if self.rebuild is None:
            raise BvphysError("the sweep's executor broke and cannot be rebuilt")
        self.executor.shutdown(wait=False, cancel_futures=True)
        self.executor = self.rebuild()

    def close(self) -> None:
        self.executor.shutdown(wait=True)
        if self.client is not None:
            self.client.close()


def die_with_parent(parent: int) -> None:
    """A worker's initializer: the kernel ends the worker when its parent dies
    (``PR_SET_PDEATHSIG``, Linux), so a killed sweep leaves no worker training on; if
    the parent is already gone (the race before the call), it exits at once. A worker
    shows no progress of its own: the sweep's one bar, in the parent, counts its runs."""
    import ctypes
    import signal

    from bvphys.io import progress as worker_progress

    worker_progress.set_quiet(True)

    with contextlib.suppress(OSError, AttributeError):  # not Linux: the pool's own checks
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    if os.getppid() != parent:
        os._exit(1)


def local_pool(workers: int | None) -> Pool:
    """A process pool of ``workers`` processes (default: all cores) that is rebuilt when
    one of its workers dies; its workers die with this process
    (`die_with_parent`)."""
    n = workers or os.cpu_count() or 1
    me = os.getpid()

    def build() -> cf.Executor:
        return cf.ProcessPoolExecutor(max_workers=n, initializer=die_with_parent, initargs=(me,))

    return Pool(build(), slots=n, rebuild=build)


def make_executor(scheduler: str | None, workers: int | None, timeout: float = 10.0) -> Pool:
    """A local process pool (`local_pool`), or a Dask client's executor on the
    scheduler at ``scheduler``; ``timeout`` seconds to reach it. Dask reschedules the
    tasks of a dead worker itself (a task that kills several is then retried here)."""
    if scheduler is None:
        return local_pool(workers)
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover
        raise BvphysError(
            "--scheduler needs dask.distributed: pip install 'bvphys[dask]'"
        ) from None
    _probe(scheduler, timeout)
    try:
        client = Client(scheduler, timeout=f"{timeout}s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise BvphysError(
            f"cannot reach the Dask scheduler at {scheduler} ({exc}); check the "
            "address and that the scheduler is running"
        ) from None
    # pure=False: a retry is a new task
    return Pool(client.get_executor(pure=False), client=client)


def _probe(scheduler: str, timeout: float) -> None:
    """Refuse at once a ``tcp://`` scheduler address where nothing listens: Dask's
    ``Client`` would retry a refused connection for the whole ``timeout`` (seconds).
    Other addresses (TLS, in-process, a malformed port) are left to ``Client``."""
    parts = urlsplit(scheduler if "://" in scheduler else f"tcp://{scheduler}")
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        return
    if parts.scheme != "tcp" or host is None or port is None:
        return
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        raise BvphysError(
            f"cannot reach the Dask scheduler at {scheduler} ({exc.strerror or exc}); "
            "check the address and that the scheduler is running"
        ) from None


#: Tries of a run that raises (or that alone was running when a worker died).
ATTEMPTS = 2


def gather(
    pool: Pool,
    jobs: dict[Any, tuple[Any, ...]],
    fn: Callable[..., Any],
    on_done: Callable[[Any, Any], None] | None = None,
    desc: str = "",
) -> tuple[dict[Any, Any], dict[Any, str]]:
    """Run ``fn(*args)`` for every job of ``jobs`` (key -> args) on the pool, at most
    ``pool.slots`` at once: ``(results by key, failures by key with why)``; ``on_done(key,
    result)`` as each finishes (so that a kill loses only what was running), a progress
    bar named ``desc`` where given.

    Failures: a job that raises is tried `ATTEMPTS` times, then reported among the
    failures. A worker process that dies (killed, out of memory, ``os._exit``) breaks a
    local pool and loses every job in flight: the pool is rebuilt and the lost jobs go
    again. Which job killed the worker is not known when several were in flight, so each
    lost job is then retried *alone*; a job that breaks the pool while alone is blamed
    (an attempt), so one that always kills its worker ends among the failures while the
    innocent ones beside it finish. Every experiment's pool of work goes through here.
    """
    results: dict[Any, Any] = {}
    todo: deque[Any] = deque(jobs)
    failed: dict[Any, str] = {}
    attempts = dict.fromkeys(jobs, 0)
    suspects: deque[Any] = deque()  # lost with a dead worker among others: run alone
    pending: dict[cf.Future[Any], Any] = {}
    progress = iter(bar(range(len(todo)), desc, total=len(todo))) if desc else iter(())

    def submit(key: Any) -> None:
        pending[pool.executor.submit(fn, *jobs[key])] = key

    def give_up(key: Any, why: str) -> None:
        failed[key] = why
        next(progress, None)

    while todo or suspects or pending:
        if suspects:
            if not pending:
                submit(suspects.popleft())
        else:
            while todo and (pool.slots is None or len(pending) < pool.slots):
                submit(todo.popleft())
        done_set, _ = cf.wait(list(pending), return_when=cf.FIRST_COMPLETED)
        broken = False
        for fut in done_set:
            key = pending.pop(fut)
            try:
                results[key] = fut.result()
            except cf.BrokenExecutor:
                broken = True
                pending[fut] = key  # handled with the rest of the lost jobs below
                continue
            except Exception as exc:  # noqa: BLE001 - a failure of the job itself
                attempts[key] += 1
                if attempts[key] < ATTEMPTS:
                    todo.append(key)
                else:
                    give_up(key, "".join(traceback.format_exception_only(exc)).strip())
                continue
            next(progress, None)
            if on_done is not None:
                on_done(key, results[key])
        if broken:
            lost = list(pending.values())
            pending.clear()
            pool.renew()
            if len(lost) == 1:  # it ran alone: its own fault
                (key,) = lost
                attempts[key] += 1
                if attempts[key] < ATTEMPTS:
                    suspects.append(key)
                else:
                    give_up(key, "its worker process died (killed, or out of memory)")
            else:
                suspects.extend(lost)
    return results, failed


def sweep(
    raw: dict[str, Any],
    sigmas: Sequence[float],
    runs: int,
    out: Path,
    seed: int,
    executor: cf.Executor | Pool,
    preset: str | None = None,
    overrides: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run (or finish) the sweep; returns and writes ``out/sweep.json``.

    Failures: a run that raises is tried `ATTEMPTS` times, then reported under
    ``failed``. A worker process that dies (killed, out of memory, ``os._exit``) breaks
    a local pool and loses every run in flight: the pool is rebuilt and the lost runs go
    again. Which run killed the worker is not known when several were in flight, so each
    lost run is then retried *alone*; a run that breaks the pool while alone is blamed
    (an attempt), so a run that always kills its worker ends under ``failed`` while the
    innocent runs beside it finish.
    """
    from bvphys.sim.warm import ensure_compiled

    ensure_compiled(None)  # fill the kernel cache once, before the workers need it
    pool = executor if isinstance(executor, Pool) else Pool(executor)
    seeds = seeds_for(seed, sigmas, runs)
    specs = [
        SweepRun(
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
    jobs: dict[Any, tuple[Any, ...]] = {}
    for spec in specs:
        done = Path(spec.out) / "result.json"
        if done.is_file() or done.exists():
            try:
                results[spec.key] = checked_result(read_json(done, "run result"), spec, done)
                continue
            except BvphysError as exc:  # run it again: a bad result never reaches sweep.json
                warn(f"{exc}; running {spec.key} again")
        jobs[spec.key] = (spec,)
    got, failed = gather(pool, jobs, run_one, desc="sweep")
    results |= got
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

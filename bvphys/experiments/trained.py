"""The learnt ladder classes an experiment trains, kept on disk, and its job pool.

The ladder (`bvphys.experiments.ladder`) and the swarm studies train the same rungs
(`bvphys.learn.ladder`) with the same recipe and seeds: rung r at the experiment's
i-th sigma with seed k draws its training seed from ``SeedSequence([train_root, i,
k])``, so the same scenario settings give the same controllers in either. Each trained
controller is written atomically to ``cache/RUNG_sigmaS_seedK.json``; a killed run
resumes with what it had trained (a file that is not a valid controller is trained
again, with a warning).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.errors import BvphysError
from bvphys.io.controllers import controller_from_json
from bvphys.io.files import MAX_BYTES, read_json, write_json
from bvphys.io.ladder import LadderParams
from bvphys.io.progress import say, warn
from bvphys.learn import ladder as learn
from bvphys.learn.sweep import gather
from bvphys.model.seeding import seed_of
from bvphys.model.world import World

#: every learnt rung trains on 8 s episodes (the Table II duration)
TRAIN_DURATION = 8.0


def run_jobs(
    pool: Any,
    jobs: dict[Any, tuple[Any, ...]],
    fn: Any,
    on_done: Callable[[Any, Any], None] | None = None,
    what: str = "job",
) -> dict[Any, Any]:
    """The jobs on the run's pool (`bvphys.learn.sweep.gather`: retries, dead
    workers); a job that fails every try stops the experiment with one line."""
    done, failed = gather(pool, jobs, fn, on_done)
    if failed:
        key, why = next(iter(failed.items()))
        raise BvphysError(f"{what} {key} failed on every try: {why.splitlines()[-1]}")
    return done


def kept(path: Path, world: World) -> dict[str, Any] | None:
    """A trained controller a killed run kept (its JSON), or None: not there, or not a
    valid controller file (then trained again, with a warning)."""
    if not path.exists():
        return None
    try:
        doc = read_json(path, "ladder controller", MAX_BYTES["controller"])
        controller_from_json(doc, str(path), world)
    except BvphysError as exc:
        warn(f"{exc}; training it again")
        return None
    return dict(doc)


def train_job(
    rung: str, world: World, sigma: float, lp: LadderParams, seed: int, h: float, backend: str
) -> dict[str, Any]:
    """One training of ``rung`` (`bvphys.learn.ladder.train`): its JSON, the objective's
    history and the seconds it took."""
    t0 = time.perf_counter()
    recipe = lp.recipe(TRAIN_DURATION, h)
    ctrl, history = learn.train(rung, world, sigma, recipe, seed, backend=backend)
    return {"controller": ctrl.to_json(), "history": history, "seconds": time.perf_counter() - t0}


def train_rungs(
    pool: Any,
    rungs: list[str],
    sigmas: list[float],
    lp: LadderParams,
    world: World,
    h: float,
    backend: str,
    train_root: int,
    cache: Path,
    label: str = "ladder",
) -> dict[tuple[str, float, int], dict[str, Any]]:
    """Every ``rung`` at every sigma with ``lp.seeds`` seeds: ``(rung, sigma, k) ->
    controller JSON``, trained on ``pool`` or read back from ``cache``."""
    out: dict[tuple[str, float, int], dict[str, Any]] = {}
    jobs = {}
    for i, sigma in enumerate(sigmas):
        for k in range(lp.seeds):
            seed = seed_of(np.random.SeedSequence([train_root, i, k]))
            for rung in rungs:
                found = kept(cache / f"{rung}_sigma{sigma:g}_seed{k}.json", world)
                if found is not None:
                    out[(rung, sigma, k)] = found
                else:
                    jobs[(rung, sigma, k)] = (rung, world, sigma, lp, seed, h, backend)
    if jobs:
        budget = lp.recipe(TRAIN_DURATION).budget
        say(f"  {label}: {len(jobs)} trainings ({budget} episodes each)")

    def keep(key: tuple[str, float, int], r: dict[str, Any]) -> None:
        rung, sigma, k = key
        write_json(cache / f"{rung}_sigma{sigma:g}_seed{k}.json", r["controller"])
        out[key] = r["controller"]

    run_jobs(pool, jobs, train_job, keep, f"{label} training")
    return out

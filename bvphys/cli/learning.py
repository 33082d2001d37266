"""``bvphys train``, ``sweep``, ``baseline`` and ``reproduce``.

Each handler checks every input (options, scenario, checkpoint, scheduler) before it
creates a directory or a file.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from bvphys.cli.args import at_least, check_file_out, non_negative, positive, seed_of
from bvphys.errors import BvphysError


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key in ("iterations", "episodes", "backend", "optimizer", "parametrisation"):
        val = getattr(args, key, None)
        if val is not None:
            if isinstance(val, int):
                at_least(f"--{key}", val)
            out[key] = val
    return out


def _check_scheduler(scheduler: str | None) -> None:
    """Reach the Dask scheduler now, before any work (and before anything is written)."""
    if scheduler:
        from bvphys.learn.sweep import make_executor

        make_executor(scheduler, None).close()


def train(args: argparse.Namespace) -> int:
    from bvphys.analysis.equilibrium import equilibrium
    from bvphys.io.files import check_writable_dir
    from bvphys.io.scenario import load_scenario
    from bvphys.io.training import override
    from bvphys.learn.trainer import Trainer

    seed = seed_of(args)
    scenario = load_scenario(args.scenario)
    params = override(scenario.training_for(args.preset), **_overrides(args))
    if args.resume is not None:
        if args.out is not None:
            raise BvphysError("give either --out DIR (a new run) or --resume DIR, not both")
        out = Path(args.resume)
        trainer = Trainer(scenario, params, seed, out)
        trainer.load()  # refuses a missing, corrupt or foreign checkpoint
    else:
        out = Path(args.out or Path("results") / "train" / scenario.name)
        if (out / "checkpoint.json").exists():
            raise BvphysError(
                f"{out} already holds a training run; continue it with --resume "
                f"{out} or choose another --out"
            )
        check_writable_dir(out)
        trainer = Trainer(scenario, params, seed, out)
    ctrl = trainer.run(resume=args.resume is not None, desc=f"training {scenario.name}")
    from bvphys.viz.plots import history_figure, save_figure

    title = f"{scenario.name} ({params.preset})"
    save_figure(history_figure(trainer.history, title=title), out / "history")
    eq = equilibrium(ctrl)
    eq_text = "no zero in range" if eq.s is None else f"S = {eq.s:.4f} ({eq.method})"
    print(f"trained {params.iterations} iterations ({params.preset} preset); equilibrium {eq_text}")
    print(f"controller: {out / 'controller.json'}; history: {out / 'history.csv'}")
    return 0


def sweep(args: argparse.Namespace) -> int:
    from dataclasses import replace

    import numpy as np

    from bvphys.experiments.learning import run_sweep
    from bvphys.io.files import check_writable_dir
    from bvphys.io.scenario import load_scenario

    seed = seed_of(args)
    scenario = load_scenario(args.scenario)
    scenario.training_for(args.preset)  # refuses an unknown preset
    at_least("--runs", args.runs)
    at_least("--workers", args.workers)
    non_negative("--sigma", args.sigma)
    overrides = _overrides(args)
    ex = scenario.experiment
    if args.runs is not None:
        ex = replace(ex, runs=args.runs)
    if args.sigma:
        ex = replace(ex, sigmas=tuple(args.sigma))
    scenario = replace(scenario, experiment=ex)
    out = check_writable_dir(args.out or Path("results") / "sweep" / scenario.name)
    _check_scheduler(args.scheduler)
    result = run_sweep(
        scenario,
        np.random.SeedSequence(seed),
        out,
        args.scheduler,
        args.workers,
        args.preset,
        **overrides,
    )
    result.write(out, seed)
    for t in result.tables:
        print(t.format())
    if result.data["failed"]:
        print(f"{len(result.data['failed'])} runs failed; see {out / 'sweep.json'}")
        return 1
    print(f"results in {out}")
    return 0


def baseline(args: argparse.Namespace) -> int:
    from bvphys.analysis.baseline import DEFAULT_GRID, grid_search
    from bvphys.experiments.common import Table
    from bvphys.io.files import write_json
    from bvphys.model.world import World

    seed = seed_of(args)
    non_negative("--sigma", args.sigma)
    for a in args.a or []:
        positive("--a", a)
    for d in args.duration:
        positive("--duration", d)
    at_least("--trajectories", args.trajectories)
    at_least("--trials", args.trials)
    check_file_out("--json", args.json)
    grid = args.a or list(DEFAULT_GRID)
    g = grid_search(
        World(),
        args.sigma,
        grid,
        tuple(args.duration),
        args.trajectories,
        args.trials,
        seed=seed,
    )
    rows = [
        [r["a"]]
        + [
            v
            for d in args.duration
            for v in (
                r[f"table1@{d:g}"]["stimulus_at_mean_final_position"],
                100 * r[f"table2@{d:g}"]["success_rate"],
            )
        ]
        for r in g["rows"]
    ]
    cols = ["a"] + [f"{t} {d:g}s" for d in args.duration for t in ("T1 S", "T2 %")]
    best = ", ".join(f"{k}: a = {v['a']:g}" for k, v in g["best"].items())
    print(
        Table(f"line F = a (4 - s), sigma = {args.sigma:g}", cols, rows, f"best: {best}").format()
    )
    if args.json:
        write_json(args.json, g)
    return 0


def reproduce(args: argparse.Namespace) -> int:
    from bvphys.experiments import reproduce_paper
    from bvphys.experiments.common import RunContext
    from bvphys.io.files import check_writable_dir

    seed = seed_of(args)
    at_least("--workers", args.workers)
    out = check_writable_dir(
        args.out or Path("results") / ("reproduce-quick" if args.quick else "reproduce")
    )
    _check_scheduler(args.scheduler)
    ctx = RunContext(seed, out / "controllers", args.scheduler, args.workers, args.quick)
    result = reproduce_paper(out, ctx)
    result.write(out, seed)
    for c in result.claims:
        print(f"[{c['verdict']}] {c['claim']} — {c['evidence']}")
    print(
        f"report: {out / 'report.md'} and {out / 'report.html'} "
        f"({result.data['total_seconds']:.0f} s)"
    )
    return 0

"""``bvphys train``, ``sweep``, ``baseline`` and ``reproduce``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from bvphys.errors import BvphysError


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key in ("iterations", "episodes", "backend"):
        val = getattr(args, key, None)
        if val is not None:
            if key != "backend" and val < 1:
                raise BvphysError(f"--{key} must be >= 1, got {val}")
            out[key] = val
    return out


def train(args: argparse.Namespace) -> int:
    from bvphys.analysis.equilibrium import equilibrium
    from bvphys.io.files import check_writable_dir
    from bvphys.io.scenario import load_scenario
    from bvphys.io.training import override
    from bvphys.learn.trainer import Trainer

    scenario = load_scenario(args.scenario)
    params = override(scenario.training_for(args.preset), **_overrides(args))
    if args.resume is not None:
        out = Path(args.resume)
        if args.out is not None and Path(args.out) != out:
            raise BvphysError("give either --out DIR or --resume DIR, not both")
        trainer = Trainer(scenario, params, args.seed, out)
        trainer.load()  # refuses a missing or foreign checkpoint before anything is written
    else:
        out = Path(args.out or Path("results") / "train" / scenario.name)
        if (out / "checkpoint.json").exists():
            raise BvphysError(
                f"{out} already holds a training run; continue it with --resume "
                f"{out} or choose another --out"
            )
        check_writable_dir(out)
        trainer = Trainer(scenario, params, args.seed, out)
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

    from bvphys.experiments.learning import run_sweep
    from bvphys.io.files import check_writable_dir
    from bvphys.io.scenario import load_scenario
    from bvphys.io.training import PRESETS

    scenario = load_scenario(args.scenario)
    if args.preset is not None and args.preset not in PRESETS:
        raise BvphysError(f"unknown preset {args.preset!r}; choose one of {', '.join(PRESETS)}")
    ex = scenario.experiment
    if args.runs is not None:
        if args.runs < 1:
            raise BvphysError(f"--runs must be >= 1, got {args.runs}")
        ex = replace(ex, runs=args.runs)
    if args.sigma:
        if min(args.sigma) < 0:
            raise BvphysError("--sigma must be >= 0")
        ex = replace(ex, sigmas=tuple(args.sigma))
    if args.workers is not None and args.workers < 1:
        raise BvphysError(f"--workers must be >= 1, got {args.workers}")
    scenario = replace(scenario, experiment=ex)
    out = check_writable_dir(args.out or Path("results") / "sweep" / scenario.name)
    import numpy as np

    result = run_sweep(
        scenario,
        np.random.SeedSequence(args.seed),
        out,
        args.scheduler,
        args.workers,
        args.preset,
        **_overrides(args),
    )
    result.write(out, args.seed)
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
    from bvphys.sim.rollout import World

    if args.sigma < 0:
        raise BvphysError(f"--sigma must be >= 0, got {args.sigma}")
    grid = args.a or list(DEFAULT_GRID)
    g = grid_search(
        World(),
        args.sigma,
        grid,
        tuple(args.duration),
        args.trajectories,
        args.trials,
        seed=args.seed,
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

    if args.workers is not None and args.workers < 1:
        raise BvphysError(f"--workers must be >= 1, got {args.workers}")
    out = check_writable_dir(
        args.out or Path("results") / ("reproduce-quick" if args.quick else "reproduce")
    )
    if args.scheduler:
        from bvphys.learn.sweep import make_executor

        ex, client = make_executor(args.scheduler, None)  # fail early, before any work
        ex.shutdown()
        client.close()
    ctx = RunContext(args.seed, out / "controllers", args.scheduler, args.workers, args.quick)
    result = reproduce_paper(out, ctx)
    result.write(out, args.seed)
    for c in result.claims:
        print(f"[{c['verdict']}] {c['claim']} — {c['evidence']}")
    print(
        f"report: {out / 'report.md'} and {out / 'report.html'} "
        f"({result.data['total_seconds']:.0f} s)"
    )
    return 0

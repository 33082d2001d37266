"""CLI commands for learning: ``train``, ``sweep``, ``baseline``."""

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


def cmd_train(args: argparse.Namespace) -> int:
    from bvphys.analysis import equilibrium
    from bvphys.fileio import check_writable_dir
    from bvphys.scenario import load_scenario
    from bvphys.spsa import override, train_params
    from bvphys.train import Trainer

    scenario = load_scenario(args.scenario)
    params = override(train_params(scenario.raw.get("training"), args.preset), **_overrides(args))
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
    eq = equilibrium(ctrl)
    eq_text = "no zero in range" if eq.s is None else f"S = {eq.s:.4f} ({eq.method})"
    print(f"trained {params.iterations} iterations ({params.preset} preset); equilibrium {eq_text}")
    print(f"controller: {out / 'controller.json'}; history: {out / 'history.csv'}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from bvphys.experiments.learning import run_sweep
    from bvphys.fileio import check_writable_dir
    from bvphys.scenario import load_scenario
    from bvphys.spsa import PRESETS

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


def cmd_baseline(args: argparse.Namespace) -> int:
    from bvphys.baseline import DEFAULT_GRID, grid_search
    from bvphys.experiments.common import Table
    from bvphys.fileio import write_json
    from bvphys.simulate import World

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


def cmd_reproduce(args: argparse.Namespace) -> int:
    from bvphys.experiments.common import RunContext
    from bvphys.experiments.report import reproduce
    from bvphys.fileio import check_writable_dir

    if args.workers is not None and args.workers < 1:
        raise BvphysError(f"--workers must be >= 1, got {args.workers}")
    out = check_writable_dir(
        args.out or Path("results") / ("reproduce-quick" if args.quick else "reproduce")
    )
    if args.scheduler:
        from bvphys.sweep import make_executor

        ex, client = make_executor(args.scheduler, None)  # fail early, before any work
        ex.shutdown()
        client.close()
    ctx = RunContext(args.seed, out / "controllers", args.scheduler, args.workers, args.quick)
    result = reproduce(out, ctx)
    result.write(out, args.seed)
    for c in result.claims:
        print(f"[{c['verdict']}] {c['claim']} — {c['evidence']}")
    print(
        f"report: {out / 'report.md'} and {out / 'report.html'} "
        f"({result.data['total_seconds']:.0f} s)"
    )
    return 0


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise BvphysError(f"--size must be WIDTHxHEIGHT, e.g. 640x480, got {text!r}") from None
    if w < 16 or h < 16:
        raise BvphysError(f"--size must be at least 16x16, got {text!r}")
    return w, h


def cmd_render(args: argparse.Namespace) -> int:
    from bvphys.scenario import load_scenario
    from bvphys.viewer import render_to_file

    scenario = load_scenario(args.scenario)
    msg = render_to_file(
        scenario, Path(args.out), args.vehicles, args.fps, args.seed, _size(args.size)
    )
    print(msg)
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from bvphys.scenario import load_scenario
    from bvphys.viewer import view

    scenario = load_scenario(args.scenario)
    n = view(scenario, args.seed, args.vehicles, _size(args.size), args.frames)
    print(f"closed after {n} frames")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from bvphys.bench import table

    if any(b < 1 for b in args.batch):
        raise BvphysError("--batch sizes must be >= 1")
    for line in table(tuple(args.batch), args.threads):
        print(line, flush=True)
    return 0


def register(sub: Any) -> None:
    """Add the learning commands to the CLI's subparsers."""
    from bvphys.cli import _common

    p = sub.add_parser("train", help="train an RBF controller with SPSA + Adam")
    p.add_argument("scenario", help="training scenario (e.g. train/sigma_0.08)")
    p.add_argument("--preset", help="paper | best | quick (default: the scenario's)")
    p.add_argument("--iterations", type=int)
    p.add_argument("--episodes", type=int)
    p.add_argument("--backend", choices=["kinematic", "sde", "physics"])
    p.add_argument("--out", type=Path, help="run directory (default results/train/NAME)")
    p.add_argument("--resume", type=Path, metavar="DIR", help="continue the run in DIR")
    _common(p)
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("sweep", help="training runs over sigma x seed (Fig. 2)")
    p.add_argument("scenario", help="sweep scenario (e.g. paper/fig2)")
    p.add_argument("--scheduler", help="Dask scheduler address (default: local processes)")
    p.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--out", type=Path)
    p.add_argument("--preset")
    p.add_argument("--runs", type=int, help="runs per sigma (default: the scenario's)")
    p.add_argument("--sigma", type=float, nargs="+", help="sigmas (default: the scenario's)")
    p.add_argument("--iterations", type=int)
    p.add_argument("--episodes", type=int)
    _common(p)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("reproduce", help="every table and figure of the paper, and a report")
    p.add_argument("--quick", action="store_true", help="the reduced version (< 2 minutes)")
    p.add_argument("--out", type=Path, help="output directory (default results/reproduce)")
    p.add_argument("--scheduler", help="Dask scheduler address for the training sweeps")
    p.add_argument("--workers", type=int, help="local worker processes for the sweeps")
    _common(p)
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("render", help="render a rollout to a GIF, an MP4 or PNG frames")
    p.add_argument("scenario")
    p.add_argument("--out", required=True, help="FILE.gif, FILE.mp4 or DIR/ (PNG frames)")
    p.add_argument("--vehicles", type=int, default=20)
    p.add_argument("--fps", type=float, default=20.0)
    p.add_argument("--size", default="640x480", help="WIDTHxHEIGHT in pixels")
    _common(p)
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("view", help="a live window (keys: space, right, +/-, up/down, t, r, q)")
    p.add_argument("scenario")
    p.add_argument("--vehicles", type=int, default=20)
    p.add_argument("--size", default="800x700")
    p.add_argument("--frames", type=int, help="quit after this many frames")
    _common(p)
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("bench", help="vehicle-steps per second of the backends vs the ceiling")
    p.add_argument("--batch", type=int, nargs="+", default=[10_000], help="batch sizes B")
    p.add_argument("--threads", type=int, default=2, help="threads for the threaded column")
    _common(p)
    p.set_defaults(func=cmd_bench)

    p = sub.add_parser("baseline", help="grid search of the best line F = a (4 - s)")
    p.add_argument("--sigma", type=float, default=0.1)
    p.add_argument("--a", type=float, nargs="+", help="grid of a (default 0.1 ... 1.0)")
    p.add_argument("--duration", type=float, nargs="+", default=[8.0, 20.0])
    p.add_argument("--trajectories", type=int, default=4000)
    p.add_argument("--trials", type=int, default=2000)
    p.add_argument("--json", type=Path)
    _common(p)
    p.set_defaults(func=cmd_baseline)

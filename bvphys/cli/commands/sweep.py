"""``bvphys sweep``: training runs over sigma x seed (Fig. 2), on local processes or Dask."""

from __future__ import annotations

import argparse
from pathlib import Path

from bvphys.cli.args import (
    at_least,
    check_scheduler,
    compiled,
    seed_of,
    sigma_range,
    threads,
    training_overrides,
)

NAME = "sweep"
HELP = "training runs over sigma x seed (Fig. 2)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="sweep scenario (e.g. paper/fig2)")
    p.add_argument("--scheduler", help="Dask scheduler address (default: local processes)")
    p.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--out", type=Path, help="output directory (default results/sweep/NAME)")
    p.add_argument("--preset", help="a named training recipe (default: the scenario's)")
    p.add_argument("--runs", type=int, help="runs per sigma (default: the scenario's)")
    p.add_argument("--sigma", type=float, nargs="+", help="sigmas (default: the scenario's)")
    p.add_argument("--iterations", type=int, help="iterations per run (default: the preset's)")
    p.add_argument("--episodes", type=int, help="episodes per iteration (default: the preset's)")
    p.add_argument(
        "--resume", action="store_true", help="continue the sweep in --out (finished runs kept)"
    )


def main(args: argparse.Namespace) -> int:
    from dataclasses import replace

    import numpy as np

    from bvphys.experiments.cost import training_cost as _training_cost
    from bvphys.experiments.learning import run_sweep
    from bvphys.io.budget import check
    from bvphys.io.files import check_writable_dir
    from bvphys.io.rundir import digest, run_dir
    from bvphys.io.scenario import load_scenario

    seed = seed_of(args)
    scenario = load_scenario(args.scenario)
    scenario.training_for(args.preset)  # refuses an unknown preset
    at_least("--runs", args.runs)
    threads("--workers", args.workers)
    sigma_range("--sigma", args.sigma)
    overrides = training_overrides(args)
    ex = scenario.experiment
    if args.runs is not None:
        ex = replace(ex, runs=args.runs)
    if args.sigma:
        ex = replace(ex, sigmas=tuple(args.sigma))
    scenario = replace(scenario, experiment=ex)
    vs, mem = _training_cost(scenario.training_for(args.preset), overrides, scenario.sim.h)
    check(
        f"this sweep ({len(ex.sigmas)} x {ex.runs} runs)",
        vs * len(ex.sigmas) * ex.runs,
        mem,
        args.allow_large,
    )
    out = check_writable_dir(args.out or Path("results") / "sweep" / scenario.name)
    check_scheduler(args.scheduler)
    settings = {"raw": scenario.raw, "preset": args.preset, "overrides": overrides}
    settings |= {"runs": ex.runs, "sigmas": list(ex.sigmas)}
    owner = {"command": "sweep", "scenario": scenario.name, "seed": seed}
    compiled(args)
    with run_dir(out, owner | {"sha256": digest(settings)}, args.resume) as rd:
        result = run_sweep(
            scenario,
            np.random.SeedSequence(seed),
            out,
            args.scheduler,
            args.workers,
            args.preset,
            **overrides,
        )
        rd.commit(result.files(seed))
    for t in result.tables:
        print(t.format())
    if result.data["failed"]:
        print(f"{len(result.data['failed'])} runs failed; see {out / 'sweep.json'}")
        return 1
    print(f"results in {out}")
    return 0

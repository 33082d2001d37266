"""``bvphys reproduce``: every table and figure of the paper, and a report."""

from __future__ import annotations

import argparse
from pathlib import Path

from bvphys.cli.args import check_scheduler, compiled, seed_of, threads

NAME = "reproduce"
HELP = "every table and figure of the paper, and a report"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true", help="the reduced version (< 2 minutes)")
    p.add_argument("--out", type=Path, help="output directory (default results/reproduce)")
    p.add_argument("--scheduler", help="Dask scheduler address for the training sweeps")
    p.add_argument("--workers", type=int, help="local worker processes for the sweeps")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the reproduction in --out (a killed one, or again: trainings reused)",
    )


def main(args: argparse.Namespace) -> int:
    from bvphys.experiments import reproduce_paper
    from bvphys.experiments.common import RunContext
    from bvphys.experiments.cost import check_scenario
    from bvphys.experiments.reproduce import PAPER_SCENARIOS
    from bvphys.io.files import check_writable_dir
    from bvphys.io.rundir import run_dir
    from bvphys.io.scenario import load_scenario

    seed = seed_of(args)
    threads("--workers", args.workers)
    for ref in PAPER_SCENARIOS:
        check_scenario(load_scenario(ref), args.quick, args.allow_large)
    out = check_writable_dir(
        args.out or Path("results") / ("reproduce-quick" if args.quick else "reproduce")
    )
    check_scheduler(args.scheduler)
    ctx = RunContext(seed, out / "controllers", args.scheduler, args.workers, args.quick)
    owner = {"command": "reproduce", "quick": bool(args.quick), "seed": seed}
    compiled(args)
    with run_dir(out, owner, args.resume) as rd:
        result = reproduce_paper(out, ctx)
        rd.commit(result.files(seed))
    from bvphys.cli.commands.run import summary

    for line in summary("reproduce", seed, bool(args.quick), result, out):
        print(line)
    print(f"({result.data['total_seconds']:.0f} s in all)")
    return 0

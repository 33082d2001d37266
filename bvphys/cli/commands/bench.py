"""``bvphys bench``: vehicle-steps per second of the backends against the ceiling."""

from __future__ import annotations

import argparse

from bvphys.cli.args import count, seed_of, threads
from bvphys.model.params import MAX_BATCH

NAME = "bench"
HELP = "vehicle-steps per second of the backends vs the ceiling"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--batch", type=int, nargs="+", default=[10_000], help="batch sizes B")
    p.add_argument(
        "--threads", type=int, default=2, help="threads for the threaded column (default: 2)"
    )


def main(args: argparse.Namespace) -> int:
    from bvphys.experiments.speed import table

    seed_of(args)
    for b in args.batch:
        count("--batch", b, MAX_BATCH)
    threads("--threads", args.threads)
    for line in table(tuple(args.batch), args.threads):
        print(line, flush=True)
    return 0

"""``bvphys bench``: vehicle-steps per second of the backends against the ceiling."""

from __future__ import annotations

import argparse

from bvphys.cli.args import at_least, seed_of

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
        at_least("--batch", b)
    at_least("--threads", args.threads)
    for line in table(tuple(args.batch), args.threads):
        print(line, flush=True)
    return 0

"""``bvphys bench``: vehicle-steps per second of the backends against the ceiling."""

from __future__ import annotations

import argparse

from bvphys.cli.args import add_out_file, check_file_out, compiled, count, seed_of, threads
from bvphys.model.params import MAX_BATCH

NAME = "bench"
HELP = "vehicle-steps per second of the backends vs the ceiling"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--batch", type=int, nargs="+", default=[10_000], help="batch sizes B")
    p.add_argument(
        "--threads", type=int, default=2, help="threads for the threaded column (default: 2)"
    )
    add_out_file(p, "the figures as JSON")


def main(args: argparse.Namespace) -> int:
    from bvphys.experiments.speed import measure, table
    from bvphys.io.files import write_json

    seed_of(args)
    for b in args.batch:
        count("--batch", b, MAX_BATCH)
    threads("--threads", args.threads)
    check_file_out("--out", args.out)
    compiled(args)
    rows = measure(tuple(args.batch), args.threads)
    for line in table(tuple(args.batch), args.threads, rows):
        print(line, flush=True)
    if args.out:
        write_json(args.out, {"unit": "vehicle-steps per second", "rows": rows})
    return 0

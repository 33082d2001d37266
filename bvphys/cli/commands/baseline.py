"""``bvphys baseline``: a grid search of the best line F = a (4 - s)."""

from __future__ import annotations

import argparse

from bvphys.cli.args import (
    add_out_file,
    add_vehicles,
    check_file_out,
    compiled,
    count,
    positive,
    seed_of,
    sigma_range,
)

NAME = "baseline"
HELP = "grid search of the best line F = a (4 - s)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--sigma",
        type=float,
        nargs="+",
        default=[0.1],
        help="noise intensities, one grid search each (default: 0.1)",
    )
    p.add_argument("--a", type=float, nargs="+", help="grid of a (default 0.1 ... 1.0)")
    p.add_argument("--duration", type=float, nargs="+", default=[8.0, 20.0], help="default: 8 20")
    add_vehicles(p, 4000, "Table I vehicles per sigma and a", "trajectories")
    p.add_argument(
        "--table2-vehicles",
        dest="trials",
        metavar="N",
        type=int,
        default=2000,
        help="Table II vehicles per sigma and a (default: %(default)s)",
    )
    add_out_file(p, "the results as JSON")


def main(args: argparse.Namespace) -> int:
    from bvphys.analysis.baseline import DEFAULT_GRID, grid_search
    from bvphys.experiments.common import Table
    from bvphys.io.files import write_json
    from bvphys.model.world import World

    seed = seed_of(args)
    sigma_range("--sigma", args.sigma)
    for a in args.a or []:
        positive("--a", a)
    for d in args.duration:
        positive("--duration", d)
    count("--vehicles", args.trajectories)
    count("--table2-vehicles", args.trials)
    check_file_out("--out", args.out)
    compiled(args)
    grid = args.a or list(DEFAULT_GRID)
    results = []
    for i, sigma in enumerate(args.sigma):
        g = grid_search(
            World(),
            sigma,
            grid,
            tuple(args.duration),
            args.trajectories,
            args.trials,
            seed=seed + i,  # each sigma its own noise (seed, seed + 1, ...)
        )
        results.append(g)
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
        title = f"line F = a (4 - s), sigma = {sigma:g}"
        print(Table(title, cols, rows, f"best: {best}").format())
    if args.out:  # one grid search per sigma, in the order given
        write_json(args.out, {"seed": seed, "results": results})
    return 0

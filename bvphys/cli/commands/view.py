"""``bvphys view``: a live window (keys: space, right, +/-, up/down, t, r, q)."""

from __future__ import annotations

import argparse

from bvphys.cli.args import MAX_VEHICLES, add_vehicles, at_least, compiled, count, seed_of, size_of
from bvphys.cli.showing import add_what_to_show, controller_cache, setup_from

NAME = "view"
HELP = "a live window (keys: space, right, +/-, up/down, t, r, q)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario .toml file or built-in name")
    add_vehicles(p, 20, "vehicles per panel", "vehicles")
    p.add_argument(
        "--size", default="800x700", help="WIDTHxHEIGHT in pixels (default: %(default)s)"
    )
    p.add_argument("--frames", type=int, help="quit after this many frames")
    add_what_to_show(p)


def main(args: argparse.Namespace) -> int:
    from bvphys.io.budget import check, run_cost
    from bvphys.io.scenario import load_scenario
    from bvphys.viz.viewer import view as live_view

    seed = seed_of(args)
    scenario = load_scenario(args.scenario)
    count("--vehicles", args.vehicles, MAX_VEHICLES)
    at_least("--frames", args.frames)
    size = size_of(args.size)
    compiled(args)
    st = setup_from(args, scenario, seed, controller_cache())
    b = args.vehicles * len(st.panels)
    check("this view", 0.0, run_cost(st.panels[0].controller, b, 1, 200)[1], args.allow_large)
    print(f"showing {st.describe()}")
    n = live_view(scenario, st, seed, args.vehicles, size, args.frames)
    print(f"closed after {n} frames")
    return 0

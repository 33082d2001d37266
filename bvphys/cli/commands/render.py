"""``bvphys render``: a rollout to a GIF, an MP4 or PNG frames."""

from __future__ import annotations

import argparse
from pathlib import Path

from bvphys.cli.args import (
    MAX_VEHICLES,
    add_trajectories,
    at_least,
    check_file_out,
    count,
    positive,
    seed_of,
    size_of,
)
from bvphys.cli.showing import add_what_to_show, setup_from

NAME = "render"
HELP = "render a rollout to a GIF, an MP4 or PNG frames"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario .toml file or built-in name")
    p.add_argument("--out", required=True, help="FILE.gif, FILE.mp4 or DIR/ (PNG frames)")
    add_trajectories(p, 20, "vehicles per panel", "vehicles")
    p.add_argument(
        "--fps", type=float, default=20.0, help="frames per second (default: %(default)s)"
    )
    p.add_argument(
        "--every",
        type=int,
        help="keep one simulation step in K as a frame (default: 1 / fps, at most 200 frames)",
    )
    p.add_argument(
        "--size", default="640x480", help="WIDTHxHEIGHT in pixels (default: %(default)s)"
    )
    add_what_to_show(p)


def main(args: argparse.Namespace) -> int:
    from bvphys.io.scenario import load_scenario
    from bvphys.viz.video import output_kind
    from bvphys.viz.viewer import render_to_file

    seed = seed_of(args)
    scenario = load_scenario(args.scenario)
    out = Path(args.out)
    output_kind(out)  # a known extension, or a directory for PNG frames
    count("--trajectories", args.vehicles, MAX_VEHICLES)
    positive("--fps", args.fps)
    at_least("--every", args.every)
    size = size_of(args.size)
    check_file_out("--out", None if str(args.out).endswith("/") else out)
    st = setup_from(args, scenario, seed, out.parent / ".bvphys-controllers")
    print(render_to_file(scenario, st, out, args.vehicles, args.fps, seed, size, args.every))
    return 0

"""``bvphys render``: a rollout to a GIF, an MP4 or PNG frames."""

from __future__ import annotations

import argparse
from pathlib import Path

from bvphys.cli.args import (
    MAX_VEHICLES,
    add_vehicles,
    at_least,
    check_file_out,
    compiled,
    count,
    positive,
    seed_of,
    size_of,
)
from bvphys.cli.showing import add_what_to_show, controller_cache, setup_from

NAME = "render"
HELP = "render a rollout to a GIF, an MP4 or PNG frames"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario .toml file or built-in name")
    p.add_argument("--out", required=True, help="FILE.gif, FILE.mp4 or DIR/ (PNG frames)")
    add_vehicles(p, 20, "vehicles per panel", "vehicles")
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
    from bvphys.io.budget import check, run_cost
    from bvphys.io.files import remove_stale
    from bvphys.io.rundir import digest, run_dir
    from bvphys.io.scenario import load_scenario
    from bvphys.model.params import steps_for
    from bvphys.viz.video import output_kind
    from bvphys.viz.viewer import MAX_FRAMES, render_to_file

    seed = seed_of(args)
    scenario = load_scenario(args.scenario)
    out = Path(args.out)
    output_kind(out)  # a known extension, or a directory for PNG frames
    count("--vehicles", args.vehicles, MAX_VEHICLES)
    positive("--fps", args.fps)
    at_least("--every", args.every)
    size = size_of(args.size)
    check_file_out("--out", None if str(args.out).endswith("/") else out)
    compiled(args)
    st = setup_from(args, scenario, seed, controller_cache())
    h = scenario.sim.h
    n_steps = steps_for(st.duration, h)
    step = args.every or max(1, round(1.0 / (args.fps * h)), -(-n_steps // MAX_FRAMES))
    frames = n_steps // step + 1
    b = args.vehicles * len(st.panels)
    vs, mem = run_cost(st.panels[0].controller, b, n_steps, n_steps + 1)
    mem += 3 * frames * size[0] * size[1] * 3  # the frames, a panel's and the encoder's copies
    check(f"this render ({frames} frames of {size[0]}x{size[1]})", vs, mem, args.allow_large)
    if output_kind(out) == "frames":  # a directory of PNG frames: a run directory
        owner = {"command": "render", "scenario": scenario.name, "seed": seed}
        with run_dir(out, owner | {"sha256": digest(vars(args) | {"out": None})}):
            said = render_to_file(
                scenario, st, out, args.vehicles, args.fps, seed, size, args.every
            )
    else:
        remove_stale(out)
        said = render_to_file(scenario, st, out, args.vehicles, args.fps, seed, size, args.every)
    print(said)
    return 0

"""``bvphys evaluate``: one controller's Table I / II figures, as JSON."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.cli.args import (
    add_out_file,
    add_start,
    add_vehicles,
    check_file_out,
    compiled,
    count,
    non_negative,
    parse_start,
    seed_of,
    sigma_range,
    threads,
)
from bvphys.errors import BvphysError
from bvphys.io.controllers import KINDS
from bvphys.model.controllers import WIRINGS
from bvphys.model.params import SUCCESS_THRESHOLD
from bvphys.sim.backends import backend_names

NAME = "evaluate"
HELP = "evaluate one controller (Table I / II figures), JSON"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--controller",
        metavar="KIND",
        help=f"{' | '.join(KINDS)} | an entry point's name | package.module:Class "
        "(default: the --weights file's type, else naive)",
    )
    p.add_argument("--weights", type=Path, help="controller JSON file (its type and parameters)")
    p.add_argument(
        "--wiring",
        choices=WIRINGS,
        help="ipsilateral (3a, the paper's) or contralateral (2b/3b); default: the controller's",
    )
    p.add_argument(
        "--sigma",
        type=float,
        nargs="+",
        action="append",
        required=True,
        help="noise intensity; repeat or give several",
    )
    add_start(p, "-2.8 0 0, Table I's")
    add_vehicles(p, 4000, "vehicles per sigma", "trajectories")
    p.add_argument("--duration", type=float, default=8.0, help="time units (default 8)")
    p.add_argument("--dt", dest="h", type=float, default=0.05, help="time step h (default 0.05)")
    p.add_argument(
        "--threshold",
        type=float,
        default=SUCCESS_THRESHOLD,
        help="success threshold on the true S at the end (default: %(default)s)",
    )
    p.add_argument(
        "--backend",
        choices=backend_names(),
        default="kinematic",
        help="simulator (default: %(default)s)",
    )
    p.add_argument("--scenario", help="take the world (stimulus, vehicle, noise form) from it")
    add_out_file(p, "the JSON")
    p.add_argument(
        "--threads",
        type=int,
        default=1,
        help="threads for the compiled kernels (2+: one draws the noise ahead; same numbers)",
    )


def main(args: argparse.Namespace) -> int:
    from bvphys.analysis.evaluate import STAY_WINDOW, TABLE1_START, evaluate
    from bvphys.cli.showing import chosen_controller
    from bvphys.io.budget import check, run_cost
    from bvphys.io.files import atomic_open, remove_stale, to_json_text
    from bvphys.io.scenario import load_scenario
    from bvphys.model import registry
    from bvphys.model.params import steps_for
    from bvphys.model.world import World
    from bvphys.sim.rollout import fit_body

    start = parse_start(args.start) if args.start is not None else TABLE1_START
    sigmas = [s for group in args.sigma for s in group]
    sigma_range("--sigma", sigmas)
    count("--vehicles", args.trajectories)
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise BvphysError(f"--duration must be > 0, got {args.duration}")
    if not (math.isfinite(args.h) and 0 < args.h <= args.duration):
        raise BvphysError(
            f"--dt must be > 0 and no longer than the run (--duration {args.duration:g}), "
            f"got {args.h}"
        )
    threads("--threads", args.threads)
    non_negative("--threshold", args.threshold)
    check_file_out("--out", args.out)
    world = load_scenario(args.scenario).world if args.scenario else World()
    controller = chosen_controller(args.controller, args.weights, args.wiring, world)
    world = fit_body(world, controller)  # the body it was made for, or a refusal
    n, steps = len(sigmas) * args.trajectories, steps_for(args.duration, args.h)
    kept = min(steps, steps_for(STAY_WINDOW, args.h)) + 2
    vs, mem = run_cost(controller, n, steps, kept)
    check(f"this evaluation ({n:,} vehicles x {steps:,} steps)", vs, mem, args.allow_large)
    compiled(args)
    rng = np.random.default_rng(np.random.SeedSequence(seed_of(args)))
    rows = evaluate(
        world,
        controller,
        sigmas,
        start=start,
        trajectories=args.trajectories,
        duration=args.duration,
        h=args.h,
        rng=rng,
        backend=args.backend,
        threshold=args.threshold,
        threads=args.threads,
    )
    doc: dict[str, Any] = {
        "controller": registry.to_json(controller),
        "backend": args.backend,
        "start": list(start),
        "duration": args.duration,
        "h": args.h,
        "trajectories": args.trajectories,
        "seed": seed_of(args),
        "results": rows,
    }
    text = to_json_text(doc)
    if args.out:
        remove_stale(args.out)
        with atomic_open(args.out) as fh:
            fh.write(text)
    sys.stdout.write(text)
    return 0

"""``bvphys run`` (a scenario, beside the paper) and ``bvphys evaluate`` (one controller)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.cli.args import check_file_out, non_negative, parse_start, seed_of
from bvphys.errors import BvphysError


def run(args: argparse.Namespace) -> int:
    from bvphys.experiments import check_inputs, run_experiment
    from bvphys.io.files import check_writable_dir
    from bvphys.io.scenario import load_scenario

    seed = seed_of(args)
    scenario = load_scenario(args.scenario)
    check_inputs(scenario)
    out = check_writable_dir(args.out or Path("results") / scenario.name)
    result = run_experiment(scenario, seed, out)
    result.write(out, seed)
    for table in result.tables:
        print(table.format())
        print()
    for claim in result.claims:
        print(f"[{claim['verdict']}] {claim['claim']} — {claim['evidence']}")
    print(f"results written to {out}/results.json and results.csv")
    return 0


def evaluate(args: argparse.Namespace) -> int:
    from bvphys.analysis.evaluate import evaluate
    from bvphys.io.controllers import build_controller
    from bvphys.io.files import atomic_open, to_json_text
    from bvphys.io.scenario import load_scenario
    from bvphys.model.controllers import LinearController, RBFController
    from bvphys.model.world import World

    start = parse_start(args.start)
    sigmas = [s for group in args.sigma for s in group]
    if any(s < 0 for s in sigmas):
        raise BvphysError(f"--sigma must be >= 0 (noise intensity), got {min(sigmas)}")
    if args.trajectories < 1:
        raise BvphysError(f"--trajectories must be >= 1, got {args.trajectories}")
    if not args.duration > 0:
        raise BvphysError(f"--duration must be > 0, got {args.duration}")
    if not args.h > 0:
        raise BvphysError(f"--h must be > 0, got {args.h}")
    if args.threads < 1:
        raise BvphysError(f"--threads must be >= 1, got {args.threads}")
    if args.controller == "rbf" and args.weights is None:
        raise BvphysError("--controller rbf needs --weights FILE.json")
    non_negative("--threshold", args.threshold)
    check_file_out("--json", args.json)
    world = load_scenario(args.scenario).world if args.scenario else World()
    controller: LinearController | RBFController = build_controller(
        args.controller, file=args.weights
    )
    rng = np.random.default_rng(np.random.SeedSequence(seed_of(args)))
    rows = evaluate(
        world,
        controller,
        sigmas,
        start,
        args.trajectories,
        args.duration,
        args.h,
        rng,
        backend=args.backend,
        threshold=args.threshold,
        threads=args.threads,
    )
    doc: dict[str, Any] = {
        "controller": controller.to_json(),
        "backend": args.backend,
        "start": list(start),
        "duration": args.duration,
        "h": args.h,
        "trajectories": args.trajectories,
        "seed": args.seed,
        "results": rows,
    }
    text = to_json_text(doc)
    if args.json:
        with atomic_open(args.json) as fh:
            fh.write(text)
    sys.stdout.write(text)
    return 0

"""``bvphys render``, ``view`` and ``bench``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from bvphys.cli.args import at_least, check_file_out, positive, seed_of, size_of

if TYPE_CHECKING:
    from bvphys.io.scenario import Scenario
    from bvphys.viz.viewer import Setup


def setup_from(scenario: Scenario, seed: int, cache: Path) -> Setup:
    """What ``render`` and ``view`` show: the scenario's first controller (trained into
    ``cache`` if it must be), its start, sigma (the first experiment sigma if it lists
    any, else ``[noise] sigma``), first duration and backend."""
    from bvphys.experiments.common import RunContext, get_controller
    from bvphys.viz.viewer import Setup

    ex = scenario.experiment
    name = ex.controllers[0] if ex.controllers else "naive"
    ctrl = get_controller(scenario, name, RunContext(seed, cache))
    sigma = ex.sigmas[0] if "sigmas" in scenario.raw.get("experiment", {}) else None
    return Setup(
        ctrl,
        ex.start,
        scenario.world.noise.sigma if sigma is None else sigma,
        ex.durations[0],
        scenario.sim.backend,
    )


def render(args: argparse.Namespace) -> int:
    from bvphys.io.scenario import load_scenario
    from bvphys.viz.video import output_kind
    from bvphys.viz.viewer import render_to_file

    seed = seed_of(args)
    scenario = load_scenario(args.scenario)
    out = Path(args.out)
    output_kind(out)  # a known extension, or a directory for PNG frames
    at_least("--vehicles", args.vehicles)
    positive("--fps", args.fps)
    size = size_of(args.size)
    check_file_out("--out", None if str(args.out).endswith("/") else out)
    st = setup_from(scenario, seed, out.parent / ".bvphys-controllers")
    print(render_to_file(scenario, st, out, args.vehicles, args.fps, seed, size))
    return 0


def view(args: argparse.Namespace) -> int:
    from bvphys.io.scenario import load_scenario
    from bvphys.viz.viewer import view

    seed = seed_of(args)
    scenario = load_scenario(args.scenario)
    at_least("--vehicles", args.vehicles)
    at_least("--frames", args.frames)
    size = size_of(args.size)
    st = setup_from(scenario, seed, Path(".bvphys-controllers"))
    n = view(scenario, st, seed, args.vehicles, size, args.frames)
    print(f"closed after {n} frames")
    return 0


def bench(args: argparse.Namespace) -> int:
    from bvphys.experiments.speed import table

    seed_of(args)
    for b in args.batch:
        at_least("--batch", b)
    at_least("--threads", args.threads)
    for line in table(tuple(args.batch), args.threads):
        print(line, flush=True)
    return 0

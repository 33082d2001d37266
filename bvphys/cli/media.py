"""``bvphys render``, ``view`` and ``bench``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from bvphys.cli.args import size_of
from bvphys.errors import BvphysError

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
    from bvphys.viz.viewer import render_to_file

    scenario = load_scenario(args.scenario)
    out = Path(args.out)
    st = setup_from(scenario, args.seed, out.parent / ".bvphys-controllers")
    msg = render_to_file(scenario, st, out, args.vehicles, args.fps, args.seed, size_of(args.size))
    print(msg)
    return 0


def view(args: argparse.Namespace) -> int:
    from bvphys.io.scenario import load_scenario
    from bvphys.viz.viewer import view

    scenario = load_scenario(args.scenario)
    st = setup_from(scenario, args.seed, Path(".bvphys-controllers"))
    n = view(scenario, st, args.seed, args.vehicles, size_of(args.size), args.frames)
    print(f"closed after {n} frames")
    return 0


def bench(args: argparse.Namespace) -> int:
    from bvphys.experiments.speed import table

    if any(b < 1 for b in args.batch):
        raise BvphysError("--batch sizes must be >= 1")
    for line in table(tuple(args.batch), args.threads):
        print(line, flush=True)
    return 0

"""``bvphys render``, ``view`` and ``bench``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from bvphys.cli.args import (
    at_least,
    check_file_out,
    non_negative,
    parse_start,
    positive,
    seed_of,
    size_of,
)
from bvphys.errors import BvphysError

if TYPE_CHECKING:
    from bvphys.io.scenario import Scenario
    from bvphys.model.controllers import Controller
    from bvphys.viz.viewer import Setup


def setup_from(args: argparse.Namespace, scenario: Scenario, seed: int, cache: Path) -> Setup:
    """What ``render`` and ``view`` show, from their options over the scenario's defaults:
    the controller(s) (``--compare A,B``, else ``--controller``, else the scenario's first
    one), sigma (``--sigma``, else the scenario's ``[noise] sigma`` when it sets one, else
    its first experiment sigma), ``--start``, ``--duration``, ``--backend``. Names are
    naive | line | rbf (with ``--weights``) or a scenario controller (trained into
    ``cache`` if it must be). Every input is checked before anything is trained."""
    from bvphys.experiments.common import RunContext, get_controller
    from bvphys.io.controllers import build_controller
    from bvphys.viz.viewer import Panel, Setup

    ex = scenario.experiment
    if args.compare is not None:
        names = [n.strip() for n in args.compare.split(",")]
        if len(names) != 2 or not all(names):
            raise BvphysError(f"--compare takes two controllers A,B, got {args.compare!r}")
    else:
        names = [args.controller or (ex.controllers[0] if ex.controllers else "naive")]
    choices = ("naive", "line", "rbf", *scenario.controllers)
    for name in names:
        if name not in choices:
            raise BvphysError(f"unknown controller {name!r}; choose from {', '.join(choices)}")
        if name == "rbf" and args.weights is None:
            raise BvphysError("controller rbf needs --weights FILE.json")
    if args.sigma is not None:
        non_negative("--sigma", args.sigma)
    positive("--duration", args.duration)
    start = parse_start(args.start) if args.start is not None else ex.start
    if args.sigma is not None:
        sigma = args.sigma
    elif "sigma" in scenario.raw.get("noise", {}) or not ex.sigmas:
        sigma = scenario.world.noise.sigma
    else:
        sigma = ex.sigmas[0]
    ctx = RunContext(seed, cache)
    panels = []
    for name in names:
        ctrl: Controller
        if name in ("naive", "line", "rbf"):
            ctrl = build_controller(name, file=args.weights if name != "naive" else None)
            label = name if name != "rbf" else f"rbf ({Path(args.weights).name})"
        else:
            ctrl, label = get_controller(scenario, name, ctx), name
        panels.append(Panel(label, ctrl))
    return Setup(
        panels,
        start,
        sigma,
        args.duration or ex.durations[0],
        args.backend or scenario.sim.backend,
        ex.threshold,
        not args.no_trails,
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
    at_least("--every", args.every)
    size = size_of(args.size)
    check_file_out("--out", None if str(args.out).endswith("/") else out)
    st = setup_from(args, scenario, seed, out.parent / ".bvphys-controllers")
    print(render_to_file(scenario, st, out, args.vehicles, args.fps, seed, size, args.every))
    return 0


def view(args: argparse.Namespace) -> int:
    from bvphys.io.scenario import load_scenario
    from bvphys.viz.viewer import view

    seed = seed_of(args)
    scenario = load_scenario(args.scenario)
    at_least("--vehicles", args.vehicles)
    at_least("--frames", args.frames)
    size = size_of(args.size)
    st = setup_from(args, scenario, seed, Path(".bvphys-controllers"))
    print(f"showing {st.describe()}")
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

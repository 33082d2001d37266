"""What ``render`` and ``view`` show: their shared options and the `Setup` built
from them over a scenario's defaults."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from bvphys.cli.args import add_start, parse_start, positive, sigma_range
from bvphys.errors import BvphysError
from bvphys.model.controllers import WIRINGS
from bvphys.model.protocol import wiring
from bvphys.sim.backends import backend_names

#: Most panels render and view put side by side (controllers x sigmas).
MAX_PANELS = 4

if TYPE_CHECKING:
    from bvphys.io.scenario import Scenario
    from bvphys.model.protocol import Controller
    from bvphys.model.world import World
    from bvphys.viz.viewer import Setup


def controller_cache() -> Path:
    """Where ``render`` and ``view`` keep the controllers they must train (a scenario's
    ``train = ...``): the user's cache directory (``platformdirs``; ``BVPHYS_CACHE``
    overrides it), never the working directory or beside an output file."""
    import os

    from platformdirs import user_cache_dir

    return Path(os.environ.get("BVPHYS_CACHE") or user_cache_dir("bvphys")) / "controllers"


def chosen_controller(
    name: str | None, weights: Path | None, wiring: str | None, world: World
) -> Controller:
    """The controller ``--controller`` / ``--weights`` / ``--wiring`` name: the kind (a
    registry name or a ``package.module:Class`` path; default the file's type, else
    naive), from the file where one is given (it must hold that kind)."""
    from bvphys.io.controllers import build_controller, load_controller
    from bvphys.model import registry

    if name == "line" and weights is None:  # its a and s0 have no option of their own
        raise BvphysError("a line controller needs a weights file (--weights FILE.json)")
    if name is None and weights is not None:
        ctrl = load_controller(weights, world)
        if wiring is not None:
            return build_controller(
                registry.name_of(ctrl), file=weights, wiring=wiring, world=world
            )
        return ctrl
    return build_controller(name or "naive", file=weights, wiring=wiring, world=world)


def add_what_to_show(p: argparse.ArgumentParser) -> None:
    """The choice of what ``render`` and ``view`` simulate (as ``evaluate`` has it)."""
    p.add_argument(
        "--controller",
        help="a kind (naive | line | rbf | steer | bayes | package.module:Class) or a "
        "controller of the scenario (default: its first)",
    )
    p.add_argument("--weights", type=Path, help="controller JSON file (its type and parameters)")
    p.add_argument(
        "--wiring",
        choices=WIRINGS,
        help="ipsilateral (3a) or contralateral (2b/3b) for naive | line | rbf",
    )
    p.add_argument(
        "--compare",
        metavar="A,B[,C,D]",
        help=f"2 to {MAX_PANELS} controllers side by side, same noise (kinds or the "
        "scenario's; KIND=FILE gives a kind its own weights file, e.g. "
        "trend,recurrent=student.json,bayes)",
    )
    p.add_argument(
        "--sigma",
        type=float,
        nargs="+",
        help="noise intensities, a panel each (default: the scenario's)",
    )
    p.add_argument("--backend", choices=backend_names(), help="default: the scenario's")
    add_start(p, "the scenario's")
    p.add_argument("--duration", type=float, help="time units (default: the scenario's)")
    p.add_argument("--no-trails", action="store_true", help="do not draw trails")


def compared(text: str) -> tuple[list[str], list[Path | None]]:
    """``--compare``'s names and their own weights files (``KIND=FILE``; None where
    the item gives none): 2 to `MAX_PANELS` items, none empty."""
    items = [n.strip() for n in text.split(",")]
    if not 2 <= len(items) <= MAX_PANELS or not all(items):
        raise BvphysError(f"--compare takes 2 to {MAX_PANELS} controllers A,B[,C,D], got {text!r}")
    names: list[str] = []
    files: list[Path | None] = []
    for item in items:
        name, eq, file = (part.strip() for part in item.partition("="))
        if not name or (eq and not file):
            raise BvphysError(f"--compare's {item!r} must be KIND or KIND=FILE")
        names.append(name)
        files.append(Path(file) if eq else None)
    return names, files


def setup_from(args: argparse.Namespace, scenario: Scenario, seed: int, cache: Path) -> Setup:
    """What ``render`` and ``view`` show, from their options over the scenario's defaults:
    the controller(s) (``--compare A,B``, else ``--controller``, else the scenario's first
    one), sigma (``--sigma``, else the scenario's ``[noise] sigma`` when it sets one, else
    its first experiment sigma), ``--start``, ``--duration``, ``--backend``. Names are
    a scenario controller (trained into ``cache`` if it must be) or a kind of
    `bvphys.model.registry` (with ``--weights`` where it needs parameters). Every
    input is checked before anything is trained."""
    from bvphys.experiments.common import RunContext, get_controller
    from bvphys.model import registry
    from bvphys.viz.viewer import Panel, Setup

    ex = scenario.experiment
    if args.compare is not None and args.controller is not None:
        raise BvphysError("give --controller C or --compare A,B, not both")
    files: list[Path | None]
    if args.compare is not None:
        names, files = compared(args.compare)
    else:
        names = [args.controller or (ex.controllers[0] if ex.controllers else "naive")]
        files = [None]
    for i, name in enumerate(names):
        if name not in scenario.controllers:
            kind = registry.kind(name)  # a known kind or a class path, else refused
            if files[i] is None and (kind.needs_file or name == "line"):
                files[i] = args.weights
            if kind.needs_file and files[i] is None:
                raise BvphysError(f"controller {name} needs --weights FILE.json (or {name}=FILE)")
        elif files[i] is not None:
            raise BvphysError(f"{name} is the scenario's controller: it takes no file")
    if args.sigma is not None:
        sigma_range("--sigma", args.sigma)
    positive("--duration", args.duration)
    start = parse_start(args.start) if args.start is not None else ex.start
    sigmas = list(args.sigma) if args.sigma is not None else []
    if len(sigmas) * len(names) > MAX_PANELS:
        raise BvphysError(
            f"at most {MAX_PANELS} panels side by side: {len(names)} controller(s) x "
            f"{len(sigmas)} sigmas is more"
        )
    if sigmas:
        sigma = sigmas[0]
    elif "sigma" in scenario.raw.get("noise", {}) or not ex.sigmas:
        sigma = scenario.world.noise.sigma
    else:
        sigma = ex.sigmas[0]
    ctx = RunContext(seed, cache)
    panels = []
    for name, file in zip(names, files, strict=True):
        ctrl: Controller
        if name in scenario.controllers:
            ctrl, label = get_controller(scenario, name, ctx), name
        else:
            ctrl = chosen_controller(name, file, args.wiring, scenario.world)
            label = f"{name} ({Path(file).name})" if file is not None else name
            if wiring(ctrl) != "ipsilateral":
                label += f", {wiring(ctrl)}"
        if len(sigmas) > 1:  # one panel per sigma, each labelled with it
            panels += [Panel(f"{label}, sigma {s:g}", ctrl, s) for s in sigmas]
        else:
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

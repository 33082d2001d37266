"""The ``bvphys`` command line.

Every user error is one line on stderr (``bvphys: error: ...``) and exit code 2, with
nothing written; results are written atomically.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from bvphys.errors import BvphysError

DEFAULT_SCENARIO = "default"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise BvphysError(f"{message} (see '{self.prog} --help')")


def parse_start(text: str) -> tuple[float, float, float]:
    """``"X,Y,THETA"`` -> three floats."""
    parts = text.split(",")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(np.isfinite(vals)):
        raise BvphysError(f"--start must be X,Y,THETA (three numbers), got {text!r}")
    return vals[0], vals[1], vals[2]


def _seed(args: argparse.Namespace) -> int:
    if args.seed < 0:
        raise BvphysError(f"--seed must be >= 0, got {args.seed}")
    return int(args.seed)


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--seed", type=int, default=0, help="root seed (default 0)")
    p.add_argument("--quiet", action="store_true", help="no progress bars or status lines")


def cmd_run(args: argparse.Namespace) -> int:
    from bvphys.experiments import run_experiment
    from bvphys.fileio import check_writable_dir
    from bvphys.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    seed = _seed(args)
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


def cmd_evaluate(args: argparse.Namespace) -> int:
    from bvphys.controllers import LinearController, RBFController, make_controller
    from bvphys.evaluate import evaluate
    from bvphys.fileio import atomic_open, to_json_text
    from bvphys.scenario import load_scenario
    from bvphys.simulate import World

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
    world = load_scenario(args.scenario).world if args.scenario else World()
    controller: LinearController | RBFController = make_controller(args.controller, args.weights)
    rng = np.random.default_rng(np.random.SeedSequence(_seed(args)))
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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="bvphys",
        description="Simulate, train and analyse stochastic Braitenberg vehicles 3a "
        "(Gillespie et al. 2019). See README.md.",
    )
    from bvphys import __version__

    parser.add_argument("--version", action="version", version=f"bvphys {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    p = sub.add_parser("run", help="run a scenario and compare with the paper")
    p.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        help="scenario .toml file or built-in name (default: the built-in default)",
    )
    p.add_argument("--out", type=Path, help="output directory (default results/NAME)")
    _common(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("evaluate", help="evaluate one controller (Table I / II figures), JSON")
    p.add_argument("--controller", choices=["naive", "rbf", "line"], default="naive")
    p.add_argument("--weights", type=Path, help="controller JSON file (rbf or line)")
    p.add_argument(
        "--sigma",
        type=float,
        nargs="+",
        action="append",
        required=True,
        help="noise intensity; repeat or give several",
    )
    p.add_argument(
        "--start",
        default="-2.8,0,0",
        help="start pose X,Y,THETA (default -2.8,0,0); write --start=-2.8,1.2,0 when X is negative",
    )
    p.add_argument("--trajectories", type=int, default=4000)
    p.add_argument("--duration", type=float, default=8.0, help="time units (default 8)")
    p.add_argument("--h", type=float, default=0.05, help="time step (default 0.05)")
    p.add_argument("--threshold", type=float, default=3.3, help="success threshold on S")
    p.add_argument("--backend", choices=["kinematic", "sde", "physics"], default="kinematic")
    p.add_argument("--scenario", help="take the world (stimulus, vehicle, noise form) from it")
    p.add_argument("--json", type=Path, help="also write the JSON here (atomically)")
    p.add_argument(
        "--threads",
        type=int,
        default=1,
        help="threads for the compiled kernels (2+: one draws the noise ahead; same numbers)",
    )
    _common(p)
    p.set_defaults(func=cmd_evaluate)

    from bvphys import commands

    commands.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: returns the exit code (0 ok, 2 bad input)."""
    from bvphys import progress

    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        progress.set_quiet(getattr(args, "quiet", False))
        return int(args.func(args))
    except BvphysError as exc:
        print(f"bvphys: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bvphys: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

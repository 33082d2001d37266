"""The ``bvphys`` argument parser: every command, its options and its handler."""

from __future__ import annotations

import argparse
from pathlib import Path

from bvphys.cli import learning, media, run
from bvphys.cli.args import DEFAULT_SCENARIO, Parser, add_common
from bvphys.io.training import OPTIMIZERS, PARAMETRISATIONS
from bvphys.model.params import SUCCESS_THRESHOLD
from bvphys.sim.backends import backend_names


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="bvphys",
        description="Simulate, train and analyse stochastic Braitenberg vehicles 3a "
        "(Gillespie et al. 2019). See README.md.",
    )
    from bvphys import __version__

    parser.add_argument("--version", action="version", version=f"bvphys {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=Parser)

    p = sub.add_parser("run", help="run a scenario and compare with the paper")
    p.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        help="scenario .toml file or built-in name (default: the built-in default)",
    )
    p.add_argument("--out", type=Path, help="output directory (default results/NAME)")
    add_common(p)
    p.set_defaults(func=run.run)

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
    p.add_argument(
        "--threshold", type=float, default=SUCCESS_THRESHOLD, help="success threshold on S"
    )
    p.add_argument("--backend", choices=backend_names(), default="kinematic")
    p.add_argument("--scenario", help="take the world (stimulus, vehicle, noise form) from it")
    p.add_argument("--json", type=Path, help="also write the JSON here (atomically)")
    p.add_argument(
        "--threads",
        type=int,
        default=1,
        help="threads for the compiled kernels (2+: one draws the noise ahead; same numbers)",
    )
    add_common(p)
    p.set_defaults(func=run.evaluate)

    p = sub.add_parser("train", help="train an RBF controller (SPSA + Adam, or CMA-ES)")
    p.add_argument("scenario", help="training scenario (e.g. train/sigma_0.08)")
    p.add_argument("--preset", help="paper | best | quick (default: the scenario's)")
    p.add_argument("--iterations", type=int)
    p.add_argument("--episodes", type=int)
    p.add_argument("--backend", choices=backend_names())
    p.add_argument("--optimizer", choices=OPTIMIZERS, help="spsa | cmaes (default: the scenario's)")
    p.add_argument(
        "--parametrisation",
        choices=PARAMETRISATIONS,
        help="rbf (the weights) | monotone (decreasing weights); default: the scenario's",
    )
    p.add_argument("--out", type=Path, help="run directory (default results/train/NAME)")
    p.add_argument("--resume", type=Path, metavar="DIR", help="continue the run in DIR")
    add_common(p)
    p.set_defaults(func=learning.train)

    p = sub.add_parser("sweep", help="training runs over sigma x seed (Fig. 2)")
    p.add_argument("scenario", help="sweep scenario (e.g. paper/fig2)")
    p.add_argument("--scheduler", help="Dask scheduler address (default: local processes)")
    p.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    p.add_argument("--out", type=Path)
    p.add_argument("--preset")
    p.add_argument("--runs", type=int, help="runs per sigma (default: the scenario's)")
    p.add_argument("--sigma", type=float, nargs="+", help="sigmas (default: the scenario's)")
    p.add_argument("--iterations", type=int)
    p.add_argument("--episodes", type=int)
    add_common(p)
    p.set_defaults(func=learning.sweep)

    p = sub.add_parser("reproduce", help="every table and figure of the paper, and a report")
    p.add_argument("--quick", action="store_true", help="the reduced version (< 2 minutes)")
    p.add_argument("--out", type=Path, help="output directory (default results/reproduce)")
    p.add_argument("--scheduler", help="Dask scheduler address for the training sweeps")
    p.add_argument("--workers", type=int, help="local worker processes for the sweeps")
    add_common(p)
    p.set_defaults(func=learning.reproduce)

    p = sub.add_parser("render", help="render a rollout to a GIF, an MP4 or PNG frames")
    p.add_argument("scenario")
    p.add_argument("--out", required=True, help="FILE.gif, FILE.mp4 or DIR/ (PNG frames)")
    p.add_argument("--vehicles", type=int, default=20)
    p.add_argument("--fps", type=float, default=20.0)
    p.add_argument(
        "--every",
        type=int,
        help="keep one simulation step in K as a frame (default: 1 / fps, at most 200 frames)",
    )
    p.add_argument("--size", default="640x480", help="WIDTHxHEIGHT in pixels")
    _what_to_show(p)
    add_common(p)
    p.set_defaults(func=media.render)

    p = sub.add_parser("view", help="a live window (keys: space, right, +/-, up/down, t, r, q)")
    p.add_argument("scenario")
    p.add_argument("--vehicles", type=int, default=20)
    p.add_argument("--size", default="800x700")
    p.add_argument("--frames", type=int, help="quit after this many frames")
    _what_to_show(p)
    add_common(p)
    p.set_defaults(func=media.view)

    p = sub.add_parser("bench", help="vehicle-steps per second of the backends vs the ceiling")
    p.add_argument("--batch", type=int, nargs="+", default=[10_000], help="batch sizes B")
    p.add_argument("--threads", type=int, default=2, help="threads for the threaded column")
    add_common(p)
    p.set_defaults(func=media.bench)

    p = sub.add_parser("baseline", help="grid search of the best line F = a (4 - s)")
    p.add_argument("--sigma", type=float, default=0.1)
    p.add_argument("--a", type=float, nargs="+", help="grid of a (default 0.1 ... 1.0)")
    p.add_argument("--duration", type=float, nargs="+", default=[8.0, 20.0])
    p.add_argument("--trajectories", type=int, default=4000)
    p.add_argument("--trials", type=int, default=2000)
    p.add_argument("--json", type=Path)
    add_common(p)
    p.set_defaults(func=learning.baseline)
    return parser


def _what_to_show(p: argparse.ArgumentParser) -> None:
    """The choice of what ``render`` and ``view`` simulate (as ``evaluate`` has it)."""
    p.add_argument(
        "--controller",
        help="naive | line | rbf | a controller of the scenario (default: its first)",
    )
    p.add_argument("--weights", type=Path, help="controller JSON file (rbf or line)")
    p.add_argument("--compare", metavar="A,B", help="two controllers side by side, same noise")
    p.add_argument("--sigma", type=float, help="noise intensity (default: the scenario's)")
    p.add_argument("--backend", choices=backend_names(), help="default: the scenario's")
    p.add_argument("--start", help="start pose X,Y,THETA (write --start=-2.8,1.2,0)")
    p.add_argument("--duration", type=float, help="time units (default: the scenario's)")
    p.add_argument("--no-trails", action="store_true", help="do not draw trails")

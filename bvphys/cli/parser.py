"""The ``bvphys`` argument parser, assembled from the command modules' registry
(`bvphys.cli.commands.COMMANDS`): each command adds its own options; ``--seed``
and ``--quiet`` are on every one."""

from __future__ import annotations

import argparse

from bvphys.cli.args import Parser, add_common, plain
from bvphys.cli.commands import COMMANDS


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="bvphys",
        description="Simulate, train and analyse stochastic Braitenberg vehicles 3a "
        "(Gillespie et al. 2019). The manual: the docs site (docs/ in the source).",
    )
    from bvphys import __version__

    parser.add_argument("--version", action="version", version=f"bvphys {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=Parser)
    for cmd in COMMANDS:
        p = sub.add_parser(cmd.NAME, help=cmd.HELP, description=plain(cmd.__doc__))
        cmd.add_arguments(p)
        add_common(p)
        p.set_defaults(func=cmd.main)
    return parser

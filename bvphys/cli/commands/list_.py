"""``bvphys list``: the built-in scenarios and controllers, one line each."""

from __future__ import annotations

import argparse

NAME = "list"
HELP = "the built-in scenarios and controllers, one line each"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "what",
        nargs="?",
        choices=("all", "scenarios", "controllers"),
        default="all",
        help="what to list (default: %(default)s)",
    )


def main(args: argparse.Namespace) -> int:
    from bvphys.io.scenario import builtin_dir, builtin_names, load_scenario
    from bvphys.model.registry import kinds

    if args.what in ("all", "scenarios"):
        print(f"scenarios (built in, {builtin_dir()}):")
        names = builtin_names()
        width = max(len(n) for n in names)
        for name in names:
            sc = load_scenario(name)
            print(f"  {name:<{width}}  {sc.experiment.kind:<9}  {sc.description}")
    if args.what in ("all", "controllers"):
        print(
            "controllers (--controller; or package.module:Class; a scenario's [controllers] "
            "add their own):"
        )
        known = kinds()
        width = max(len(k) for k in known)
        for kind, k in known.items():
            print(f"  {kind:<{width}}  {k.help}")
    return 0

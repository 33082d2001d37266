"""One module per command (as pip and ruff lay theirs out): each has ``NAME``, ``HELP``,
``add_arguments(parser)`` (its options, each with its help and default) and
``main(args) -> exit code``; `COMMANDS` is the registry the parser assembles
(`bvphys.cli.parser.build_parser`), in the order ``bvphys --help`` lists them."""

from bvphys.cli.commands import (
    baseline,
    bench,
    evaluate,
    imitate,
    list_,
    render,
    reproduce,
    run,
    sweep,
    train,
    view,
)

COMMANDS = (run, evaluate, train, imitate, sweep, reproduce, render, view, bench, baseline, list_)

__all__ = ["COMMANDS"]

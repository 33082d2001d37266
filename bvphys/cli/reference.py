"""The command-line reference, generated from the parser itself.

`cli_reference` writes one Markdown page from `bvphys.cli.parser.build_parser`:
every command, its usage line, its description and every option with its arguments,
default and help, so the page cannot drift from what ``bvphys`` accepts. The docs
build writes the page (``docs/gen_pages.py``); a test checks that every option is on it.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator

from bvphys.cli.parser import build_parser


def _commands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _flags(action: argparse.Action) -> str:
    if not action.option_strings:
        return f"`{action.metavar or action.dest}`"
    metavar = action.metavar
    if action.nargs == 0:
        args = ""
    elif isinstance(metavar, tuple):
        args = " " + " ".join(metavar)
    else:
        name = metavar or (
            action.dest.upper()
            if not action.choices
            else "{" + ",".join(map(str, action.choices)) + "}"
        )
        args = f" {name} [{name} ...]" if action.nargs == "+" else f" {name}"
    return ", ".join(f"`{opt}{args}`" for opt in action.option_strings)


def _rows(parser: argparse.ArgumentParser) -> Iterator[str]:
    formatter = parser._get_formatter()
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction) or action.help == argparse.SUPPRESS:
            continue
        text = formatter._expand_help(action) if action.help else ""
        if action.required:
            text += " (required)"
        cell = " ".join(text.split()).replace("|", "\\|")
        flags = _flags(action).replace("|", "\\|")
        yield f"| {flags} | {cell} |"


def cli_reference() -> str:
    """The CLI reference page (Markdown)."""
    parser = build_parser()
    out = [
        "# Command line: every command and option",
        "",
        "Generated from `bvphys`'s own parser when the docs are built, so it lists "
        "exactly what the command line accepts. Every command also takes `-h` / `--help`. "
        "Bad input is refused with one line `bvphys: error: ...` and exit code 2, before "
        "anything is created; exit code 1 is the environment (disk, memory, a worker lost); "
        "130 an interrupt.",
        "",
        "| command | what it does |",
        "|---|---|",
    ]
    commands = _commands(parser)
    helps = {
        a.dest: a.help
        for a in parser._actions
        if isinstance(a, argparse._SubParsersAction)
        for a in a._choices_actions
    }
    for name in commands:
        out.append(f"| [`bvphys {name}`](#bvphys-{name}) | {helps.get(name, '')} |")
    for name, sub in commands.items():
        usage = " ".join(sub.format_usage().split())
        out += ["", f"## bvphys {name}", "", "```text", usage, "```", ""]
        out += [" ".join((sub.description or "").split()), ""]
        out += ["| option | meaning |", "|---|---|", *_rows(sub)]
    return "\n".join(out) + "\n"


def option_strings() -> dict[str, list[str]]:
    """Command -> every option string its parser accepts (for the page's test)."""
    return {
        name: [s for a in sub._actions for s in a.option_strings]
        for name, sub in _commands(build_parser()).items()
    }

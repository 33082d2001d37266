"""The generated reference pages: the command line from the parser itself, and the
public API from the package's exports (`api_reference`).

`cli_reference` writes one Markdown page from `bvphys.cli.parser.build_parser`:
every command, its usage line, its description and every option with its arguments,
default and help, so the page cannot drift from what ``bvphys`` accepts. The docs
build writes the page (``docs/gen_pages.py``); a test checks that every option is on it.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from pathlib import Path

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


def documented_modules(reference_dir: Path) -> dict[str, str]:
    """Module -> the page of ``reference_dir`` that renders it (``::: module`` lines)."""
    out: dict[str, str] = {}
    for page in sorted(reference_dir.glob("*.md")):
        for line in page.read_text().splitlines():
            if line.startswith("::: "):
                out.setdefault(line[4:].strip(), page.name)
    return out


def api_reference(pages: dict[str, str]) -> str:
    """The index of the public API (Markdown for mkdocstrings): every name of
    ``bvphys.__all__`` with the module that defines it and a link to its entry; a name
    whose module no page of ``pages`` (`documented_modules`) renders is rendered here."""
    import bvphys

    exports = dict(bvphys._EXPORTS) | {"BvphysError": "bvphys.errors"}
    names = sorted(set(bvphys.__all__) - {"__version__"}, key=str.lower)
    out = [
        "# Every export",
        "",
        "Every name `bvphys` exports (`from bvphys import NAME`), with the module that "
        "defines it; generated when the docs are built, so none is left out.",
        "",
        "| name | defined in |",
        "|---|---|",
    ]
    here = []
    for name in names:
        module = exports[name]
        target = f"{module}.{name}"
        page = pages.get(module)
        if page is None:
            here.append(target)
        link = f"{page}#{target}" if page else f"#{target}"
        out.append(f"| [`{name}`]({link}) | `{module}` |")
    if here:
        out += ["", "## Documented here", ""]
        out += [f"::: {t}\n    options:\n      show_root_heading: true\n" for t in here]
    return "\n".join(out) + "\n"

"""The scenario-file reference, generated from the dataclasses a scenario loads into.

`scenario_reference` writes one Markdown page: every table of a scenario file and
every key in it, with its type, its default and the bounds the loader enforces. The
bounds are found by asking the loader (a key set to -1, 0 and 1e300 is accepted or
refused, and the refusal's message says the limit), so the page cannot drift from the
checks; the meanings are the classes' own docstrings. The docs build writes the page
(``docs/gen_pages.py``); a test checks that every key a scenario accepts is on it.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import typing
from collections.abc import Iterator
from typing import Any

from bvphys.errors import BvphysError
from bvphys.io.beyond import BeyondParams
from bvphys.io.ladder import LadderParams
from bvphys.io.mapping import from_mapping
from bvphys.io.scenario import (
    TOP_KEYS,
    ArenaSection,
    ControllerSpec,
    ExperimentParams,
    FrontierParams,
    SimParams,
    StimulusSection,
)
from bvphys.io.swarm import SwarmStudyParams
from bvphys.io.training import CmaesSettings, SpsaSettings, TrainParams
from bvphys.model.obstacles import OBSTACLE_TYPES
from bvphys.model.params import NoiseParams, PhysicsParams, VehicleParams
from bvphys.model.stimulus import Source

#: Every table of a scenario file and the class it loads into, in the page's order.
TABLES: tuple[tuple[str, type[Any]], ...] = (
    ("stimulus", StimulusSection),
    ("stimulus.sources", Source),
    ("vehicle", VehicleParams),
    ("noise", NoiseParams),
    ("sim", SimParams),
    ("physics", PhysicsParams),
    ("arena", ArenaSection),
    *((f"obstacles (type = {k!r})", cls) for k, cls in OBSTACLE_TYPES.items()),
    ("controllers.NAME", ControllerSpec),
    ("experiment", ExperimentParams),
    ("training", TrainParams),
    ("training.spsa", SpsaSettings),
    ("training.cmaes", CmaesSettings),
    ("frontier", FrontierParams),
    ("beyond", BeyondParams),
    ("ladder", LadderParams),
    ("swarm", SwarmStudyParams),
)

#: The top-level keys that are values, not tables.
TOP_VALUES = {
    "format_version": ("int", "the file format's version (1); a newer one is refused"),
    "name": ("str", "the scenario's name (default: the file's stem); results/NAME"),
    "description": ("str", "one line shown by `bvphys list`"),
    "paper": ("table of lists", "the paper's printed numbers per controller, one per sigma"),
    "obstacles": ("array of tables", "`[[obstacles]]`: static obstacles, each with a `type`"),
    "controllers": ("table of tables", "`[controllers.NAME]`: the controllers it compares"),
}


def _meanings(cls: type[Any]) -> dict[str, str]:
    """Key -> meaning from a class: its docstring's key list and ``Attributes:``, its
    ``#:`` comments."""
    doc = inspect.cleandoc(cls.__doc__ or "")
    out: dict[str, str] = {}
    lines = doc.splitlines()
    key = ""
    for ln in lines:  # list items "- `key` (default ...): meaning", then indented lines
        m = re.match(r"- `([^`]+)`(?: \(.*?\))?: (.*)", ln)
        if m:
            key, out[m.group(1)] = m.group(1), m.group(2)
        elif key and ln.startswith("  ") and ln.strip():
            out[key] += " " + ln.strip()
        else:
            key = ""
    try:  # ``#: text`` comments above a field
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        source = ""
    for m in re.finditer(r"((?:^[ ]+#:.*\n)+)[ ]+(\w+):", source, re.M):
        text = " ".join(ln.strip()[2:].strip() for ln in m.group(1).splitlines())
        out.setdefault(m.group(2), text)
    key = ""
    in_attrs = False
    for ln in lines:
        if ln.strip() == "Attributes:":
            in_attrs = True
            continue
        if in_attrs:
            m = re.match(r"\s{4}(\w+): (.*)", ln)
            if m:
                key, out[m.group(1)] = m.group(1), m.group(2)
            elif ln.startswith(" " * 8) and key:
                out[key] += " " + ln.strip()
            elif ln.strip():
                in_attrs = False
    return out


def _meaning(name: str, table: dict[str, str]) -> str:
    if name in table:
        return table[name]
    for key, text in table.items():  # "tau0, speed_tau0", "start_r_min/max"
        parts = [p.strip() for p in re.split(r"[,/]", key)]
        stem = parts[0].rsplit("_", 1)[0] if "/" in key else ""
        if name in parts or (stem and name in {f"{stem}_{p}" for p in parts[1:]} | {parts[0]}):
            return text
    return ""


def _type(tp: Any) -> str:
    text = str(tp).replace("typing.", "").replace("NoneType", "None")
    text = re.sub(r"<class '([\w.]+)'>", r"\1", text)
    text = re.sub(r"Literal\[(.*)\]", lambda m: m.group(1).replace(", ", " | "), text)
    return re.sub(r"\b[\w.]+\.(\w+)", r"\1", text)


def _default(f: dataclasses.Field[Any]) -> str:
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
    else:
        return "(required)"
    if dataclasses.is_dataclass(value):
        return "(its table)"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, tuple) and len(value) > 6:
        return f"[{value[0]!r}, {value[1]!r}, ..., {value[-1]!r}] ({len(value)} values)"
    return repr(value)


def _refused(cls: type[Any], key: str, value: Any) -> str | None:
    try:
        made = from_mapping(cls, {key: value}, "x")
        if hasattr(made, "build"):  # a section checked when it is built
            made.build()
    except BvphysError as exc:
        return str(exc)
    except Exception as exc:  # noqa: BLE001 - any refusal is a refusal
        return str(exc)
    return None


def _bounds(cls: type[Any], f: dataclasses.Field[Any], hints: dict[str, Any]) -> str:
    """What the loader accepts for a numeric key, by asking it."""
    tp = hints[f.name]
    if tp not in (int, float, float | None, int | None):
        return ""
    try:
        from_mapping(cls, {}, "x")
    except Exception:  # noqa: BLE001 - needs other keys: no probe alone
        return ""
    neg, zero = _refused(cls, f.name, -1), _refused(cls, f.name, 0)
    big = _refused(cls, f.name, 10**300 if tp in (int, int | None) else 1e300)
    low = "any" if neg is None else (">= 0" if zero is None else "> 0")
    if big is None:
        return low
    m = re.search(r"at most ([-\d.e+]+)", big)
    top = f"<= {m.group(1)}" if m else "bounded above"
    return top if low == "any" else f"{low}, {top}"


def _rows(cls: type[Any]) -> Iterator[str]:
    hints = typing.get_type_hints(cls)
    meanings = _meanings(cls)
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        name = "(other keys)" if f.name == "params" and cls is ControllerSpec else f.name
        cells = (
            f"`{name}`",
            f"`{_type(hints[f.name])}`".replace("|", "\\|"),
            f"`{_default(f)}`",
            _bounds(cls, f, hints),
            _meaning(f.name, meanings).replace("|", "\\|"),
        )
        yield "| " + " | ".join(cells) + " |"


def scenario_reference() -> str:
    """The scenario-file reference page (Markdown)."""
    out = [
        "# Scenario files: every key",
        "",
        "A scenario is a TOML file loaded into frozen dataclasses: an unknown key, a wrong "
        "type or a value out of bounds is refused with one line naming the key, before "
        "anything is run. This page is generated from those dataclasses when the docs are "
        "built, so it lists exactly what the loader accepts; *bounds* are what the loader "
        "refuses outside (found by asking it), *meaning* is the class's own docstring.",
        "",
        "## Top level",
        "",
        "| key | type | meaning |",
        "|---|---|---|",
    ]
    for key in sorted(TOP_KEYS):
        if key in TOP_VALUES:
            tp, text = TOP_VALUES[key]
            out.append(f"| `{key}` | {tp} | {text} |")
        else:
            out.append(f"| `{key}` | table | `[{key}]`, below |")
    for name, cls in TABLES:
        out += ["", f"## [{name}]"]
        first = (cls.__doc__ or "").strip().split("\n\n")[0]
        out += ["", " ".join(first.split()), ""]
        out += ["| key | type | default | bounds | meaning |", "|---|---|---|---|---|"]
        out += list(_rows(cls))
    return "\n".join(out) + "\n"


def documented_keys() -> dict[str, set[str]]:
    """Table name -> the keys the page lists (for the test that none is missing)."""
    return {name: {f.name for f in dataclasses.fields(cls) if f.init} for name, cls in TABLES}

"""Every default a dataclass's docstring states is the default it has (issue 35's
constants; the brief: the class docstring is the manual). The parameter lists of the
docstrings (``- `name` (default VALUE): ...``) are what mkdocstrings renders on the docs
site and what a user sets a scenario by; a default changed in the code alone (by
accident, or by the mutation run's constants pass: ``PhysicsParams.servo_gain`` 1 -> 2
kept every physics test green) now fails here. A value written in words ("all six",
"0 0.2 ... 2.0") is not parsed; the test counts the parsed ones so that a change of the
docstrings' form cannot empty it. Deterministic."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import math
import pkgutil
import re
from typing import Any

import pytest

#: the packages whose dataclasses document their defaults this way
PACKAGES = ("bvphys.model", "bvphys.sim", "bvphys.analysis", "bvphys.learn", "bvphys.io")
ROW = re.compile(r"^\s*- `([^`]+)` \(default ", re.M)
#: at least this many documented defaults parse (2026-12-25: 97 of 106)
MIN_PARSED = 80
_UNPARSED = object()


def _after(text: str, start: int) -> str:
    """The text from ``start`` to the parenthesis that closes the one before it."""
    depth = 1
    for i in range(start, len(text)):
        depth += {"(": 1, ")": -1}.get(text[i], 0)
        if depth == 0:
            return text[start:i]
    return text[start:]


def _value(word: str) -> Any:
    """A documented value as Python, or `_UNPARSED` for one written in words."""
    word = word.strip()
    if word in ("true", "false"):
        return word == "true"
    if word in ("inf", "(none)"):
        return math.inf if word == "inf" else None
    if m := re.fullmatch(r"pi/(\d+)", word):
        return math.pi / int(m.group(1))
    if word.startswith(("[", "{", '"')):
        return ast.literal_eval(word)
    if "..." in word or " " in word.strip():
        parts = word.split()
        if "..." in parts:
            return _UNPARSED
        try:
            return [float(p) for p in parts]
        except ValueError:
            return _UNPARSED
    try:
        return float(word)
    except ValueError:
        pass
    # an identifier or a scenario's name; "none" (an empty tuple) and the like are words
    if word == "none" or not re.fullmatch(r"[A-Za-z_][\w/]*", word):
        return _UNPARSED
    return word


def documented() -> list[tuple[str, str, Any]]:
    """``(class, field, documented value)`` of every parsed documented default."""
    rows = []
    for package in PACKAGES:
        pkg = importlib.import_module(package)
        for info in pkgutil.iter_modules(pkg.__path__, package + "."):
            module = importlib.import_module(info.name)
            for cls in vars(module).values():
                if not (
                    inspect.isclass(cls)
                    and dataclasses.is_dataclass(cls)
                    and cls.__module__ == module.__name__
                    and cls.__doc__
                ):
                    continue
                for m in ROW.finditer(cls.__doc__):
                    names = [n.strip() for n in m.group(1).split(",")]
                    text = _after(cls.__doc__, m.end())
                    words = [text] if len(names) == 1 else re.split(r",\s*|\s+", text.strip())
                    if len(words) != len(names):
                        continue
                    for name, word in zip(names, words, strict=True):
                        head, _, tails = name.rpartition("_")  # "sigma_low/high": both
                        for one in (
                            [f"{head}_{t}" for t in tails.split("/")] if "/" in name else [name]
                        ):
                            rows.append((f"{module.__name__}.{cls.__name__}", one, _value(word)))
    return rows


def _default(qualname: str, name: str) -> Any:
    module, cls_name = qualname.rsplit(".", 1)
    cls = getattr(importlib.import_module(module), cls_name)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    assert name in fields, f"{qualname}'s docstring documents {name!r}, which it lacks"
    f = fields[name]
    if f.default is not dataclasses.MISSING:
        return f.default
    assert f.default_factory is not dataclasses.MISSING, f"{qualname}.{name} has no default"
    return f.default_factory()


def _same(code: Any, doc: Any) -> bool:
    if isinstance(code, tuple | list) and isinstance(doc, list):
        return len(code) == len(doc) and all(_same(c, d) for c, d in zip(code, doc, strict=True))
    if isinstance(code, bool) or isinstance(doc, bool):
        return code is doc
    if isinstance(code, int | float) and isinstance(doc, int | float):
        return float(code) == float(doc)
    return bool(code == doc)


ROWS = documented()
PARSED = [r for r in ROWS if r[2] is not _UNPARSED]


def test_the_docstrings_document_enough_defaults_to_hold():
    assert len(PARSED) >= MIN_PARSED, (len(PARSED), len(ROWS))


@pytest.mark.parametrize(
    ("qualname", "name", "doc"), PARSED, ids=[f"{q}.{n}" for q, n, _ in PARSED]
)
def test_a_documented_default_is_the_default(qualname, name, doc):
    code = _default(qualname, name)
    assert _same(code, doc), f"{qualname}.{name}: the docstring says {doc!r}, the code {code!r}"


def test_a_changed_default_is_caught():
    """The planted twin: the comparison sees a default one unit off and a flipped flag."""
    assert not _same(11, 10.0) and not _same(2.0, 1.0) and not _same(True, False)
    assert not _same((0.06, 0.1), [0.06, 0.2]) and not _same("paper", "spsa")
    assert _same((8.0, 20.0), [8.0, 20.0]) and _same(math.inf, math.inf)

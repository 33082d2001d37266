"""Controller kinds by name: the one list the CLI, scenarios, controller files and
``bvphys list`` read.

A kind is a name, the class (``"module:Class"``, imported on first use) and a help line.
The built-in kinds are registered here like any other; a class from outside the package
plugs in with no edit to bvphys:

* by its path, ``package.module:Class`` (``--controller package.module:Class``, ``type =
  "package.module:Class"`` in a scenario's ``[controllers.X]`` or a controller file);
* by an entry point in the group ``bvphys.controllers`` (``name = "package.module:Class"``
  in the distribution's ``[project.entry-points."bvphys.controllers"]``), then by
  ``name``.

**From a file or a table.** A class with a classmethod ``from_json(data, world)`` builds
itself from the JSON object (``data["type"]`` its kind; ``world`` the world it will
drive, or None); any other class is called with the object's other keys as keyword
arguments (provenance keys such as ``seed`` or ``scenario`` left out). A class that
declares ``to_json`` (capability ``json``) writes itself back, its ``"type"`` a kind
name or its path.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any

import numpy as np

from bvphys.errors import BvphysError
from bvphys.model.jsonform import PROVENANCE
from bvphys.model.protocol import has, label

#: The entry point group of controller classes from other distributions.
ENTRY_POINTS = "bvphys.controllers"
_PATH = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


@dataclass(frozen=True)
class Kind:
    """A controller kind: its ``name``, ``target`` (``"module:Class"``), ``help`` line and
    whether its parameters need a file (``--weights``) to exist at all, or take none."""

    name: str
    target: str
    help: str
    needs_file: bool = False
    takes_file: bool = True

    def load(self) -> Any:
        """The class (imported now)."""
        return _import(self.target, self.name)


#: The built-in kinds, in the order ``bvphys list`` shows them.
BUILT_IN: tuple[Kind, ...] = (
    Kind(
        "naive",
        "bvphys.model.controllers:LinearController",
        "the paper's naive line F(s) = 4 - s (Section III-C)",
        takes_file=False,
    ),
    Kind(
        "line",
        "bvphys.model.controllers:LinearController",
        "a line F(s) = a (s0 - s): --weights FILE.json with a and s0",
    ),
    Kind(
        "rbf",
        "bvphys.model.controllers:RBFController",
        "the RBF network of eq. (6): --weights FILE.json (e.g. a trained controller.json)",
        needs_file=True,
    ),
    Kind(
        "steer",
        "bvphys.model.steer:SteerController",
        "decoupled speed V(s~m) and steering K(s~m)(s~l - s~r)/delta: --weights FILE.json",
        needs_file=True,
    ),
    Kind(
        "recurrent",
        "bvphys.model.recurrent:RecurrentController",
        "a learnt-memory vehicle (a mirror-symmetric GRU): --weights FILE.json, or its "
        "designed start without one",
    ),
    Kind(
        "bayes",
        "bvphys.model.seeker:BayesSeeker",
        "the Bayesian seeker: a grid posterior over the source, the ladder's limit",
    ),
)
_BY_NAME = {k.name: k for k in BUILT_IN}


def _import(target: str, name: str) -> Any:
    module, _, attr = target.partition(":")
    try:
        obj: Any = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except ImportError as exc:
        raise BvphysError(f"controller {name!r}: cannot import {module!r} ({exc})") from None
    except AttributeError:
        raise BvphysError(f"controller {name!r}: {module!r} has no {attr!r}") from None
    for method in ("init", "act"):
        if not callable(getattr(obj, method, None)):
            raise BvphysError(
                f"controller {name!r} ({target}) is not a controller: it has no {method} "
                "(a controller implements init(readings, h) and act(state, readings, h))"
            )
    return obj


def _entry_points() -> dict[str, Kind]:
    """The kinds other distributions declare (group `ENTRY_POINTS`)."""
    out = {}
    for ep in entry_points(group=ENTRY_POINTS):
        if ep.name not in _BY_NAME:
            out[ep.name] = Kind(ep.name, ep.value, f"from {ep.value} (entry point)")
    return out


def kinds() -> dict[str, Kind]:
    """Every kind by name: the built-in ones, then those of entry points."""
    return _BY_NAME | _entry_points()


def kind(name: str) -> Kind:
    """The kind ``name``: a built-in or entry-point name, or a ``package.module:Class``
    path; anything else is refused with the choices."""
    if name in _BY_NAME:
        return _BY_NAME[name]
    if _PATH.match(name):
        return Kind(name, name, f"{name} (by its path)")
    found = _entry_points().get(name)
    if found is not None:
        return found
    raise BvphysError(
        f"unknown controller {name!r}; use one of {', '.join(kinds())} or a class by its "
        "path, package.module:Class"
    )


def name_of(controller: Any) -> str:
    """The kind name a controller's file records: its ``to_json()["type"]`` where it has
    one, else its class's path."""
    if has(controller, "json"):
        doc = controller.to_json()
        if isinstance(doc, dict) and isinstance(doc.get("type"), str):
            return str(doc["type"])
    cls = type(controller)
    return f"{cls.__module__}:{cls.__qualname__}"


def from_json(data: Any, source: str = "controller", world: Any = None) -> Any:
    """A controller from its JSON object (module docstring); a bad one is refused with one
    line that starts with ``source``."""
    if not isinstance(data, dict) or not isinstance(data.get("type"), str):
        raise BvphysError(
            f'{source}: a controller must be a JSON object with "type": one of '
            f"{', '.join(kinds())} or package.module:Class"
        )
    try:
        k = kind(data["type"])
        cls = k.load()
        if callable(getattr(cls, "from_json", None)):
            return cls.from_json(data, world)
        kwargs = {str(key): v for key, v in data.items() if key != "type" and key not in PROVENANCE}
        try:
            return cls(**kwargs)
        except TypeError as exc:
            raise BvphysError(f"{k.name}: {exc}") from None
    except BvphysError as exc:
        msg = str(exc)
        raise BvphysError(msg if msg.startswith(source) else f"{source}: {msg}") from None


def to_json(controller: Any) -> dict[str, Any]:
    """``controller.to_json()`` (capability ``json``); for a dataclass without one, its
    path and its fields (the constructor's keyword arguments, as `from_json` takes
    them back); else ``{"type": its path}``."""
    if has(controller, "json"):
        out: dict[str, Any] = dict(controller.to_json())
        return out
    doc: dict[str, Any] = {"type": name_of(controller)}
    if dataclasses.is_dataclass(controller) and not isinstance(controller, type):
        for f in dataclasses.fields(controller):
            if f.init:
                doc[f.name] = _plain(getattr(controller, f.name))
    return doc


def _plain(value: Any) -> Any:
    """``value`` in JSON's types (arrays and tuples as lists)."""
    if isinstance(value, np.ndarray | np.generic):
        return value.tolist()
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def describe(controller: Any) -> str:
    """A one-line label: `bvphys.model.protocol.label`."""
    return label(controller)

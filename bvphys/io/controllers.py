"""Controller files and controllers by name (the kinds of `bvphys.model.registry`).

Controller files are JSON objects with a ``"type"``: ``{"type": "naive"}``, ``{"type":
"line", "a": 1.0, "s0": 4.0}``, ``{"type": "rbf", "centres": [...], "width": 0.4,
"weights": [...]}``, ``{"type": "steer", "centres": [...], "width": 0.4, "v_weights":
[...], "k_weights": [...]}`` (optional ``speed_tau``, ``trend_gain``, ``trend_turn``,
``delta``, ``wheelbase``), ``{"type": "bayes"}`` (the Bayesian seeker; optional ``box``,
``grid``, ``g0`` (a belief: the field's own by default), ``turn_gain``, ``speed_gain``,
``explore_sd``, ``model_sd``, ``v_max``), or ``{"type": "package.module:Class", ...}`` (a
class of one's own, the other keys its constructor's arguments). Extra keys
``scenario``, ``seed``, ``meta``, ``preset``, ``optimizer``, ``sigma`` and ``created``
are provenance. Every F(s) type and ``steer`` may add a sensor filter, ``"filter":
{"tau": 0.8}`` (seconds, > 0; optional ``"start": "settled" | "raw"``), and ``v_max``,
the top wheel speed of the body it was made for (the body that drives it must agree).
`build_controller` is the one way a controller is made from a name (the CLI's
``--controller``, a scenario's ``[controllers.NAME]``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from bvphys.errors import BvphysError
from bvphys.io.files import MAX_BYTES, read_json
from bvphys.model import registry
from bvphys.model.filters import SensorFilter
from bvphys.model.protocol import Controller, label
from bvphys.model.world import World

#: Controller kinds by name, each with the line ``bvphys list`` shows (the built-in ones;
#: `bvphys.model.registry.kinds` adds those of entry points).
KINDS: dict[str, str] = {k.name: k.help for k in registry.BUILT_IN}


def controller_from_json(data: Any, source: str = "controller", world: World | None = None) -> Any:
    """Build a controller from its JSON form (`bvphys.model.registry.from_json`); a
    Bayesian seeker knows ``world`` (default: the paper's) apart from what the file sets."""
    return registry.from_json(data, source, world)


def load_controller(path: str | Path, world: World | None = None) -> Controller:
    """Read a controller JSON file (see the module docstring for the format)."""
    doc = read_json(path, "weights file", MAX_BYTES["controller"])
    ctrl: Controller = controller_from_json(doc, str(path), world)
    return ctrl


def _with(ctrl: Any, field: str, value: Any, what: str) -> Any:
    """``ctrl`` with ``field`` replaced (a dataclass that has it), else a refusal."""
    if not dataclasses.is_dataclass(ctrl) or field not in {
        f.name for f in dataclasses.fields(ctrl)
    }:
        raise BvphysError(f"the {label(ctrl)} controller has no {what} to set: drop it")
    return dataclasses.replace(ctrl, **{field: value})  # type: ignore[type-var]


def build_controller(
    kind: str,
    *,
    a: float | None = None,
    s0: float | None = None,
    file: str | Path | None = None,
    filter_tau: float | None = None,
    wiring: str | None = None,
    world: World | None = None,
    params: dict[str, Any] | None = None,
) -> Controller:
    """The controller ``kind`` (a name of `bvphys.model.registry.kinds` or a
    ``package.module:Class`` path): from ``file`` where given (its type must be
    ``kind``), else from ``params`` (the JSON form's keys: a line's ``a`` and ``s0``, a
    class of one's own its constructor's arguments); ``naive`` is the paper's ``4 - s``,
    ``bayes`` the seeker of ``world`` (default the paper's). With ``filter_tau``
    (seconds) its readings are low-pass filtered (replacing a file's own filter); with
    ``wiring`` it is wired so (``ipsilateral`` or ``contralateral``, replacing a file's
    own). A class that has no such setting refuses it."""
    k = registry.kind(kind)
    given = dict(params or {})
    if a is not None:
        given["a"] = a
    if s0 is not None:
        given["s0"] = s0
    if file is not None:
        if not k.takes_file:
            raise BvphysError(f"the {k.name} controller takes no weights file; leave out --weights")
        if given:
            raise BvphysError(f"give the {kind} controller's parameters in --weights or inline")
        ctrl = load_controller(file, world)
        got = registry.name_of(ctrl)
        if got != k.name and not (k.name == "line" and got == "naive"):
            raise BvphysError(f"{file} holds a {got} controller, not a {k.name} one")
    elif k.needs_file:
        raise BvphysError(f"a {k.name} controller needs a weights file (--weights FILE.json)")
    else:
        ctrl = registry.from_json({"type": k.name, **given}, f"controller {k.name}", world)
    if filter_tau is not None:
        ctrl = _with(ctrl, "filter", SensorFilter(filter_tau), "filter")
    if wiring is not None:
        ctrl = _with(ctrl, "wiring", wiring, "wiring")
    return ctrl

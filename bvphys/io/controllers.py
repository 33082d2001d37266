"""Controller files and controllers by name.

Controller files are JSON: ``{"type": "naive"}``, ``{"type": "line", "a": 1.0,
"s0": 4.0}`` or ``{"type": "rbf", "centres": [...], "width": 0.4, "weights": [...]}``;
extra keys ``scenario``, ``seed``, ``meta``, ``preset``, ``optimizer``, ``sigma`` and
``created`` are kept as provenance and ignored. Any type may add a sensor filter,
``"filter": {"tau": 0.8}`` (seconds, > 0; optional ``"start": "settled" | "raw"``).
:func:`build_controller` is the one way
a controller is made from a name (the CLI's ``--controller``, a scenario's
``[controllers.NAME]``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from bvphys.errors import BvphysError
from bvphys.io.files import read_json
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.filters import SensorFilter

#: Controller kinds by name, each with the line ``bvphys list`` shows.
KINDS: dict[str, str] = {
    "naive": "the paper's naive line F(s) = 4 - s (Section III-C)",
    "line": "a line F(s) = a (s0 - s): --weights FILE.json with a and s0",
    "rbf": "the RBF network of eq. (6): --weights FILE.json (e.g. a trained controller.json)",
}

_PROVENANCE = {"scenario", "seed", "meta", "preset", "sigma", "created", "optimizer"}


def _number(value: Any, source: str, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise BvphysError(f"{source}: {what} must be a number, got {value!r}")
    return float(value)


def _numbers(value: Any, source: str, what: str) -> tuple[float, ...]:
    if not isinstance(value, list):
        raise BvphysError(f"{source}: {what} must be a list of numbers, got {value!r:.40}")
    return tuple(_number(v, source, f"each of {what}") for v in value)


def filter_from_json(value: Any, source: str) -> SensorFilter:
    """The ``filter`` key: ``{"tau": seconds}`` with an optional ``"start"``."""
    if not isinstance(value, dict) or "tau" not in value:
        raise BvphysError(f'{source}: "filter" must be an object like {{"tau": 0.8}}')
    extra = sorted(str(k) for k in set(value) - {"tau", "start"})
    if extra:
        raise BvphysError(f"{source}: unknown key {extra[0]!r} in filter (use tau, start)")
    return SensorFilter(_number(value["tau"], source, "filter tau"), value.get("start", "settled"))


def controller_from_json(data: Any, source: str = "controller") -> LinearController | RBFController:
    """Build a controller from its JSON form; reject anything else with a clear message."""
    if not isinstance(data, dict) or "type" not in data:
        raise BvphysError(
            f'{source}: a controller must be a JSON object with "type": "naive", "line" or "rbf"'
        )
    kind = data["type"]
    allowed = {
        "naive": {"type"},
        "line": {"type", "a", "s0"},
        "rbf": {"type", "centres", "width", "weights"},
    }
    if not isinstance(kind, str) or kind not in allowed:
        raise BvphysError(
            f'{source}: unknown controller type {kind!r}; use "naive", "line" or "rbf"'
        )
    extra = sorted(str(k) for k in set(data) - allowed[kind] - _PROVENANCE - {"filter", "wiring"})
    if extra:
        raise BvphysError(f"{source}: unknown key {extra[0]!r} for a {kind} controller")
    try:
        filt = filter_from_json(data["filter"], source) if "filter" in data else None
        wiring = data.get("wiring", "ipsilateral")
        if kind == "naive":
            return LinearController(filter=filt, wiring=wiring)
        if kind == "line":
            return LinearController(
                _number(data.get("a", 1.0), source, "a"),
                _number(data.get("s0", 4.0), source, "s0"),
                filt,
                wiring,
            )
        for key in ("centres", "width", "weights"):
            if key not in data:
                raise BvphysError(f'{source}: an rbf controller needs "{key}"')
        meta = {k: data[k] for k in data if k in _PROVENANCE}
        return RBFController(
            _numbers(data["centres"], source, "centres"),
            _number(data["width"], source, "width"),
            _numbers(data["weights"], source, "weights"),
            meta,
            filt,
            wiring,
        )
    except BvphysError as exc:
        msg = str(exc)
        raise BvphysError(msg if msg.startswith(source) else f"{source}: {msg}") from None


def load_controller(path: str | Path) -> LinearController | RBFController:
    """Read a controller JSON file (see the module docstring for the format)."""
    return controller_from_json(read_json(path, "weights file"), str(path))


def build_controller(
    kind: str,
    *,
    a: float = 1.0,
    s0: float = 4.0,
    file: str | Path | None = None,
    filter_tau: float | None = None,
    wiring: str | None = None,
) -> LinearController | RBFController:
    """The controller ``kind``: ``naive`` (the paper's ``4 - s``), ``line`` (``a (s0 - s)``,
    or the line in ``file``) or ``rbf`` (the weights in ``file``, required); with
    ``filter_tau`` (seconds) its readings are low-pass filtered (replacing a file's own
    filter); with ``wiring`` it is wired so (``ipsilateral`` or ``contralateral``,
    replacing a file's own)."""
    if kind not in KINDS:
        raise BvphysError(f"unknown controller {kind!r}; use one of {', '.join(KINDS)}")
    filt = None if filter_tau is None else SensorFilter(filter_tau)
    ctrl: LinearController | RBFController
    if kind == "naive":
        ctrl = LinearController()
    elif file is None:
        if kind == "rbf":
            raise BvphysError("an rbf controller needs a weights file (--weights FILE.json)")
        ctrl = LinearController(a, s0)
    else:
        ctrl = load_controller(file)
        want = RBFController if kind == "rbf" else LinearController
        if not isinstance(ctrl, want):
            raise BvphysError(f"{file} holds a {ctrl.kind} controller, not a {kind} one")
    if filt is not None:
        ctrl = dataclasses.replace(ctrl, filter=filt)
    if wiring is not None:
        ctrl = dataclasses.replace(ctrl, wiring=wiring)
    return ctrl

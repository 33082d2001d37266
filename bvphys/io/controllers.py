"""Controller files and controllers by name.

Controller files are JSON: ``{"type": "naive"}``, ``{"type": "line", "a": 1.0,
"s0": 4.0}``, ``{"type": "rbf", "centres": [...], "width": 0.4, "weights": [...]}``,
``{"type": "steer", "centres": [...], "width": 0.4, "v_weights": [...], "k_weights":
[...]}`` (optional ``speed_tau``, ``trend_gain``, ``trend_turn``, ``delta``,
``wheelbase``) or ``{"type": "bayes"}``
(the Bayesian seeker; optional ``box``, ``grid``, ``g0`` (a belief: the field's own by
default), ``turn_gain``, ``speed_gain``, ``explore_sd``, ``model_sd``, ``v_max``);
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
from bvphys.model.seeker import BayesSeeker
from bvphys.model.steer import SteerController
from bvphys.model.world import World

#: What a controller file or name gives.
Built = LinearController | RBFController | SteerController | BayesSeeker

#: Controller kinds by name, each with the line ``bvphys list`` shows.
KINDS: dict[str, str] = {
    "naive": "the paper's naive line F(s) = 4 - s (Section III-C)",
    "line": "a line F(s) = a (s0 - s): --weights FILE.json with a and s0",
    "rbf": "the RBF network of eq. (6): --weights FILE.json (e.g. a trained controller.json)",
    "steer": "decoupled speed V(s~m) and steering K(s~m)(s~l - s~r)/delta: --weights FILE.json",
    "bayes": "the Bayesian seeker: a grid posterior over the source, the ladder's limit",
}
#: the Bayesian seeker's keys in a file (its beliefs and policy; the rest is the world's)
BAYES_KEYS = (
    "g0",
    "eta",
    "A",
    "box",
    "grid",
    "turn_gain",
    "speed_gain",
    "explore_sd",
    "model_sd",
    "v_max",
)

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


_ALLOWED = {
    "naive": {"type", "filter", "wiring"},
    "line": {"type", "a", "s0", "filter", "wiring"},
    "rbf": {"type", "centres", "width", "weights", "filter", "wiring"},
    "steer": {"type", "centres", "width", "v_weights", "k_weights", "filter"}
    | {"speed_tau", "delta", "wheelbase", "trend_gain", "trend_turn"},
    "bayes": {"type", *BAYES_KEYS},
}


def controller_from_json(
    data: Any, source: str = "controller", world: World | None = None
) -> Built:
    """Build a controller from its JSON form; reject anything else with a clear message.
    A Bayesian seeker knows ``world`` (default: the paper's) apart from what the file sets."""
    if not isinstance(data, dict) or "type" not in data:
        raise BvphysError(
            f'{source}: a controller must be a JSON object with "type": one of {", ".join(KINDS)}'
        )
    kind = data["type"]
    if not isinstance(kind, str) or kind not in _ALLOWED:
        raise BvphysError(
            f"{source}: unknown controller type {kind!r}; use one of {', '.join(_ALLOWED)}"
        )
    extra = sorted(str(k) for k in set(data) - _ALLOWED[kind] - _PROVENANCE)
    if extra:
        raise BvphysError(f"{source}: unknown key {extra[0]!r} for a {kind} controller")
    try:
        filt = filter_from_json(data["filter"], source) if "filter" in data else None
        wiring = data.get("wiring", "ipsilateral")
        if kind == "bayes":
            return _seeker(data, source, world or World())
        if kind == "steer":
            return _steer(data, source, filt)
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


def _steer(data: dict[str, Any], source: str, filt: SensorFilter | None) -> SteerController:
    for key in ("centres", "width", "v_weights", "k_weights"):
        if key not in data:
            raise BvphysError(f'{source}: a steer controller needs "{key}"')
    speed_tau = data.get("speed_tau")
    return SteerController(
        _numbers(data["centres"], source, "centres"),
        _number(data["width"], source, "width"),
        _numbers(data["v_weights"], source, "v_weights"),
        _numbers(data["k_weights"], source, "k_weights"),
        filt,
        None if speed_tau is None else _number(speed_tau, source, "speed_tau"),
        _number(data.get("delta", 0.1), source, "delta"),
        _number(data.get("wheelbase", 0.045), source, "wheelbase"),
        {k: data[k] for k in data if k in _PROVENANCE},
        _number(data.get("trend_gain", 0.0), source, "trend_gain"),
        _number(data.get("trend_turn", 0.0), source, "trend_turn"),
    )


def _seeker(data: dict[str, Any], source: str, world: World) -> BayesSeeker:
    over: dict[str, Any] = {}
    for key in BAYES_KEYS:
        if key not in data:
            continue
        value = data[key]
        if key == "grid":
            if isinstance(value, bool) or not isinstance(value, int):
                raise BvphysError(f"{source}: grid must be an integer, got {value!r}")
            over[key] = value
        elif key == "box":
            over[key] = _numbers(value, source, "box")
            if len(over[key]) != 4:
                raise BvphysError(f"{source}: box must be [x_min, x_max, y_min, y_max]")
        elif key == "A":
            rows = value if isinstance(value, list) and len(value) == 2 else None
            if rows is None:
                raise BvphysError(f"{source}: A must be [[a11, a12], [a21, a22]]")
            over[key] = tuple(_numbers(r, source, "A's rows") for r in rows)
        else:
            over[key] = _number(value, source, key)
    return BayesSeeker.for_world(world, **over)


def load_controller(path: str | Path, world: World | None = None) -> Built:
    """Read a controller JSON file (see the module docstring for the format)."""
    return controller_from_json(read_json(path, "weights file"), str(path), world)


def build_controller(
    kind: str,
    *,
    a: float = 1.0,
    s0: float = 4.0,
    file: str | Path | None = None,
    filter_tau: float | None = None,
    wiring: str | None = None,
    world: World | None = None,
) -> Built:
    """The controller ``kind``: ``naive`` (the paper's ``4 - s``), ``line`` (``a (s0 - s)``,
    or the line in ``file``), ``rbf`` or ``steer`` (the weights in ``file``, required) or
    ``bayes`` (the Bayesian seeker of ``world``, default the paper's; a ``file`` may set
    its beliefs and policy); with ``filter_tau`` (seconds) its readings are low-pass
    filtered (replacing a file's own filter); with ``wiring`` it is wired so
    (``ipsilateral`` or ``contralateral``, replacing a file's own; F(s) classes only)."""
    if kind not in KINDS:
        raise BvphysError(f"unknown controller {kind!r}; use one of {', '.join(KINDS)}")
    filt = None if filter_tau is None else SensorFilter(filter_tau)
    if kind in ("steer", "bayes"):
        if wiring not in (None, "ipsilateral"):
            raise BvphysError(f"a {kind} controller has no wiring to choose: drop --wiring")
        if kind == "bayes" and filt is not None:
            raise BvphysError("the Bayesian seeker filters nothing: drop the filter")
    ctrl: Built
    if kind == "naive":
        ctrl = LinearController()
    elif kind == "bayes" and file is None:
        ctrl = BayesSeeker.for_world(world or World())
    elif file is None:
        if kind in ("rbf", "steer"):
            raise BvphysError(f"a {kind} controller needs a weights file (--weights FILE.json)")
        ctrl = LinearController(a, s0)
    else:
        ctrl = load_controller(file, world)
        want = {
            "rbf": RBFController,
            "line": LinearController,
            "steer": SteerController,
            "bayes": BayesSeeker,
        }[kind]
        if not isinstance(ctrl, want):
            raise BvphysError(f"{file} holds a {ctrl.kind} controller, not a {kind} one")
    if filt is not None and not isinstance(ctrl, BayesSeeker):
        ctrl = dataclasses.replace(ctrl, filter=filt)
    if wiring is not None and not isinstance(ctrl, SteerController | BayesSeeker):
        ctrl = dataclasses.replace(ctrl, wiring=wiring)
    return ctrl

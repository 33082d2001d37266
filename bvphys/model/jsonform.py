"""The checks a controller's JSON form goes through (its ``from_json``): numbers, lists
of numbers, the filter, the keys allowed. Each refusal is one line naming the key
(`BvphysError`); the registry puts the file's name before it
(`bvphys.model.registry.from_json`). ``source`` (optional) is such a prefix."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from bvphys.errors import BvphysError
from bvphys.model.filters import SensorFilter

#: Keys a controller file may carry beside the controller's own: provenance, kept (an
#: RBF's ``meta``) or ignored.
PROVENANCE = frozenset({"scenario", "seed", "meta", "preset", "sigma", "created", "optimizer"})


def _at(source: str) -> str:
    return f"{source}: " if source else ""


def number(value: Any, source: str, what: str) -> float:
    """``value`` as a float, or a refusal (a bool is no number)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise BvphysError(f"{_at(source)}{what} must be a number, got {value!r}")
    return float(value)


def numbers(value: Any, source: str, what: str) -> tuple[float, ...]:
    """``value`` as a tuple of floats, or a refusal."""
    if not isinstance(value, list):
        raise BvphysError(f"{_at(source)}{what} must be a list of numbers, got {value!r:.40}")
    return tuple(number(v, source, f"each of {what}") for v in value)


def optional_number(data: dict[str, Any], key: str, source: str) -> float | None:
    """``data[key]`` as a float, or None where it is absent or null."""
    value = data.get(key)
    return None if value is None else number(value, source, key)


def filter_from_json(value: Any, source: str) -> SensorFilter:
    """The ``filter`` key: ``{"tau": seconds}`` with an optional ``"start"``."""
    if not isinstance(value, dict) or "tau" not in value:
        raise BvphysError(f'{_at(source)}"filter" must be an object like {{"tau": 0.8}}')
    extra = sorted(str(k) for k in set(value) - {"tau", "start"})
    if extra:
        raise BvphysError(f"{_at(source)}unknown key {extra[0]!r} in filter (use tau, start)")
    return SensorFilter(number(value["tau"], source, "filter tau"), value.get("start", "settled"))


def check_keys(data: dict[str, Any], allowed: Iterable[str], source: str, kind: str) -> None:
    """Refuse a key that is neither ``allowed`` nor provenance."""
    extra = sorted(str(k) for k in set(data) - set(allowed) - {"type"} - PROVENANCE)
    if extra:
        raise BvphysError(f"{_at(source)}unknown key {extra[0]!r} for a {kind} controller")


def need(data: dict[str, Any], keys: Iterable[str], source: str, kind: str) -> None:
    """Refuse a form that lacks one of ``keys``."""
    for key in keys:
        if key not in data:
            raise BvphysError(f'{_at(source)}a {kind} controller needs "{key}"')


def provenance(data: dict[str, Any]) -> dict[str, Any]:
    """The provenance keys of ``data``."""
    return {k: data[k] for k in data if k in PROVENANCE}

"""TOML tables into frozen dataclasses: type checking and coercion, unknown keys refused.

`from_mapping` builds a dataclass from a table using its annotations
(`convert` handles numbers, strings, booleans, literals, tuples, dicts, nested
dataclasses and unions) and names the offending key in a one-line
`BvphysError`.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Literal, TypeVar, get_args, get_origin

from bvphys.errors import BvphysError

T = TypeVar("T")


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if origin is Literal:
        return " | ".join(repr(a) for a in get_args(tp))
    if origin in (tuple, list):
        return "a list"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in get_args(tp) if a is not type(None))
    return getattr(tp, "__name__", str(tp))


def convert(value: Any, tp: Any, where: str) -> Any:
    """Check ``value`` against type annotation ``tp`` and convert it (lists to tuples,
    ints to floats, tables to dataclasses). Raises `BvphysError` naming ``where``."""
    origin = get_origin(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return convert(value, arg, where)
            except BvphysError as exc:
                errors.append(str(exc))
        raise BvphysError(f"{where} must be {_type_name(tp)}, got {value!r}")
    if origin is Literal:
        if value not in get_args(tp):
            raise BvphysError(f"{where} must be one of {_type_name(tp)}, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float) or value != value:
            raise BvphysError(f"{where} must be a number, got {value!r}")  # NaN too
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise BvphysError(f"{where} must be an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise BvphysError(f"{where} must be true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise BvphysError(f"{where} must be a string, got {value!r}")
        return value
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(value, list | tuple):
            raise BvphysError(f"{where} must be a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(convert(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise BvphysError(f"{where} must have {len(args)} entries, got {len(value)}")
        return tuple(convert(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if origin is dict:
        kt, vt = get_args(tp)
        if not isinstance(value, dict):
            raise BvphysError(f"{where} must be a table, got {value!r}")
        return {convert(k, kt, where): convert(v, vt, f"{where}.{k}") for k, v in value.items()}
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return from_mapping(tp, value, where)
    raise TypeError(f"unsupported annotation {tp!r} at {where}")  # pragma: no cover


def from_mapping(cls: type[T], mapping: Any, where: str) -> T:
    """Build frozen dataclass ``cls`` from a TOML table, rejecting unknown keys."""
    if not isinstance(mapping, dict):
        raise BvphysError(f"[{where}] must be a table, got {mapping!r}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(mapping) - names)
    if unknown:
        raise BvphysError(
            f"unknown key {where}.{unknown[0]}; allowed keys in [{where}]: "
            + ", ".join(sorted(names))
        )
    required = [
        f.name
        for f in dataclasses.fields(cls)  # type: ignore[arg-type]
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    missing = [k for k in required if k not in mapping]
    if missing:
        raise BvphysError(
            f"missing key {where}.{missing[0]}; [{where}] needs {', '.join(required)}"
        )
    kwargs = {k: convert(v, hints[k], f"{where}.{k}") for k, v in mapping.items()}
    try:
        return cls(**kwargs)
    except BvphysError as exc:
        raise BvphysError(f"{where}: {exc}") from None

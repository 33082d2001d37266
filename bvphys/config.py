"""Parameters as frozen dataclasses, and the generic TOML-table-to-dataclass loader.

The paper's defaults (and ``MODEL.md``'s choices for what the paper leaves out) live
here, once, as dataclass defaults. Scenario files override them
(:mod:`bvphys.scenario`). Derived values are properties, never stored copies.

============  ==========  =======  ===============================================
section       key         default  meaning (units)
============  ==========  =======  ===============================================
vehicle       delta       0.1      sensor separation (length)
vehicle       wheelbase   0.045    wheel separation d (length); MODEL.md fit
noise         sigma       0.0      noise intensity (stimulus * sqrt(time)), eq. (1)
noise         form        constant sigma(s) = sigma * (offset + slope * s)
sim           h           0.05     control / integration step (time)
sim           duration    8.0      t_f (time)
sim           backend     kinematic  kinematic | sde | physics
============  ==========  =======  ===============================================
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass
from typing import Any, Literal, TypeVar, get_args, get_origin

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError

T = TypeVar("T")

Backend = Literal["kinematic", "sde", "physics"]
BACKENDS: tuple[str, ...] = ("kinematic", "sde", "physics")


def positive(name: str, value: float) -> None:
    """Reject a non-positive (or non-finite) value of parameter ``name``."""
    if not (math.isfinite(value) and value > 0):
        raise BvphysError(f"{name} must be a positive number, got {value}")


def non_negative(name: str, value: float) -> None:
    """Reject a negative (or non-finite) value of parameter ``name``."""
    if not (math.isfinite(value) and value >= 0):
        raise BvphysError(f"{name} must be >= 0, got {value}")


@dataclass(frozen=True)
class VehicleParams:
    """Geometry of vehicle 3a (Fig. 1).

    Attributes:
        delta: distance between the two sensors (length units). Paper: 0.1.
        wheelbase: distance d between the wheels (length units). Not printed in the
            paper; 0.045 is MODEL.md's fit to the naive-controller tables.
    """

    delta: float = 0.1
    wheelbase: float = 0.045

    def __post_init__(self) -> None:
        positive("vehicle.delta", self.delta)
        positive("vehicle.wheelbase", self.wheelbase)


@dataclass(frozen=True)
class NoiseParams:
    """Sensor noise intensity ``sigma(s) = sigma * (offset + slope * s)`` (eqs. 1-2).

    ``form`` picks ``(offset, slope)``: ``constant`` = (1, 0) (the paper's default),
    ``proportional`` = (0, 1), ``affine`` = the given ``offset`` and ``slope``.
    Discretised with step h the reading is ``S + sigma(S) * eps / sqrt(h)``,
    ``eps ~ N(0, 1)`` (MODEL.md).
    """

    sigma: float = 0.0
    form: Literal["constant", "proportional", "affine"] = "constant"
    offset: float = 1.0
    slope: float = 0.0

    def __post_init__(self) -> None:
        non_negative("noise.sigma", self.sigma)
        if self.form not in ("constant", "proportional", "affine"):
            raise BvphysError(
                f"noise.form must be constant, proportional or affine, got {self.form!r}"
            )

    @property
    def coefficients(self) -> tuple[float, float]:
        """``(offset, slope)`` of the shape ``g(s) = offset + slope * s``."""
        if self.form == "constant":
            return (1.0, 0.0)
        if self.form == "proportional":
            return (0.0, 1.0)
        return (self.offset, self.slope)

    def shape(self, s: NDArray[np.float64]) -> NDArray[np.float64]:
        """``g(s)`` with ``sigma(s) = sigma * g(s)``; same shape as ``s``."""
        c0, c1 = self.coefficients
        return c0 + c1 * s

    def dshape(self, s: NDArray[np.float64]) -> NDArray[np.float64]:
        """``g'(s)``; same shape as ``s``."""
        return np.full_like(np.asarray(s, dtype=float), self.coefficients[1])


@dataclass(frozen=True)
class SimParams:
    """Time stepping: step ``h`` and duration ``t_f`` (time units), and the backend."""

    h: float = 0.05
    duration: float = 8.0
    backend: str = "kinematic"

    def __post_init__(self) -> None:
        positive("sim.h", self.h)
        positive("sim.duration", self.duration)
        if self.backend not in BACKENDS:
            raise BvphysError(
                f"sim.backend must be one of {', '.join(BACKENDS)}, got {self.backend!r}"
            )

    @property
    def n_steps(self) -> int:
        """Number of steps ``T = round(duration / h)``."""
        return steps_for(self.duration, self.h)


def steps_for(duration: float, h: float) -> int:
    """``round(duration / h)``, at least 1."""
    return max(1, int(round(duration / h)))


# ----------------------------------------------------------------------------------
# Generic mapping -> frozen dataclass conversion with strict checking.
# ----------------------------------------------------------------------------------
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
    ints to floats, tables to dataclasses). Raises :class:`BvphysError` naming ``where``."""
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
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise BvphysError(f"{where} must be a number, got {value!r}")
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
    kwargs = {k: convert(v, hints[k], f"{where}.{k}") for k, v in mapping.items()}
    try:
        return cls(**kwargs)
    except BvphysError as exc:
        raise BvphysError(f"{where}: {exc}") from None

"""The first-order low-pass sensor filter (beyond the paper; MODEL-style conventions).

Each sensor's reading is averaged in time before the connection function sees it:

    s~_k = s~_{k-1} + K (s_k - s~_{k-1}),    K = min(h / tau, 1),

per sensor, with ``tau`` the time constant (time units) and ``h`` the step; ``tau <= h``
gives ``K = 1``, i.e. no filter (``s~_k = s_k``). The readings ``s_k`` carry white noise
of standard deviation ``sigma g(S) / sqrt(h)`` (eqs. 1-2); the filter's output noise,
once stationary, has standard deviation

    sigma g(S) sqrt(K / ((2 - K) h))

(an AR(1) process: ``var = K^2 v / (1 - (1 - K)^2)`` with ``v`` the reading variance).

**Start.** ``start="settled"`` (the default) starts the filter as on a robot that has
stood at its start pose for a while: ``s~_0`` is the true reading plus one draw of that
stationary noise. ``start="raw"`` starts it from one raw reading, which carries the
reading's full noise (``sigma / sqrt(h)``, 0.45 at sigma = 0.1, h = 0.05) into the
first ``tau`` seconds: a vehicle then turns on that early error and can spin off (a
probe's controller dropped from 83% to 60% success at 8 s that way).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.floats import as_float64
from bvphys.model.params import NoiseParams
from bvphys.model.protocol import Start
from bvphys.model.sensors import add_noise

FloatArray = NDArray[np.float64]

#: the ways a filter can start (see the module docstring)
FILTER_STARTS = ("settled", "raw")
#: largest time constant accepted (time units): beyond it the filter never moves
MAX_TAU = 1e4


@dataclass(frozen=True)
class SensorFilter:
    """A first-order low-pass filter on both sensors.

    Attributes:
        tau: time constant (time units), finite and > 0; ``tau <= h`` means no filter.
        start: ``"settled"`` or ``"raw"`` (module docstring).
    """

    tau: float
    start: str = "settled"

    def __post_init__(self) -> None:
        t = self.tau
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t):
            raise BvphysError(f"filter tau must be a finite number of seconds, got {t!r}")
        if not 0 < t <= MAX_TAU:
            raise BvphysError(f"filter tau must be > 0 and <= {MAX_TAU:g} seconds, got {t}")
        if self.start not in FILTER_STARTS:
            raise BvphysError(
                f"filter start must be one of {', '.join(FILTER_STARTS)}, got {self.start!r}"
            )

    def gain(self, h: float) -> float:
        """``K = min(h / tau, 1)`` for the step ``h`` (dimensionless)."""
        return min(h / self.tau, 1.0)

    def stationary_scale(self, h: float) -> float:
        """``sqrt(K / (2 - K))``: the stationary output noise over the reading's noise
        ``sigma g(S) / sqrt(h)``; 1 without a filter."""
        k = self.gain(h)
        return math.sqrt(k / (2.0 - k))


def filter_of(tau: float | None, start: str = "settled") -> SensorFilter | None:
    """The filter for a time constant, or None (no filter) for ``tau`` None or 0; any
    other value is checked by `SensorFilter`."""
    if tau is None or (not isinstance(tau, bool) and tau == 0):
        return None
    return SensorFilter(tau, start)


def filter_gains(taus: FloatArray, h: float) -> FloatArray:
    """``K = min(h / tau, 1)`` per vehicle for time constants ``taus (B,)`` (seconds) and
    the step ``h``; ``(B,)``, dimensionless."""
    taus = as_float64(taus)
    if taus.ndim != 1 or not np.all(np.isfinite(taus)) or np.any(taus <= 0):
        raise BvphysError("filter time constants must be a (B,) array of numbers > 0")
    return np.minimum(h / taus, 1.0)


def settled_memory(
    s_true: FloatArray,
    sigma: FloatArray,
    noise: NoiseParams,
    eps: FloatArray,
    gains: FloatArray,
    h: float,
) -> FloatArray:
    """A settled start ``(B, 2)``: the true readings ``s_true (B, 2)`` plus the filter's
    stationary noise (standard deviation ``sigma g(S) sqrt(K / ((2 - K) h))``) drawn with
    the standard normals ``eps (B, 2)``; ``sigma, gains (B,)``."""
    scales = np.sqrt(gains / (2.0 - gains))
    return add_noise(s_true, as_float64(sigma) * scales, noise, eps, h)


def raw_memory(b: int) -> FloatArray:
    """A raw start ``(B, 2)``: NaN, meaning "no reading yet": the first
    `filter_update` takes that step's reading as it is."""
    return np.full((b, 2), np.nan)


def filter_update(memory: FloatArray, readings: FloatArray, gains: FloatArray) -> FloatArray:
    """One step ``s~ + K (s - s~)`` of the filtered readings ``memory (B, 2)`` with this
    step's readings ``(B, 2)`` and gains ``(B,)``, computed as ``(1 - K) s~ + K s``
    (exactly the reading when ``K = 1``); rows without a reading yet (NaN, a raw start)
    take the reading itself."""
    g = gains[:, None]
    out = (1.0 - g) * memory + g * readings
    unset = np.isnan(memory)
    if unset.any():
        out = np.where(unset, readings, out)
    return out


@dataclass(frozen=True)
class FilterState:
    """The state of a controller that filters its readings.

    Attributes:
        values: ``(B, 2)`` the filtered readings ``s~`` (stimulus units), NaN before a
            raw start's first reading.
    """

    values: FloatArray


class Filtered:
    """The readings' filter of a controller (a mixin): a subclass gives
    `filter_taus` (or has a ``filter``) and `filter_start`; this gives the
    gains and the filter's first state."""

    def filter_taus(self, b: int) -> FloatArray | None:
        """``(B,)`` the filter's time constants (seconds) for B vehicles, or None."""
        f: SensorFilter | None = getattr(self, "filter", None)
        return None if f is None else np.full(b, f.tau)

    @property
    def filter_start(self) -> str:
        """How the filter starts: ``settled`` or ``raw`` (module docstring)."""
        f: SensorFilter | None = getattr(self, "filter", None)
        return "settled" if f is None else f.start

    def filter_gains(self, b: int, h: float) -> FloatArray | None:
        """``(B,)`` the filter gains ``K``, or None when nothing is filtered (no filter,
        or ``tau <= h`` for every vehicle: ``K = 1`` is the raw reading)."""
        taus = self.filter_taus(b)
        if taus is None:
            return None
        gains = filter_gains(taus, h)
        return None if np.all(gains == 1.0) else gains

    def first_filtered(self, start: Start | None, b: int, gains: FloatArray) -> FloatArray:
        """The filtered readings' start ``(B, 2)`` with gains ``(B,)``: a raw start's NaN
        (also when there is no ``start`` to settle from), or a settled one (one
        ``start.settle()`` draw)."""
        if start is None or self.filter_start == "raw":
            return raw_memory(b)
        return settled_memory(start.true, start.sigma, start.noise, start.settle(), gains, start.h)


def has_filter(controller: object) -> bool:
    """Whether a controller filters its readings (a ``filter`` or per-vehicle ``taus``)."""
    return (
        getattr(controller, "filter", None) is not None
        or getattr(controller, "taus", None) is not None
    )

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
from bvphys.model.params import NoiseParams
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

    def initial(
        self,
        s_true: FloatArray,
        raw: FloatArray,
        sigma: FloatArray | float,
        noise: NoiseParams,
        eps: FloatArray,
        h: float,
    ) -> FloatArray:
        """``s~_0`` ``(B, 2)``: from the true readings ``s_true`` plus stationary noise
        drawn with the standard normals ``eps`` ``(B, 2)`` (settled), or the raw readings
        ``raw`` (``eps`` unused); ``sigma`` scalar or ``(B,)``."""
        if self.start == "raw":
            return raw.copy()
        sig = np.asarray(sigma, dtype=float) * self.stationary_scale(h)
        return add_noise(s_true, sig, noise, eps, h)

    def update(self, filtered: FloatArray, readings: FloatArray, h: float) -> FloatArray:
        """One step ``s~ + K (s - s~)`` of the filtered readings ``(B, 2)``, computed as
        ``(1 - K) s~ + K s`` (exactly the reading when ``K = 1``)."""
        k = self.gain(h)
        return (1.0 - k) * filtered + k * readings


def filter_of(tau: float | None, start: str = "settled") -> SensorFilter | None:
    """The filter for a time constant, or None (no filter) for ``tau`` None or 0; any
    other value is checked by :class:`SensorFilter`."""
    if tau is None or (not isinstance(tau, bool) and tau == 0):
        return None
    return SensorFilter(tau, start)


class FilterBank:
    """The filter state of B vehicles, batch-first: gains ``K (B,)``, the stationary
    noise scales ``(B,)``, the start, and the filtered readings ``value (B, 2)``.

    A vehicle with ``tau <= h`` has ``K = 1``: it sees its raw reading. Build one with
    :meth:`of`; :meth:`settle` (or the first :meth:`see` with a raw start) sets the
    state; :meth:`see` is one step of the recursion.
    """

    def __init__(self, taus: FloatArray, h: float, start: str = "settled") -> None:
        taus = np.asarray(taus, dtype=np.float64)
        if taus.ndim != 1 or not np.all(np.isfinite(taus)) or np.any(taus <= 0):
            raise BvphysError("filter time constants must be a (B,) array of numbers > 0")
        if start not in FILTER_STARTS:
            raise BvphysError(f"filter start must be one of {', '.join(FILTER_STARTS)}")
        self.gains = np.minimum(h / taus, 1.0)
        self.scales = np.sqrt(self.gains / (2.0 - self.gains))
        self.start, self.h = start, h
        self.value: FloatArray | None = None

    @classmethod
    def of(cls, controller: object, b: int, h: float) -> FilterBank | None:
        """The bank of a controller's filter for B vehicles (``taus (B,)`` of a batch, or
        its one ``filter``), or None when it has no filter."""
        taus = getattr(controller, "taus", None)
        f = getattr(controller, "filter", None)
        if taus is not None:
            t = np.broadcast_to(np.asarray(taus, dtype=np.float64), (b,))
            return cls(t, h, getattr(controller, "filter_start", "settled"))
        if f is None:
            return None
        return cls(np.full(b, f.tau), h, f.start)

    def settle(
        self,
        s_true: FloatArray,
        sigma: FloatArray | float,
        noise: NoiseParams,
        eps: FloatArray,
    ) -> None:
        """Start settled: the true readings ``(B, 2)`` plus stationary noise drawn with
        ``eps (B, 2)``; ``sigma`` scalar or ``(B,)``."""
        sig = np.broadcast_to(np.asarray(sigma, dtype=np.float64), self.gains.shape)
        self.value = add_noise(s_true, sig * self.scales, noise, eps, self.h)

    def see(self, readings: FloatArray) -> FloatArray:
        """Filter this step's raw readings ``(B, 2)``; returns the filtered ``(B, 2)`` (a
        raw start takes the first reading as it is)."""
        if self.value is None:
            self.value = np.array(readings, dtype=np.float64)
        else:
            g = self.gains[:, None]  # (1 - K) s~ + K s: exactly the reading when K = 1
            self.value = (1.0 - g) * self.value + g * readings
        return self.value


def has_filter(controller: object) -> bool:
    """Whether a controller filters its readings (a ``filter`` or per-vehicle ``taus``)."""
    return (
        getattr(controller, "filter", None) is not None
        or getattr(controller, "taus", None) is not None
    )

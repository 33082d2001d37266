"""The stimulus field S(x): the paper's inverse-square light source and sums of them.

Section III-B of the paper:

    S(x) = g0 / (1 + eta * (x - c)^T A (x - c))

with ``g0 = 4`` (stimulus units), ``eta = 0.25`` (1/length^2), ``A = I`` and the source
``c`` at the origin. A `Stimulus` holds K such sources and sums them. Value,
gradient and Hessian are analytic (the SDE model of eqs. 3-5 needs ``grad S``; the
moment equations need the Hessian).

Arrays: positions are given as two arrays ``x, y`` of any (equal) shape, in length
units; results have that same shape.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.floats import as_float64
from bvphys.model.params import MAX_LENGTH

#: Largest size of a field parameter (g0, eta, the entries of A): beyond it S and its
#: derivatives overflow or underflow in the steps' arithmetic.
MAX_FIELD = 1e6

FloatArray = NDArray[np.float64]

#: Paper values (Section III-B).
PAPER_G0 = 4.0
PAPER_ETA = 0.25


def _as_tuple2(v: Any, name: str) -> tuple[float, float]:
    arr = as_float64(v)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)) or np.abs(arr).max() > MAX_LENGTH:
        raise BvphysError(
            f"{name} must be a pair [x, y] of finite numbers of at most {MAX_LENGTH:g} in "
            f"size, got {v!r}"
        )
    return (float(arr[0]), float(arr[1]))


@dataclass(frozen=True)
class Source:
    """One light source: ``g0 / (1 + eta (x-c)^T A (x-c))``.

    Attributes:
        centre: ``(cx, cy)``, length units.
        g0: peak stimulus at the centre (stimulus units), > 0.
        eta: fall-off rate (1 / length^2), > 0.
        A: 2x2 symmetric positive definite shape matrix, as nested tuples.
    """

    centre: tuple[float, float] = (0.0, 0.0)
    g0: float = PAPER_G0
    eta: float = PAPER_ETA
    A: tuple[tuple[float, float], tuple[float, float]] = ((1.0, 0.0), (0.0, 1.0))

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _as_tuple2(self.centre, "source centre"))
        a = as_float64(self.A)
        if a.shape != (2, 2):
            raise BvphysError(f"stimulus matrix A must be 2x2, got shape {a.shape}")
        if not np.all(np.isfinite(a)) or np.abs(a).max() > MAX_FIELD:
            raise BvphysError(
                f"stimulus matrix A must be finite numbers of at most {MAX_FIELD:g} in size"
            )
        if not np.allclose(a, a.T):
            raise BvphysError("stimulus matrix A must be symmetric")
        if np.any(np.linalg.eigvalsh(a) <= 0):
            raise BvphysError("stimulus matrix A must be positive definite")
        if not (np.isfinite(self.g0) and 0 < self.g0 <= MAX_FIELD):
            raise BvphysError(f"stimulus g0 must be a positive number, got {self.g0}")
        if not (np.isfinite(self.eta) and 0 < self.eta <= MAX_FIELD):
            raise BvphysError(f"stimulus eta must be a positive number, got {self.eta}")
        object.__setattr__(self, "A", ((a[0, 0], a[0, 1]), (a[1, 0], a[1, 1])))

    @property
    def a11(self) -> float:
        return float(self.A[0][0])

    @property
    def a12(self) -> float:
        return float(self.A[0][1])

    @property
    def a22(self) -> float:
        return float(self.A[1][1])


@dataclass(frozen=True)
class Stimulus:
    """A sum of `Source` fields. The default is the paper's single light at the origin.

    ``S(x) = sum_k g0_k / (1 + eta_k q_k)``, ``q_k = (x - c_k)^T A_k (x - c_k)``.
    """

    sources: tuple[Source, ...] = field(default_factory=lambda: (Source(),))

    def __post_init__(self) -> None:
        if len(self.sources) == 0:
            raise BvphysError("the stimulus needs at least one source")
        object.__setattr__(self, "sources", tuple(self.sources))

    # -- derived values -------------------------------------------------------------
    @property
    def peak(self) -> float:
        """S at the first source's centre (the maximum for a single source), stimulus units."""
        cx, cy = self.sources[0].centre
        return float(self.value(np.array(cx), np.array(cy)))

    @property
    def primary_centre(self) -> tuple[float, float]:
        """Centre of the first source: the target of target seeking."""
        return self.sources[0].centre

    @property
    def is_paper_default(self) -> bool:
        return self == Stimulus()

    # -- field ----------------------------------------------------------------------
    def value(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """S at points ``(x, y)``; any equal shapes."""
        x, y = as_float64(x), as_float64(y)
        out: FloatArray | None = None
        for src in self.sources:
            dx = x - src.centre[0]
            dy = y - src.centre[1]
            q = src.a11 * dx * dx + 2.0 * src.a12 * dx * dy + src.a22 * dy * dy
            term = src.g0 / (1.0 + src.eta * q)
            out = term if out is None else out + term
        assert out is not None
        return out

    def grad(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(dS/dx, dS/dy)`` at ``(x, y)``: ``-2 g0 eta A r / (1 + eta q)^2`` per source."""
        x, y = as_float64(x), as_float64(y)
        gx: Any = 0.0
        gy: Any = 0.0
        for src in self.sources:
            dx = x - src.centre[0]
            dy = y - src.centre[1]
            ax = src.a11 * dx + src.a12 * dy
            ay = src.a12 * dx + src.a22 * dy
            den = 1.0 + src.eta * (dx * ax + dy * ay)
            k = -2.0 * src.g0 * src.eta / (den * den)
            gx = gx + k * ax
            gy = gy + k * ay
        return gx, gy

    def hessian(self, x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(S_xx, S_xy, S_yy)`` at ``(x, y)``.

        Per source: ``H = -2 g0 eta A / u^2 + 8 g0 eta^2 (A r)(A r)^T / u^3``, ``u = 1 + eta q``.
        """
        x, y = as_float64(x), as_float64(y)
        hxx: Any = 0.0
        hxy: Any = 0.0
        hyy: Any = 0.0
        for src in self.sources:
            dx = x - src.centre[0]
            dy = y - src.centre[1]
            ax = src.a11 * dx + src.a12 * dy
            ay = src.a12 * dx + src.a22 * dy
            u = 1.0 + src.eta * (dx * ax + dy * ay)
            k1 = -2.0 * src.g0 * src.eta / (u * u)
            k2 = 8.0 * src.g0 * src.eta**2 / (u * u * u)
            hxx = hxx + k1 * src.a11 + k2 * ax * ax
            hxy = hxy + k1 * src.a12 + k2 * ax * ay
            hyy = hyy + k1 * src.a22 + k2 * ay * ay
        return hxx, hxy, hyy

    def __call__(self, points: FloatArray) -> FloatArray:
        """S at ``points`` of shape ``(..., 2)``."""
        p = as_float64(points)
        return self.value(p[..., 0], p[..., 1])

    def params_array(self) -> FloatArray:
        """Sources packed as ``(K, 7)``: cx, cy, g0, eta, a11, a12, a22 (for compiled kernels)."""
        return np.array(
            [[s.centre[0], s.centre[1], s.g0, s.eta, s.a11, s.a12, s.a22] for s in self.sources],
            dtype=np.float64,
        )

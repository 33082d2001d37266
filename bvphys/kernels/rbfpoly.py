"""The RBF of eq. (6) as a polynomial, for the SIMD kernels (`bvphys.kernels.simd`).

With centres ``c_j = c_0 + j Delta`` (``j = 0 .. N-1``), width ``w``, ``kappa = Delta /
w``, ``z = (s - c_0) / w``, the middle index ``m = (N - 1) / 2`` and ``u = z - m kappa``,

    phi_j(s) = exp(-(z - j kappa)^2 / 2) = p(u) * a_j * E^j,
    p(u) = exp(-u^2 / 2 - m kappa u),   E = exp(kappa u),   a_j = exp(-(j - m)^2 kappa^2 / 2),

(expand the square), so ``F = p(u) P_0(E)`` with ``P_k(E) = sum_j j^k w_j a_j E^j``, and

    F'  = -(p / w) (z P_0 - kappa P_1),
    F'' = (p / w^2) ((z^2 - 1) P_0 - 2 z kappa P_1 + kappa^2 P_2):

two exponentials and a Horner polynomial per reading instead of N exponentials. Horner's
rounding error is bounded by ``2N eps sum_j |w_j phi_j|``, the same bound as the direct
sum. ``P_1`` and ``P_2`` come from ``P_0``'s own coefficients by Horner's scheme with
derivatives (``P_1 = E P_0'``, ``P_2 = E P_0' + E^2 P_0''``), so a vehicle with its own
weights (an `RBFBatch`) loads one row of N coefficients, not three. ``u`` is
clamped to ``|u| <= m kappa + 12``: beyond that every basis function is below ``exp(-72)
= 5e-32``, so the clamp changes F by less than ``2 N max|w_j| e^-72``; inside it no term
overflows or underflows while ``m kappa <= 10`` (checked by `rbf_poly`, else the
scalar kernels run). The polynomial is padded to `NMAX` coefficients (leading
zeros); the kernels run Horner's loop over `SHORT` of them where the controller
has at most that many centres (the paper's 11), else over all `NMAX`, each length
compiled as its own unrolled loop.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from bvphys.kernels.codes import LINE, RBF, form_of, uniform_spacing
from bvphys.kernels.vecmath import FLAGS, vexp

FloatArray = NDArray[np.float64]

#: Most RBF centres the SIMD kernels take (the paper has 11; the frontier's variant 21).
NMAX = 24
#: Horner terms of the short loop, for controllers of at most this many centres.
SHORT = 12
#: Clamp margin of ``u`` beyond the outer centres, in widths (see the module docstring).
ZPAD = 12.0
#: Largest ``m kappa`` for which the polynomial form stays inside double range.
MK_MAX = 10.0
_U0 = np.uint64(0)
_U1 = np.uint64(1)


def simd_form(controller: Any) -> int | None:
    """LINE or RBF where the SIMD kernels' polynomial form represents ``controller``
    (`rbf_poly` is not None), else None; cheap (no coefficients are built)."""
    form = form_of(controller)
    if form != RBF:
        return form
    n = len(controller.centres)
    spacing = uniform_spacing(controller.centres)
    if n > NMAX or spacing is None:
        return None
    return form if 0.5 * (n - 1) * (spacing / controller.width) <= MK_MAX else None


def rbf_poly(controller: Any) -> tuple[int, FloatArray, FloatArray] | None:
    """``(kind, scalars (6,), coefficients (NMAX, R))`` for the SIMD kernels, or None.

    Line: scalars ``[a, s0, 0, 0, 0, 0]``, no coefficients. RBF: scalars ``[c_0, 1/w,
    kappa, m kappa, -(m kappa + ZPAD), m kappa + ZPAD]``; coefficients ``w_j a_j`` of
    ``P_0`` (``P_1``, ``P_2`` follow from them), one column per weight row (R = 1 shared,
    R = B for an `RBFBatch`). None if the centres are not uniform, N > NMAX or
    ``m kappa > MK_MAX``.
    """
    form = simd_form(controller)
    if form == LINE:
        line = np.array([controller.a, controller.s0, 0.0, 0.0, 0.0, 0.0])
        return LINE, line, np.zeros((NMAX, 1))
    if form is None:
        return None
    c = controller.centres_array
    n = c.size
    kappa = uniform_spacing(controller.centres) / controller.width
    m = 0.5 * (n - 1)
    mk = m * kappa
    w = np.atleast_2d(np.asarray(controller.weights, dtype=np.float64))  # (R, N)
    j = np.arange(n, dtype=np.float64)
    a = np.exp(-0.5 * ((j - m) * kappa) ** 2)
    coef = np.zeros((NMAX, w.shape[0]))
    coef[:n] = a[:, None] * w.T
    scal = np.array([c[0], 1.0 / controller.width, kappa, mk, -(mk + ZPAD), mk + ZPAD])
    return RBF, scal, coef


def _rbf_prep(sc: Any, s: float) -> tuple[float, float, float]:
    """``(z, p(u), E)`` of a reading ``s`` (u clamped)."""
    u = min(max((s - sc[0]) * sc[1] - sc[3], sc[4]), sc[5])
    return u + sc[3], vexp(-0.5 * u * u - sc[3] * u), vexp(sc[2] * u)


_rbf_prep = njit(inline="always", **FLAGS)(_rbf_prep)


def horner_terms(coef: FloatArray) -> int:
    """`SHORT` if every column of ``coef (NMAX, R)`` has its nonzero coefficients
    among the first SHORT, else `NMAX`: the Horner loop the kernels run."""
    return SHORT if not np.any(coef[SHORT:]) else NMAX


def _derivs(sc: Any, z: float, p: float, e: float, p0: float, d1: float, d2: float) -> Any:
    """``(F, F', F'')`` from ``z, p(u), E`` and Horner's ``P_0, P_0', P_0''/2`` at E."""
    p1 = e * d1
    p2 = p1 + 2.0 * (e * e) * d2
    kap = sc[2]
    iw = sc[1]
    f1 = -(p * iw) * (z * p0 - kap * p1)
    f2 = (p * iw * iw) * ((z * z - 1.0) * p0 - 2.0 * z * kap * p1 + kap * kap * p2)
    return p * p0, f1, f2


_derivs = njit(inline="always", **FLAGS)(_derivs)


def poly_F012(
    rbf: bool, sc: Any, ca: Any, base: Any, stride: Any, n: int, s: float
) -> tuple[float, float, float]:
    """``(F, F', F'')(s)``, Horner over the first ``n`` coefficients."""
    if not rbf:
        return sc[0] * (sc[1] - s), -sc[0], 0.0
    z, p, e = _rbf_prep(sc, s)
    p0 = ca[base + np.uint64(n - 1) * stride]
    d1 = 0.0
    d2 = 0.0
    for j in range(n - 2, -1, -1):
        d2 = d2 * e + d1
        d1 = d1 * e + p0
        p0 = p0 * e + ca[base + np.uint64(j) * stride]
    return _derivs(sc, z, p, e, p0, d1, d2)


poly_F012 = njit(inline="always", **FLAGS)(poly_F012)


def poly_F2(
    rbf: bool, sc: Any, ca: Any, base: Any, stride: Any, n: int, sl: float, sr: float
) -> tuple[float, float]:
    """``(F(sl), F(sr))``: the two readings' Horner chains side by side, each
    coefficient loaded once (a vehicle's own row is a load per coefficient)."""
    if not rbf:
        return sc[0] * (sc[1] - sl), sc[0] * (sc[1] - sr)
    _, pl, el = _rbf_prep(sc, sl)
    _, pr, er = _rbf_prep(sc, sr)
    a = ca[base + np.uint64(n - 1) * stride]
    b = a
    for j in range(n - 2, -1, -1):
        cj = ca[base + np.uint64(j) * stride]
        a = a * el + cj
        b = b * er + cj
    return pl * a, pr * b


poly_F2 = njit(inline="always", **FLAGS)(poly_F2)


def poly_F2_012(
    rbf: bool,
    sc: Any,
    ca: Any,
    base: Any,
    stride: Any,
    n: int,
    sl: float,
    sr: float,
    sm: float,
) -> tuple[float, float, float, float, float]:
    """``(F(sl), F(sr), F(sm), F'(sm), F''(sm))`` (the sde step): the three Horner
    chains side by side, each coefficient loaded once."""
    if not rbf:
        a = sc[0]
        return a * (sc[1] - sl), a * (sc[1] - sr), a * (sc[1] - sm), -a, 0.0
    _, pl, el = _rbf_prep(sc, sl)
    _, pr, er = _rbf_prep(sc, sr)
    z, p, e = _rbf_prep(sc, sm)
    a = ca[base + np.uint64(n - 1) * stride]
    b = a
    p0 = a
    d1 = 0.0
    d2 = 0.0
    for j in range(n - 2, -1, -1):
        cj = ca[base + np.uint64(j) * stride]
        a = a * el + cj
        b = b * er + cj
        d2 = d2 * e + d1
        d1 = d1 * e + p0
        p0 = p0 * e + cj
    f0, f1, f2 = _derivs(sc, z, p, e, p0, d1, d2)
    return pl * a, pr * b, f0, f1, f2


poly_F2_012 = njit(inline="always", **FLAGS)(poly_F2_012)


def rbf_values(sc: Any, cf: Any, s: Any) -> Any:
    """``(n, 3)``: F, F', F'' of the polynomial form (column 0 of ``cf``) at ``s (n,)``."""
    out = np.empty((s.shape[0], 3))
    cf0 = np.ascontiguousarray(cf[:, 0])
    for i in range(s.shape[0]):
        f0, f1, f2 = poly_F012(True, sc, cf0, _U0, _U1, NMAX, s[i])
        out[i, 0] = f0
        out[i, 1] = f1
        out[i, 2] = f2
    return out


rbf_values = njit(**FLAGS)(rbf_values)

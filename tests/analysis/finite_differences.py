"""Finite-difference references for the moment equations' tests (shared, independent of
the code under test)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def half_curvature(
    f: Callable[[np.ndarray], np.ndarray], n: int, P: np.ndarray, eps: float = 1e-4
) -> np.ndarray:
    """``(1/2) sum_jk d^2 f / dz_j dz_k P_jk`` of ``f(dz)`` (a function of the offset
    ``dz (n,)`` from the point of interest) by four-point second differences with step
    ``eps`` (error O(eps^2))."""
    want = 0.0
    for j in range(n):
        for k in range(n):
            ej, ek = np.zeros(n), np.zeros(n)
            ej[j], ek[k] = eps, eps
            d2 = (f(ej + ek) - f(ej - ek) - f(ek - ej) + f(-ej - ek)) / (4 * eps * eps)
            want = want + 0.5 * d2 * P[j, k]
    return np.asarray(want)

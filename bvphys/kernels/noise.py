"""The step noise inside the kernels: Philox4x32-10 and Box-Muller, one call per vehicle
and step, written so that LLVM vectorises it over the vehicles (SIMD lanes).

The twin of the numpy reference `bvphys.model.philox.step_normals`: the counter
``(t mod 2^32, t div 2^32, column, 0)`` under the run's key, ten rounds of 32 x 32 -> 64
bit products (uint64 arithmetic on values below 2^32, which LLVM turns into AVX-512's
``vpmuludq``; the Weyl key schedule depends on the round only, so it is hoisted out of
the loop over vehicles), the words (0, 1) and (2, 3) as two 53-bit uniforms in (0, 1],
and the pair ``sqrt(-2 ln u1) (cos, sin)(2 pi u2)`` with the polynomial ``vlog`` and
``vsincos`` of `bvphys.kernels.vecmath` (no libm call, no branch). The words agree
with the reference bit for bit; the normals to a few ulp (the reference uses numpy's
log, cos and sin), tested.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from bvphys.kernels.vecmath import FLAGS, vlog, vsincos
from bvphys.model.philox import M0, M1, ROUNDS, W0, W1

_M0, _M1 = np.uint64(int(M0)), np.uint64(int(M1))
_W0, _W1 = np.uint64(int(W0)), np.uint64(int(W1))
_MASK = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)
_S11 = np.uint64(11)
_ULP53 = 2.0**-53
_TWO_PI = 2.0 * math.pi


def philox(c0: Any, c1: Any, c2: Any, c3: Any, k0: Any, k1: Any) -> tuple[Any, Any, Any, Any]:
    """Philox4x32-10 of the counter ``(c0, c1, c2, c3)`` under the key ``(k0, k1)``
    (uint64 holding 32-bit words); the four output words, uint64 below 2^32."""
    for r in range(ROUNDS):
        if r:
            k0 = (k0 + _W0) & _MASK
            k1 = (k1 + _W1) & _MASK
        p0 = _M0 * c0
        p1 = _M1 * c2
        c0, c1, c2, c3 = (
            (p1 >> _S32) ^ c1 ^ k0,
            p1 & _MASK,
            (p0 >> _S32) ^ c3 ^ k1,
            p0 & _MASK,
        )
    return c0, c1, c2, c3


philox = njit(inline="always", **FLAGS)(philox)


def box_muller(w0: Any, w1: Any, w2: Any, w3: Any) -> tuple[float, float]:
    """Two standard normals from four words: uniforms ``((w0 w1) >> 11 + 1) 2^-53`` and
    ``((w2 w3) >> 11 + 1) 2^-53`` in (0, 1], then Box-Muller (cos first)."""
    u1 = float((((w0 << _S32) | w1) >> _S11) + np.uint64(1)) * _ULP53
    u2 = float((((w2 << _S32) | w3) >> _S11) + np.uint64(1)) * _ULP53
    rad = math.sqrt(-2.0 * vlog(u1))
    sn, cs = vsincos(_TWO_PI * u2)
    return rad * cs, rad * sn


box_muller = njit(inline="always", **FLAGS)(box_muller)


def step_pair(t: Any, col: Any, k0: Any, k1: Any) -> tuple[float, float]:
    """The (left, right) normals of vehicle column ``col`` at step ``t`` (uint64) under the
    key ``(k0, k1)``."""
    w0, w1, w2, w3 = philox(t & _MASK, t >> _S32, col & _MASK, np.uint64(0), k0, k1)
    return box_muller(w0, w1, w2, w3)


step_pair = njit(inline="always", **FLAGS)(step_pair)


def step_normals(key: Any, columns: Any, step0: int, steps: int) -> Any:
    """``(steps, B, 2)`` the step noise of ``columns (B,)`` from ``step0`` under ``key
    (2,)``: the compiled twin of `bvphys.model.philox.step_normals` (tests,
    benchmarks; the kernels call `step_pair` in their loop instead)."""
    b = columns.shape[0]
    out = np.empty((steps, b, 2))
    k0 = np.uint64(key[0])
    k1 = np.uint64(key[1])
    for j in range(steps):
        t = np.uint64(step0 + j)
        for i in range(b):
            e0, e1 = step_pair(t, np.uint64(columns[i]), k0, k1)
            out[j, i, 0] = e0
            out[j, i, 1] = e1
    return out


step_normals = njit(**FLAGS)(step_normals)


def lane_normals(keys: Any, steps: Any) -> Any:
    """``(B, 2)`` the step noise of B lanes that each have a run of their own: lane i
    draws column 0 at step ``steps[i]`` under key ``keys[i] (2,)`` (an environment's
    sub-environments, each one ``simulate`` run; the same calls as `step_normals`)."""
    b = keys.shape[0]
    out = np.empty((b, 2))
    for i in range(b):
        e0, e1 = step_pair(
            np.uint64(steps[i]), np.uint64(0), np.uint64(keys[i, 0]), np.uint64(keys[i, 1])
        )
        out[i, 0] = e0
        out[i, 1] = e1
    return out


lane_normals = njit(**FLAGS)(lane_normals)


def philox_words(counters: Any, keys: Any) -> Any:
    """``(n, 4)`` uint32 words of Philox4x32-10 for ``counters (n, 4)`` and ``keys (n,
    2)`` (uint32): the compiled twin of `bvphys.model.philox.philox4x32`, for the
    small batches where numpy's per-call overhead dominates (an environment resetting a
    few sub-environments draws every step)."""
    n = counters.shape[0]
    out = np.empty((n, 4), dtype=np.uint32)
    for i in range(n):
        w = philox(
            np.uint64(counters[i, 0]),
            np.uint64(counters[i, 1]),
            np.uint64(counters[i, 2]),
            np.uint64(counters[i, 3]),
            np.uint64(keys[i, 0]),
            np.uint64(keys[i, 1]),
        )
        for j in range(4):
            out[i, j] = np.uint32(w[j])
    return out


philox_words = njit(cache=True)(philox_words)

"""Philox4x32-10 compiled: the twin of the numpy reference :func:`bvphys.model.philox.
philox4x32` (integer arithmetic, so the two agree bit for bit; tested), for the small
batches where numpy's per-call overhead dominates (an environment resetting a few
sub-environments draws every step)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from bvphys.model.philox import M0, M1, ROUNDS, W0, W1

_M0, _M1 = int(M0), int(M1)
_W0, _W1 = int(W0), int(W1)
_MASK = 0xFFFFFFFF


@njit(cache=True)
def philox_words(counters: Any, keys: Any) -> Any:
    """``(n, 4)`` uint32 words of Philox4x32-10 for ``counters (n, 4)`` and ``keys (n,
    2)`` (uint32)."""
    n = counters.shape[0]
    out = np.empty((n, 4), dtype=np.uint32)
    for i in range(n):
        c0 = np.uint64(counters[i, 0])
        c1 = np.uint64(counters[i, 1])
        c2 = np.uint64(counters[i, 2])
        c3 = np.uint64(counters[i, 3])
        k0 = np.uint64(keys[i, 0])
        k1 = np.uint64(keys[i, 1])
        for r in range(ROUNDS):
            if r:
                k0 = (k0 + np.uint64(_W0)) & np.uint64(_MASK)
                k1 = (k1 + np.uint64(_W1)) & np.uint64(_MASK)
            p0 = np.uint64(_M0) * c0
            p1 = np.uint64(_M1) * c2
            n0 = (p1 >> np.uint64(32)) ^ c1 ^ k0
            n1 = p1 & np.uint64(_MASK)
            n2 = (p0 >> np.uint64(32)) ^ c3 ^ k1
            n3 = p0 & np.uint64(_MASK)
            c0, c1, c2, c3 = n0, n1, n2, n3
        out[i, 0] = np.uint32(c0)
        out[i, 1] = np.uint32(c1)
        out[i, 2] = np.uint32(c2)
        out[i, 3] = np.uint32(c3)
    return out

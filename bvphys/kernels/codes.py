"""Codes the compiled kernels use to tell controller kinds apart (one definition), and
the condition an RBF must meet to run compiled."""

from __future__ import annotations

import functools

import numpy as np

#: ``F(s) = a (s0 - s)``.
LINE = 0
#: The RBF network of eq. (6) with equally spaced centres.
RBF = 1


@functools.lru_cache(maxsize=256)
def uniform_spacing(centres: tuple[float, ...]) -> float | None:
    """The spacing of ``centres`` if they are at least two, increasing and evenly spaced
    (to 1e-12), else None: the kernels' condition on an RBF (cached: a trainer asks
    it for the same centres every iteration)."""
    c = np.asarray(centres, dtype=np.float64)
    if c.size < 2:
        return None
    d = np.diff(c)
    if not np.allclose(d, d[0], rtol=1e-12, atol=1e-12) or d[0] <= 0:
        return None
    return float(d[0])

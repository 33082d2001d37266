"""Smoothing of noisy learning curves (for the history plots)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def smooth(values: FloatArray, window: int) -> FloatArray:
    """A trailing moving average of ``values (n,)`` over ``window`` entries (fewer at the
    start); returns ``(n,)``."""
    if values.size == 0:
        return values
    window = max(1, min(window, values.size))
    c = np.cumsum(np.insert(values, 0, 0.0))
    out = np.empty_like(values)
    out[window - 1 :] = (c[window:] - c[:-window]) / window
    for i in range(window - 1):
        out[i] = c[i + 1] / (i + 1)
    return out

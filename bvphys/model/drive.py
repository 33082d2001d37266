"""The differential drive of vehicle 3a as a unicycle (MODEL.md).

Wheels ``(v_l, v_r)`` at ``+-d/2`` on the lateral axis give the forward speed
``v = (v_l + v_r) / 2`` (speed units) and the turn rate ``omega = (v_r - v_l) / d``
(rad per time unit, counter-clockwise positive).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def unicycle_step(poses: FloatArray, wheels: FloatArray, wheelbase: float, h: float) -> FloatArray:
    """Explicit Euler step of the unicycle with wheel speeds ``(B, 2)``; returns ``(B, 3)``."""
    x, y, th = poses[:, 0], poses[:, 1], poses[:, 2]
    v = 0.5 * (wheels[:, 0] + wheels[:, 1])
    omega = (wheels[:, 1] - wheels[:, 0]) / wheelbase
    new = np.empty_like(poses)
    new[:, 0] = x + v * np.cos(th) * h
    new[:, 1] = y + v * np.sin(th) * h
    new[:, 2] = th + omega * h
    return new

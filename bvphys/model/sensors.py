"""Sensor geometry and the noisy readings of eqs. (1)-(2).

Convention (MODEL.md): pose ``(x, y, theta)``, heading ``e_h = (cos theta, sin theta)``,
left normal ``e_p = (-sin theta, cos theta)``. The left sensor sits at
``x + (delta/2) e_p``, the right one at ``x - (delta/2) e_p``.

Noise: white Gaussian of intensity ``sigma(s) = sigma * g(s)`` on each sensor,
independent left and right. Discretised with step ``h`` the reading is

    s_i = S(x_i) + sigma(S(x_i)) * eps_i / sqrt(h),   eps_i ~ N(0, 1),

so that the displacement noise scales like ``sigma sqrt(h)``, i.e. the Wiener
increment ``dW_i = sqrt(h) eps_i`` of eq. (5).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from bvphys.model.floats import as_float64
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.stimulus import Stimulus

FloatArray = NDArray[np.float64]


def sensor_positions(
    x: FloatArray, y: FloatArray, theta: FloatArray, delta: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(x_l, y_l, x_r, y_r)`` of the two sensors; each the shape of ``x`` (length units)."""
    x, y, theta = as_float64(x), as_float64(y), as_float64(theta)
    half = 0.5 * delta
    c = np.cos(theta)
    s = np.sin(theta)
    return x - half * s, y + half * c, x + half * s, y - half * c


def true_readings(stimulus: Stimulus, poses: FloatArray, delta: float) -> FloatArray:
    """Noise-free readings ``(S(x_l), S(x_r))`` for poses ``(..., 3)``; returns ``(..., 2)``."""
    xl, yl, xr, yr = sensor_positions(poses[..., 0], poses[..., 1], poses[..., 2], delta)
    return np.stack([stimulus.value(xl, yl), stimulus.value(xr, yr)], axis=-1)


def add_noise(
    s_true: FloatArray,
    sigma: FloatArray | float,
    noise: NoiseParams,
    eps: FloatArray,
    h: float,
) -> FloatArray:
    """Noisy readings ``s + sigma * g(s) * eps / sqrt(h)``.

    Args:
        s_true: true readings, ``(B, 2)`` (stimulus units).
        sigma: noise intensity per vehicle, scalar or ``(B,)``.
        noise: the form ``g(s)``.
        eps: standard normals ``(B, 2)``.
        h: time step.
    """
    sig = as_float64(sigma)
    if sig.ndim == 1:
        sig = sig[:, None]
    return s_true + (sig / np.sqrt(h)) * noise.shape(s_true) * eps


def noisy_readings(
    stimulus: Stimulus,
    vehicle: VehicleParams,
    noise: NoiseParams,
    sigma: FloatArray | float,
    poses: FloatArray,
    eps: FloatArray,
    h: float,
) -> FloatArray:
    """The two noisy readings ``(B, 2)`` (left, right) at poses ``(B, 3)`` (eqs. 1-2)."""
    return add_noise(true_readings(stimulus, poses, vehicle.delta), sigma, noise, eps, h)

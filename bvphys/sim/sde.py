"""The ``sde`` backend: Euler–Maruyama for the closed-loop SDE of eqs. (3)-(5).

:func:`em_step` / :func:`euler_maruyama` integrate any ``dy = f dt + G dW`` given as
batch-first coefficients ``f (B, D)``, ``G (B, D, M)`` (torchsde's convention);
:func:`sde_step` is one step of the vehicle's SDE with the coefficients of
:func:`bvphys.model.sde.vehicle_coefficients` and ``dW = sqrt(h) eps``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from bvphys.model.controllers import Controller
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.sde import no_backward, vehicle_coefficients
from bvphys.model.stimulus import Stimulus

FloatArray = NDArray[np.float64]

#: ``coefficients(t, y) -> (f (B, D), G (B, D, M))``.
Coefficients = Callable[[float, FloatArray], tuple[FloatArray, FloatArray]]
#: ``constrain(y, dy) -> dy``: an optional projection of the increment.
Constrain = Callable[[FloatArray, FloatArray], FloatArray]


def em_step(
    y: FloatArray,
    f: FloatArray,
    G: FloatArray,
    dW: FloatArray,
    h: float,
    constrain: Constrain | None = None,
) -> FloatArray:
    """One Euler–Maruyama step: ``y + f h + G dW`` (then ``constrain``)."""
    dy = f * h + np.einsum("bdm,bm->bd", G, dW)
    if constrain is not None:
        dy = constrain(y, dy)
    return y + dy


def euler_maruyama(
    coefficients: Coefficients,
    y0: FloatArray,
    h: float,
    n_steps: int,
    rng: np.random.Generator,
    constrain: Constrain | None = None,
) -> FloatArray:
    """Integrate ``dy = f(t, y) dt + G(t, y) dW`` from ``y0 (B, D)``.

    ``dW = sqrt(h) * eps`` with ``eps`` drawn from ``rng`` as ``(B, M)`` per step.
    Returns the batch-first path ``(T+1, B, D)``, ``T = n_steps``.
    """
    y = np.array(y0, dtype=float)
    out = np.empty((n_steps + 1,) + y.shape)
    out[0] = y
    sqrt_h = np.sqrt(h)
    for k in range(n_steps):
        f, G = coefficients(k * h, y)
        y = em_step(y, f, G, sqrt_h * rng.standard_normal((y.shape[0], G.shape[-1])), h, constrain)
        out[k + 1] = y
    return out


def sde_step(
    stimulus: Stimulus,
    controller: Controller,
    vehicle: VehicleParams,
    noise: NoiseParams,
    sigma: FloatArray | float,
    poses: FloatArray,
    eps: FloatArray,
    h: float,
) -> FloatArray:
    """One Euler–Maruyama step of eq. (5) with ``dW = sqrt(h) eps``; returns ``(B, 3)``."""
    f, G = vehicle_coefficients(stimulus, controller, vehicle, noise, sigma, poses)
    return em_step(poses, f, G, np.sqrt(h) * eps, h, no_backward if vehicle.clip_wheels else None)

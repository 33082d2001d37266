"""The coefficients of the closed-loop SDE of vehicle 3a, eqs. (3)-(5).

State ``y = (x, y, theta)``; noise ``dW = (dW_l, dW_r)``, independent Wiener increments
of the left and right sensors (``dW_i = sqrt(h) eps_i``). With ``F = F(S(x))``,
``g_p = grad S . e_p`` (e_p the left normal) and ``sigma = sigma(S(x))``:

    D1 = (delta^2 / 4) F'' sigma g_p^2 + F' sigma                      (eq. 4)
    D2 = (delta / 2) g_p (F' sigma' + F'' sigma)                       (eq. 4)
    D+ = D1 + D2,  D- = D1 - D2

    dx     = F cos(theta) dt + (1/2)(D+ dW_l + D- dW_r) cos(theta)     (eq. 5)
    dy     = F sin(theta) dt + (1/2)(D+ dW_l + D- dW_r) sin(theta)
    dtheta = -(delta/d) F' g_p dt + (1/d)(-D+ dW_l + D- dW_r)

so the drift is ``f (B, 3)`` and the diffusion ``G (B, 3, 2)`` with columns for
``(dW_l, dW_r)``. The forward displacement ``v h`` is clipped at 0 like the wheels
(MODEL.md): the vehicle never moves backwards (`no_backward`). The solver and the
backend's step are in `bvphys.sim.sde`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.floats import as_float64
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.protocol import ConnectionFunction, wiring
from bvphys.model.stimulus import Stimulus

FloatArray = NDArray[np.float64]


def vehicle_coefficients(
    stimulus: Stimulus,
    controller: ConnectionFunction,
    vehicle: VehicleParams,
    noise: NoiseParams,
    sigma: FloatArray | float,
    poses: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Drift ``f (B, 3)`` and diffusion ``G (B, 3, 2)`` of eq. (5) at poses ``(B, 3)``.

    ``sigma`` is the noise intensity, scalar or per vehicle ``(B,)``. Eq. (5) is derived
    for ipsilateral wiring (the paper's vehicle 3a): a contralateral controller is
    refused.
    """
    if wiring(controller) != "ipsilateral":
        raise BvphysError(
            "eqs. (3)-(5) describe ipsilateral wiring (vehicle 3a); simulate a contralateral "
            "vehicle with the kinematic or physics backend"
        )
    poses = as_float64(poses)
    x, y, th = poses[:, 0], poses[:, 1], poses[:, 2]
    c, s = np.cos(th), np.sin(th)
    S = stimulus.value(x, y)
    gx, gy = stimulus.grad(x, y)
    gp = -s * gx + c * gy
    F, F1, F2 = controller.F(S), controller.dF(S), controller.d2F(S)
    sig = as_float64(sigma) * noise.shape(S)
    dsig = as_float64(sigma) * noise.dshape(S)
    delta, d = vehicle.delta, vehicle.wheelbase
    D1 = 0.25 * delta**2 * F2 * sig * gp * gp + F1 * sig
    D2 = 0.5 * delta * gp * (F1 * dsig + F2 * sig)
    Dp, Dm = D1 + D2, D1 - D2
    f = np.stack([F * c, F * s, -(delta / d) * F1 * gp], axis=1)
    G = np.empty(poses.shape + (2,))
    G[:, 0, 0], G[:, 0, 1] = 0.5 * Dp * c, 0.5 * Dm * c
    G[:, 1, 0], G[:, 1, 1] = 0.5 * Dp * s, 0.5 * Dm * s
    G[:, 2, 0], G[:, 2, 1] = -Dp / d, Dm / d
    return f, G


def no_backward(y: FloatArray, dy: FloatArray) -> FloatArray:
    """Clip the forward displacement ``(dx, dy) . e_h`` at 0 (the vehicle never reverses)."""
    along = dy[:, 0] * np.cos(y[:, 2]) + dy[:, 1] * np.sin(y[:, 2])
    back = along < 0
    if np.any(back):
        dy = dy.copy()
        dy[back, 0] = 0.0
        dy[back, 1] = 0.0
    return dy

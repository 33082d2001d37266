"""Mean and covariance of ``(x, y, theta)`` from the linear-noise approximation of eq. (5).

Linearising the closed-loop SDE about its mean ``m(t)`` (MODEL.md):

    dm/dt = f(m),    dP/dt = J P + P J^T + G G^T,

``f`` the drift and ``G (3, 2)`` the diffusion of `bvphys.model.sde.vehicle_coefficients`,
``J = df/dy`` its Jacobian (analytic, below). Two integrators:

* ``method="ode"`` — the continuous equations with `scipy.integrate.solve_ivp`
  (RK45, tight tolerances), sampled every ``h``. At sigma = 0 the mean is the noise-free
  trajectory, the red dashed line of Fig. 4.
* ``method="discrete"`` — the same approximation of the Euler–Maruyama scheme with step
  ``h``: ``m' = m + f h``, ``P' = (I + J h) P (I + J h)^T + G G^T h``. It has exactly the
  discretisation of the ``sde`` and ``kinematic`` backends, so ensembles can be held
  against it within their sampling error alone; as ``h -> 0`` it tends to the ODE.

The clipping of backward motion is not part of the approximation (it never binds while
the linearisation holds). Shapes: ``times (T+1,)``, ``mean (T+1, 3)``, ``cov (T+1, 3, 3)``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.floats import as_float64
from bvphys.model.params import steps_for
from bvphys.model.protocol import ConnectionFunction
from bvphys.model.sde import vehicle_coefficients
from bvphys.sim.rollout import World

FloatArray = NDArray[np.float64]


class Moments(NamedTuple):
    """What `moments` returns (a named tuple: ``times, mean, cov = moments(...)`` works):
    ``times (T+1,)`` on the grid ``k h``, the pose's ``mean (T+1, 3)`` and ``cov (T+1, 3,
    3)``."""

    times: FloatArray
    mean: FloatArray
    cov: FloatArray


def drift_jacobian(world: World, controller: ConnectionFunction, pose: FloatArray) -> FloatArray:
    """``J = df/d(x, y, theta)`` of the drift of eq. (5) at ``pose (3,)``; returns ``(3, 3)``."""
    x, y, th = (as_float64(v) for v in pose)
    stim = world.stimulus
    delta, d = world.vehicle.delta, world.vehicle.wheelbase
    c, s = np.cos(th), np.sin(th)
    S = stim.value(x, y)
    sx, sy = stim.grad(x, y)
    hxx, hxy, hyy = stim.hessian(x, y)
    F, F1, F2 = (float(v) for v in (controller.F(S), controller.dF(S), controller.d2F(S)))
    gp = -s * sx + c * sy
    gh = c * sx + s * sy
    k = -delta / d
    return np.array(
        [
            [F1 * sx * c, F1 * sy * c, -F * s],
            [F1 * sx * s, F1 * sy * s, F * c],
            [
                k * (F2 * sx * gp + F1 * (-s * hxx + c * hxy)),
                k * (F2 * sy * gp + F1 * (-s * hxy + c * hyy)),
                k * F1 * (-gh),
            ],
        ],
        dtype=float,
    )


def drift_curvature(
    world: World, controller: ConnectionFunction, pose: FloatArray, P: FloatArray, eps: float = 1e-5
) -> FloatArray:
    """``(1/2) sum_jk d^2 f_i / dy_j dy_k P_jk`` (3,): the second-order correction of the
    mean, from central differences of the analytic Jacobian (error O(eps^2))."""
    out = np.zeros(3)
    for k in range(3):
        e = np.zeros(3)
        e[k] = eps
        dJ = (
            drift_jacobian(world, controller, pose + e)
            - drift_jacobian(world, controller, pose - e)
        ) / (2 * eps)
        out += 0.5 * dJ @ P[:, k]  # dJ[i, j] = d^2 f_i / dy_j dy_k
    return out


def _fG(
    world: World, controller: ConnectionFunction, sigma: float, m: FloatArray
) -> tuple[FloatArray, FloatArray]:
    f, G = vehicle_coefficients(
        world.stimulus, controller, world.vehicle, world.noise, sigma, m[None, :]
    )
    return f[0], G[0]


def solve_moment_ode(
    rhs: Callable[[float, FloatArray], FloatArray],
    m0: FloatArray,
    P0: FloatArray,
    times: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Integrate ``d(m, vec P)/dt = rhs(t, z)`` from ``(m0 (D,), P0 (D, D))`` with RK45
    (rtol 1e-9, atol 1e-12), sampled at ``times``; returns ``mean (T, D)`` and the
    symmetrised ``cov (T, D, D)``."""
    d = m0.size
    from scipy.integrate import solve_ivp  # lazily: ~0.35 s at every CLI start

    sol = solve_ivp(
        rhs,
        (0.0, float(times[-1])),
        np.concatenate([m0, P0.ravel()]),
        t_eval=times,
        rtol=1e-9,
        atol=1e-12,
        method="RK45",
    )
    if not sol.success:
        raise RuntimeError(f"moment equations failed: {sol.message}")
    z = sol.y.T
    cov = z[:, d:].reshape(-1, d, d)
    return z[:, :d].copy(), 0.5 * (cov + cov.transpose(0, 2, 1))


def moments(
    world: World,
    controller: ConnectionFunction,
    pose0: FloatArray,
    sigma: float,
    t_f: float,
    h: float,
    method: str = "discrete",
    cov0: FloatArray | None = None,
    order: int = 1,
) -> Moments:
    """Mean and covariance of the pose from ``pose0 (3,)`` (covariance ``cov0``, default 0).

    ``order=1`` is the linear-noise approximation. ``order=2`` adds the curvature
    correction ``(1/2) tr(d^2 f P)`` to the mean (a second-order, Gaussian-closure mean):
    on the paper's axis start the mean of x is a second-order effect
    (``E cos(theta) ~ 1 - P_theta_theta / 2``) that the linear approximation misses.

    Returns `Moments`: ``times (T+1,)`` on the grid ``k h``, ``mean (T+1, 3)``,
    ``cov (T+1, 3, 3)``.
    """
    if not sigma >= 0:  # NaN too
        raise BvphysError(f"sigma must be >= 0, got {sigma}")
    if order not in (1, 2):
        raise BvphysError(f"order must be 1 or 2, got {order}")
    if not h > 0 or not t_f > 0:
        raise BvphysError("h and t_f must be > 0")
    n = steps_for(t_f, h)
    times = np.arange(n + 1, dtype=np.float64) * h
    m0 = as_float64(pose0).reshape(3)
    P0 = np.zeros((3, 3)) if cov0 is None else as_float64(cov0)
    if method == "discrete":
        mean = np.empty((n + 1, 3))
        cov = np.empty((n + 1, 3, 3))
        mean[0], cov[0] = m0, P0
        eye = np.eye(3)
        for k in range(n):
            f, G = _fG(world, controller, sigma, mean[k])
            A = eye + h * drift_jacobian(world, controller, mean[k])
            if order == 2:
                f = f + drift_curvature(world, controller, mean[k], cov[k])
            mean[k + 1] = mean[k] + h * f
            cov[k + 1] = A @ cov[k] @ A.T + h * (G @ G.T)
        return Moments(times, mean, cov)
    if method == "ode":

        def rhs(t: float, z: FloatArray) -> FloatArray:
            m, P = z[:3], z[3:].reshape(3, 3)
            f, G = _fG(world, controller, sigma, m)
            J = drift_jacobian(world, controller, m)
            if order == 2:
                f = f + drift_curvature(world, controller, m, P)
            dP = J @ P + P @ J.T + G @ G.T
            return np.concatenate([f, dP.ravel()])

        return Moments(times, *solve_moment_ode(rhs, m0, P0, times))
    raise BvphysError(f"method must be discrete or ode, got {method!r}")

"""Moments of the 5-D SDE of a vehicle with a sensor filter (beyond the paper).

State ``z = (x, y, theta, q_l, q_r)``: the pose and the two filtered readings
(`bvphys.sim.sde`):

    dx = v cos(theta) dt,  dy = v sin(theta) dt,  dtheta = omega dt,
    dq_i = (S(x_i) - q_i) / tau dt + sigma g(S(x_i)) / tau dW_i,

``v = (F(q_l) + F(q_r)) / 2``, ``omega = (F(q_r) - F(q_l)) / d``, sensors at
``x -+ (delta / 2) e_p``. Linearised about the mean ``m`` (the linear-noise approximation),
the mean follows the drift and the covariance ``P (5, 5)`` the Jacobian ``J = df/dz``:

* ``method="discrete"`` follows the backends' split step exactly: first the q-rows
  (``m1 = m + h f_q(m)``, ``P1 = A1 P A1^T + h G G^T``, ``A1 = I + h J_q(m)``), then the
  pose rows with the new q (``m' = m1 + h f_x(m1)``, ``P' = A2 P1 A2^T``,
  ``A2 = I + h J_x(m1)``), so an ensemble of the kinematic or sde backend can be held
  against it within its sampling error alone;
* ``method="ode"``: ``dm/dt = f(m)``, ``dP/dt = J P + P J^T + G G^T``.

The filter starts settled: ``q`` has the true readings as mean and the filter's
stationary variance ``sigma^2 g^2 K / ((2 - K) h)`` (discrete) or ``sigma^2 g^2 / (2 tau)``
(ode), ``K = h / tau``. Shapes: ``times (T+1,)``, ``mean (T+1, 5)``, ``cov (T+1, 5, 5)``.
Clipping of backward motion is not modelled (it never binds while the linearisation
holds). Needs ``tau > h``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from bvphys.analysis.moments import solve_moment_ode
from bvphys.errors import BvphysError
from bvphys.model.floats import as_float64
from bvphys.model.params import steps_for
from bvphys.model.protocol import ConnectionFunction
from bvphys.model.sensors import sensor_positions
from bvphys.model.world import World

FloatArray = NDArray[np.float64]
POSE, Q = slice(0, 3), slice(3, 5)


def drift(world: World, controller: ConnectionFunction, tau: float, z: FloatArray) -> FloatArray:
    """``f(z)`` ``(5,)`` of the 5-D SDE at ``z (5,)``."""
    x, y, th, ql, qr = z
    d, delta = world.vehicle.wheelbase, world.vehicle.delta
    fl, fr = (float(v) for v in controller.F(np.array([ql, qr])))
    v, om = 0.5 * (fl + fr), (fr - fl) / d
    xl, yl, xr, yr = sensor_positions(x, y, th, delta)
    sl, sr = world.stimulus.value(xl, yl), world.stimulus.value(xr, yr)
    return np.array(
        [v * np.cos(th), v * np.sin(th), om, (float(sl) - ql) / tau, (float(sr) - qr) / tau]
    )


def diffusion(world: World, sigma: float, tau: float, z: FloatArray) -> FloatArray:
    """``G(z)`` ``(5, 2)``: ``sigma g(S(x_i)) / tau`` on the q-rows."""
    xl, yl, xr, yr = sensor_positions(z[0], z[1], z[2], world.vehicle.delta)
    s = np.array([world.stimulus.value(xl, yl), world.stimulus.value(xr, yr)], dtype=float)
    G = np.zeros((5, 2))
    G[3, 0], G[4, 1] = sigma * world.noise.shape(s) / tau
    return G


def jacobian(world: World, controller: ConnectionFunction, tau: float, z: FloatArray) -> FloatArray:
    """``J = df/dz`` ``(5, 5)`` at ``z (5,)`` (analytic)."""
    x, y, th, ql, qr = z
    d, half = world.vehicle.wheelbase, 0.5 * world.vehicle.delta
    q = np.array([ql, qr])
    F, F1 = controller.F(q), controller.dF(q)
    v = 0.5 * (F[0] + F[1])
    c, s = np.cos(th), np.sin(th)
    xl, yl, xr, yr = sensor_positions(x, y, th, 2 * half)
    gl = world.stimulus.grad(xl, yl)
    gr = world.stimulus.grad(xr, yr)
    J = np.zeros((5, 5))
    J[0, 2], J[0, 3], J[0, 4] = -v * s, 0.5 * F1[0] * c, 0.5 * F1[1] * c
    J[1, 2], J[1, 3], J[1, 4] = v * c, 0.5 * F1[0] * s, 0.5 * F1[1] * s
    J[2, 3], J[2, 4] = -F1[0] / d, F1[1] / d
    # d x_l / d theta = (-half cos, -half sin); d x_r / d theta = (half cos, half sin)
    J[3, 0], J[3, 1], J[3, 2] = gl[0] / tau, gl[1] / tau, -half * (gl[0] * c + gl[1] * s) / tau
    J[4, 0], J[4, 1], J[4, 2] = gr[0] / tau, gr[1] / tau, half * (gr[0] * c + gr[1] * s) / tau
    J[3, 3] = J[4, 4] = -1.0 / tau
    return J


def curvature(
    world: World, controller: ConnectionFunction, tau: float, z: FloatArray, P: FloatArray
) -> FloatArray:
    """``(1/2) sum_jk d^2 f_i / dz_j dz_k P_jk`` ``(5,)``: the second-order correction of
    the mean, from central differences of the analytic Jacobian (error O(1e-10))."""
    out = np.zeros(5)
    eps = 1e-5
    for k in range(5):
        e = np.zeros(5)
        e[k] = eps
        dJ = jacobian(world, controller, tau, z + e) - jacobian(world, controller, tau, z - e)
        out += 0.5 * (dJ / (2 * eps)) @ P[:, k]
    return out


def filtered_moments(
    world: World,
    controller: ConnectionFunction,
    pose0: FloatArray,
    sigma: float,
    tau: float,
    t_f: float,
    h: float,
    method: str = "discrete",
    order: int = 2,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Mean and covariance of ``(x, y, theta, q_l, q_r)`` from ``pose0 (3,)`` with a
    settled filter of time constant ``tau`` (seconds); see the module docstring.
    ``order=2`` (default) adds the curvature correction `curvature` to the mean
    (Gaussian closure): the x mean of a vehicle whose heading spreads is a second-order
    effect (``E cos(theta) ~ 1 - P_theta_theta / 2``).

    Returns ``(times (T+1,), mean (T+1, 5), cov (T+1, 5, 5))`` on the grid ``k h``.
    """
    if not sigma >= 0:
        raise BvphysError(f"sigma must be >= 0, got {sigma}")
    if order not in (1, 2):
        raise BvphysError(f"order must be 1 or 2, got {order}")
    if not (h > 0 and t_f > 0 and tau > h):
        raise BvphysError("need h > 0, t_f > 0 and tau > h (a filter that filters)")
    n = steps_for(t_f, h)
    times = np.arange(n + 1, dtype=np.float64) * h
    p0 = as_float64(pose0).reshape(3)
    xl, yl, xr, yr = sensor_positions(p0[0], p0[1], p0[2], world.vehicle.delta)
    s0 = np.array([world.stimulus.value(xl, yl), world.stimulus.value(xr, yr)], dtype=float)
    m0 = np.concatenate([p0, s0])
    g2 = world.noise.shape(s0) ** 2
    k = h / tau
    P0 = np.zeros((5, 5))
    if method == "discrete":
        P0[3, 3], P0[4, 4] = sigma**2 * g2 * k / ((2.0 - k) * h)
        mean, cov = np.empty((n + 1, 5)), np.empty((n + 1, 5, 5))
        mean[0], cov[0] = m0, P0
        eye = np.eye(5)
        for i in range(n):
            m, P = mean[i], cov[i]
            A1 = eye.copy()
            A1[Q] += h * jacobian(world, controller, tau, m)[Q]
            G = diffusion(world, sigma, tau, m)
            f = drift(world, controller, tau, m)
            if order == 2:
                f = f + curvature(world, controller, tau, m, P)
            m1 = m.copy()
            m1[Q] += h * f[Q]
            P1 = A1 @ P @ A1.T + h * (G @ G.T)
            A2 = eye.copy()
            A2[POSE] += h * jacobian(world, controller, tau, m1)[POSE]
            f1 = drift(world, controller, tau, m1)
            if order == 2:
                f1 = f1 + curvature(world, controller, tau, m1, P1)
            mean[i + 1] = m1
            mean[i + 1, POSE] += h * f1[POSE]
            cov[i + 1] = A2 @ P1 @ A2.T
        return times, mean, cov
    if method == "ode":
        P0[3, 3], P0[4, 4] = sigma**2 * g2 / (2.0 * tau)

        def rhs(t: float, zz: FloatArray) -> FloatArray:
            m, P = zz[:5], zz[5:].reshape(5, 5)
            J = jacobian(world, controller, tau, m)
            G = diffusion(world, sigma, tau, m)
            dP = J @ P + P @ J.T + G @ G.T
            f = drift(world, controller, tau, m)
            if order == 2:
                f = f + curvature(world, controller, tau, m, P)
            return np.concatenate([f, dP.ravel()])

        return (times, *solve_moment_ode(rhs, m0, P0, times))
    raise BvphysError(f"method must be discrete or ode, got {method!r}")

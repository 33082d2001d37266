import numpy as np
import pytest

from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.sde import vehicle_coefficients
from bvphys.model.stimulus import Stimulus
from bvphys.model.world import World
from bvphys.sim.kinematic import kinematic_step
from bvphys.sim.sde import euler_maruyama, sde_step

THETA, S, X0, T = 1.0, 0.5, 1.0, 1.0


def ou(t, y):
    return -THETA * y, np.full(y.shape + (1,), S)


def test_euler_maruyama_shapes_and_determinism():
    y0 = np.zeros((5, 1))
    a = euler_maruyama(ou, y0, 0.1, 10, np.random.default_rng(3))
    b = euler_maruyama(ou, y0, 0.1, 10, np.random.default_rng(3))
    assert a.shape == (11, 5, 1)
    np.testing.assert_array_equal(a, b)


def test_ou_weak_mean_and_variance():
    """Ornstein-Uhlenbeck dX = -theta X dt + s dW from X0 = 1 to T = 1 with h = 0.01.

    Exact: mean X0 e^-T, variance s^2 (1 - e^-2T) / (2 theta). EM's weak bias is O(h)
    (about 0.002 in the mean here), the sampling SE with n = 100000 is 0.001; we allow
    4 SE + the bias bound h."""
    n, h = 100_000, 0.01
    paths = euler_maruyama(ou, np.full((n, 1), X0), h, int(T / h), np.random.default_rng(11))
    xt = paths[-1, :, 0]
    mean = X0 * np.exp(-THETA * T)
    var = S**2 * (1 - np.exp(-2 * THETA * T)) / (2 * THETA)
    se_mean = np.sqrt(var / n)
    se_var = var * np.sqrt(2 / (n - 1))
    assert abs(xt.mean() - mean) < 4 * se_mean + h
    assert abs(xt.var(ddof=1) - var) < 4 * se_var + h


def test_ou_weak_order_is_one():
    """Measured weak order of convergence of the mean: error(h) ~ C h. Errors at h = 0.2,
    0.1, 0.05 are about 0.04, 0.019, 0.0094; n = 400000 gives a sampling SE of 0.0005,
    so the fitted slope is within 0.15 of 1."""
    n = 400_000
    errs = []
    hs = [0.2, 0.1, 0.05]
    for i, h in enumerate(hs):
        paths = euler_maruyama(
            ou, np.full((n, 1), X0), h, int(round(T / h)), np.random.default_rng(100 + i)
        )
        errs.append(abs(paths[-1, :, 0].mean() - X0 * np.exp(-T)))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert slope == pytest.approx(1.0, abs=0.15)


def test_sde_matches_kinematic_step_for_the_naive_line():
    """For F = 4 - s and constant sigma, D2 = 0 and D1 = -sigma, so eq. (5) and the
    kinematic step share their noise terms exactly; their drifts differ only by the
    O(delta^2) sensor-offset terms."""
    rng = np.random.default_rng(5)
    b = 200
    poses = np.column_stack(
        [rng.uniform(-2.5, -0.5, b), rng.uniform(-1, 1, b), rng.uniform(-0.5, 0.5, b)]
    )
    eps = rng.standard_normal((b, 2))
    args = (Stimulus(), LinearController(), VehicleParams(), NoiseParams(), 0.02)
    kin, *_ = kinematic_step(World(args[0], args[2], args[3]), args[1], args[4], poses, eps, 0.05)
    sde = sde_step(*args, poses, eps, 0.05)
    np.testing.assert_allclose(sde, kin, atol=2e-3)


def test_sde_drift_matches_small_step_kinematics():
    """At sigma = 0 the drift is the kinematic velocity with the sensors' Taylor expansion:
    f = lim (kinematic displacement)/h up to O(delta^2), checked with tiny delta."""
    ctrl = RBFController.fit_line().with_weights(
        RBFController.fit_line().weights_array + np.linspace(-0.3, 0.3, 11)
    )
    veh = VehicleParams(delta=1e-3, wheelbase=0.045)
    poses = np.array([[-1.5, 0.7, 0.2], [1.0, -1.0, 2.5]])
    f, _ = vehicle_coefficients(Stimulus(), ctrl, veh, NoiseParams(), 0.0, poses)
    h = 1e-6
    kin, *_ = kinematic_step(
        World(Stimulus(), veh, NoiseParams()), ctrl, 0.0, poses, np.zeros((2, 2)), h
    )
    np.testing.assert_allclose((kin - poses) / h, f, rtol=1e-3, atol=1e-5)


def test_diffusion_matches_linearised_kinematics():
    """G = d(kinematic displacement)/d(dW) at dW = 0, to first order in delta (eq. 4)."""
    ctrl = RBFController.fit_line().with_weights(
        RBFController.fit_line().weights_array + np.linspace(0.2, -0.2, 11)
    )
    veh = VehicleParams(delta=1e-3)
    noise = NoiseParams(form="affine", offset=0.5, slope=0.3)
    poses = np.array([[-1.5, 0.7, 0.2]])
    sigma, h = 0.05, 0.05
    _, G = vehicle_coefficients(Stimulus(), ctrl, veh, noise, sigma, poses)
    e = 1e-6
    for j in range(2):
        dw = np.zeros((1, 2))
        dw[0, j] = e
        plus, *_ = kinematic_step(
            World(Stimulus(), veh, noise), ctrl, sigma, poses, dw / np.sqrt(h), h
        )
        minus, *_ = kinematic_step(
            World(Stimulus(), veh, noise), ctrl, sigma, poses, -dw / np.sqrt(h), h
        )
        np.testing.assert_allclose((plus - minus)[0] / (2 * e), G[0, :, j], rtol=2e-3, atol=1e-6)


def test_euler_maruyama_steps_exactly_as_written():
    """The path ``y_{k+1} = constrain(y_k, f(t_k, y_k) h + G(t_k, y_k) sqrt(h) eps_k)``
    with ``t_k = k h``, ``eps_k (B, M)`` the generator's next normals, a non-square G
    (D = 3 states, M = 2 noises), the start (an integer array) as row 0."""
    h, steps = 0.1, 4
    y0 = np.array([[1, 2, 3], [0, -1, 5]])

    def coefficients(t, y):
        f = np.stack([np.full(y.shape[0], t), -y[:, 1], y[:, 0]], axis=1)
        G = np.zeros((y.shape[0], 3, 2))
        G[:, 0, 0], G[:, 1, 1], G[:, 2, 0], G[:, 2, 1] = 1.0, 2.0, y[:, 2], -1.0
        return f, G

    def constrain(y, dy):
        return np.minimum(dy, 0.3)  # a projection that binds

    path = euler_maruyama(coefficients, y0, h, steps, np.random.default_rng(5), constrain)
    rng = np.random.default_rng(5)
    y = y0.astype(float)
    want = [y]
    for k in range(steps):
        f, G = coefficients(k * h, y)
        dw = np.sqrt(h) * rng.standard_normal((2, 2))
        y = y + constrain(y, f * h + np.einsum("bdm,bm->bd", G, dw))
        want.append(y)
    np.testing.assert_allclose(path, np.array(want), rtol=1e-14, atol=1e-14)
    assert path.dtype == np.float64 and path.shape == (steps + 1, 2, 3)

import numpy as np
import pytest

from bvphys.analysis.moments import drift_jacobian, moments
from bvphys.errors import BvphysError
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.sde import vehicle_coefficients
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

W = World()


def test_jacobian_matches_finite_differences():
    base = RBFController.fit_line()
    ctrl = base.with_weights(base.weights_array + np.linspace(-0.3, 0.2, 11))
    for pose in ([-1.5, 0.7, 0.3], [1.0, -2.0, 2.0]):
        pose = np.array(pose)
        J = drift_jacobian(W, ctrl, pose)
        e = 1e-6
        for k in range(3):
            d = np.zeros(3)
            d[k] = e
            fp, _ = vehicle_coefficients(
                W.stimulus, ctrl, W.vehicle, W.noise, 0.0, (pose + d)[None]
            )
            fm, _ = vehicle_coefficients(
                W.stimulus, ctrl, W.vehicle, W.noise, 0.0, (pose - d)[None]
            )
            np.testing.assert_allclose(J[:, k], (fp - fm)[0] / (2 * e), atol=1e-6)


@pytest.mark.parametrize("ctrl", [LinearController(), RBFController.fit_line()])
def test_sigma_zero_mean_is_the_noise_free_trajectory(ctrl):
    p0 = np.array([-2.8, 1.2, 0.0])
    t, m, P = moments(W, ctrl, p0, 0.0, 8.0, 0.05)
    r = simulate(
        W,
        ctrl,
        p0[None],
        8.0,
        0.05,
        np.random.default_rng(0),
        sigma=0.0,
        backend="sde",
        engine="numpy",
    )
    np.testing.assert_allclose(m, r.poses[:, 0], atol=1e-10)
    assert np.all(P == 0)
    # the continuous version converges to it as h -> 0 (Euler's O(h) error)
    _, m_ode, _ = moments(W, ctrl, p0, 0.0, 2.0, 0.05, method="ode")
    _, m_fine, _ = moments(W, ctrl, p0, 0.0, 2.0, 0.0005)
    np.testing.assert_allclose(m_ode[-1], m_fine[-1], atol=5e-3)


def test_ode_and_discrete_covariances_converge():
    p0 = np.array([-2.8, 0.0, 0.0])
    _, _, P_ode = moments(W, LinearController(), p0, 0.05, 1.0, 0.05, method="ode")
    _, _, P_fine = moments(W, LinearController(), p0, 0.05, 1.0, 0.001)
    np.testing.assert_allclose(P_fine[-1], P_ode[-1], rtol=0.02, atol=1e-6)


def test_bad_arguments():
    with pytest.raises(BvphysError):
        moments(W, LinearController(), np.zeros(3), -0.1, 1.0, 0.05)
    with pytest.raises(BvphysError):
        moments(W, LinearController(), np.zeros(3), 0.1, 1.0, 0.05, method="magic")

import numpy as np
import pytest

from bvphys.analysis.moments import drift_jacobian, moments, solve_moment_ode
from bvphys.errors import BvphysError
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.sde import vehicle_coefficients
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from tests.analysis.finite_differences import half_curvature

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


def test_the_curvature_is_half_the_second_derivative_of_eq5s_drift_against_p():
    """``drift_curvature`` (from differences of the analytic Jacobian, step 1e-5) against
    second differences of the drift of eq. (5) itself (step 1e-4: error ~1e-7 relative),
    with a rippled RBF at an oblique pose and a full covariance."""
    from bvphys.analysis.moments import drift_curvature
    from bvphys.model.sde import vehicle_coefficients

    world = World()
    base = RBFController.fit_line()
    ctrl = base.with_weights(base.weights_array + 0.6 * np.sin(3.0 * np.arange(base.n)))
    pose = np.array([-1.3, 0.9, 0.7])
    a = np.random.default_rng(2).normal(size=(3, 3))
    P = 0.01 * (a @ a.T)

    def f(dz):
        return vehicle_coefficients(
            world.stimulus, ctrl, world.vehicle, world.noise, 0.0, (pose + dz)[None, :]
        )[0][0]

    want = half_curvature(f, 3, P)
    got = drift_curvature(world, ctrl, pose, P)
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-9)
    assert np.abs(got).max() > 1e-3


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"sigma": -1e-9}, "sigma must be >= 0, got -1e-09"),
        ({"sigma": np.nan}, "sigma must be >= 0, got nan"),
        ({"order": 3}, "order must be 1 or 2, got 3"),
        ({"h": 0.0}, "h and t_f must be > 0"),
        ({"t_f": 0.0}, "h and t_f must be > 0"),
        ({"h": -0.05, "t_f": -1.0}, "h and t_f must be > 0"),
        ({"method": "magic"}, "method must be discrete or ode, got 'magic'"),
    ],
)
def test_bad_arguments_are_refused_with_their_line(kw, message):
    import re

    args = dict(sigma=0.01, t_f=0.2, h=0.05) | kw
    with pytest.raises(BvphysError, match=f"^{re.escape(message)}$"):
        moments(W, LinearController(), np.array([-2.8, 0.0, 0.0]), **args)


@pytest.mark.parametrize("method", ["discrete", "ode"])
def test_the_start_covariance_and_the_grid(method):
    """Row 0 is ``pose0`` with covariance ``cov0`` (default zero); times are ``k h``; a
    start covariance carries on (it changes the covariance at every later time)."""
    p0 = [-2.5, 0.8, 0.6]
    cov0 = np.array([[1e-4, 2e-5, 0.0], [2e-5, 3e-4, 1e-5], [0.0, 1e-5, 2e-3]])
    t, m, P = moments(W, LinearController(), p0, 0.02, 0.5, 0.05, method, cov0=cov0)
    np.testing.assert_allclose(t, 0.05 * np.arange(11), rtol=1e-15, atol=1e-17)
    assert m.shape == (11, 3) and P.shape == (11, 3, 3)
    np.testing.assert_array_equal(m[0], p0)
    np.testing.assert_allclose(P[0], cov0, rtol=1e-12, atol=1e-16)
    _, _, P_zero = moments(W, LinearController(), p0, 0.02, 0.5, 0.05, method)
    np.testing.assert_array_equal(P_zero[0], np.zeros((3, 3)))
    assert np.abs(P[-1] - P_zero[-1]).max() > 1e-5


@pytest.mark.parametrize("method", ["discrete", "ode"])
def test_the_second_order_mean_moves_by_the_curvature_as_sigma_squared(method):
    """order 2 adds the curvature correction to the mean: with a rippled RBF from an
    oblique start the two orders' final means differ by an amount that grows as the
    covariance (sigma^2: ratio 4 for sigma doubled, within 3-5) and vanishes at sigma 0."""
    base = RBFController.fit_line()
    ctrl = base.with_weights(base.weights_array + 0.6 * np.sin(3.0 * np.arange(base.n)))
    p0 = np.array([-2.5, 0.8, 0.6])
    gaps = []
    for sigma in (0.0, 0.01, 0.02):
        _, m1, _ = moments(W, ctrl, p0, sigma, 1.0, 0.01, method, order=1)
        _, m2, _ = moments(W, ctrl, p0, sigma, 1.0, 0.01, method, order=2)
        gaps.append(np.abs(m2[-1] - m1[-1]).max())
    assert gaps[0] < 1e-12 and gaps[1] > 1e-6 and 3.0 < gaps[2] / gaps[1] < 5.0, gaps


def test_the_odes_second_order_mean_has_the_recursions_sign():
    """The ODE and the discrete recursion (h = 0.005), both at second order, agree to a
    tenth of the second-order term itself (a flipped correction in either would put them
    two such terms apart)."""
    base = RBFController.fit_line()
    ctrl = base.with_weights(base.weights_array + 0.6 * np.sin(3.0 * np.arange(base.n)))
    p0 = np.array([-2.5, 0.8, 0.6])
    _, disc, _ = moments(W, ctrl, p0, 0.02, 1.0, 0.005, "discrete", order=2)
    _, ode2, _ = moments(W, ctrl, p0, 0.02, 1.0, 0.005, "ode", order=2)
    _, ode1, _ = moments(W, ctrl, p0, 0.02, 1.0, 0.005, "ode", order=1)
    term = np.abs(ode2[-1] - ode1[-1]).max()
    assert term > 0.03 and np.abs(disc[-1] - ode2[-1]).max() < 0.1 * term


def test_the_ode_solves_to_its_tolerance():
    """Without noise the ODE's mean is the vehicle's deterministic path: against the
    discrete recursion at h = 5e-4 extrapolated to h = 0 (Richardson, first order), to
    1e-6 (RK45 at rtol 1e-9; at scipy's default rtol 1e-3 it is off by ~1e-4)."""
    base = RBFController.fit_line()
    ctrl = base.with_weights(base.weights_array + 0.6 * np.sin(3.0 * np.arange(base.n)))
    p0 = np.array([-2.5, 0.8, 0.6])
    _, ode, _ = moments(W, ctrl, p0, 0.0, 1.0, 0.05, "ode")
    _, d1, _ = moments(W, ctrl, p0, 0.0, 1.0, 1e-3)
    _, d2, _ = moments(W, ctrl, p0, 0.0, 1.0, 5e-4)
    np.testing.assert_allclose(ode[-1], 2 * d2[-1] - d1[-1], atol=1e-6)
    # the covariance at a small sigma (entries ~1e-6: an absolute tolerance of scipy's
    # default 1e-6 would lose them), to 1e-3 relative
    _, _, Po = moments(W, ctrl, p0, 1e-4, 1.0, 0.05, "ode")
    _, _, P1 = moments(W, ctrl, p0, 1e-4, 1.0, 1e-3)
    _, _, P2 = moments(W, ctrl, p0, 1e-4, 1.0, 5e-4)
    ref = 2 * P2[-1] - P1[-1]
    assert np.abs(ref).max() < 3e-6
    np.testing.assert_allclose(Po[-1], ref, rtol=1e-3, atol=1e-3 * np.abs(ref).max())


def test_integer_inputs_give_the_float_results():
    p = [-2, 1, 0]
    a = moments(W, LinearController(), p, 0.01, 0.5, 0.05, cov0=np.eye(3, dtype=int) * 0)
    b = moments(W, LinearController(), np.array(p, float), 0.01, 0.5, 0.05)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
        assert x.dtype == np.float64


def test_a_failed_integration_says_so():
    """dz/dt = z^2 from z = 1 blows up at t = 1: asked for t = 2 the integrator stops, and
    the error names the moment equations and the solver's own reason."""
    with pytest.raises(RuntimeError, match="moment equations failed: Required step size"):
        solve_moment_ode(lambda t, z: z**2, np.ones(1), np.ones((1, 1)), np.array([0.5, 2.0]))


def _discrete_errors(ctrl, p0, t_f, hs, sigma=0.1):
    """Largest error of the discrete recursion's mean and covariance against the ODE
    (RK45 at tight tolerances, its own error below 1e-8 here) at ``t_f``, per step h."""
    _, m_ode, P_ode = moments(W, ctrl, p0, sigma, t_f, min(hs), method="ode")
    errs = []
    for h in hs:
        _, m, P = moments(W, ctrl, p0, sigma, t_f, h)
        errs.append(
            (
                np.abs(m[-1] - m_ode[-1]).max(),
                np.abs(P[-1] - P_ode[-1]).max() / np.abs(P_ode[-1]).max(),
            )
        )
    return np.array(errs)


ORDER_HS = (0.04, 0.02, 0.01)


@pytest.mark.parametrize("ctrl", [LinearController(), RBFController.fit_line()])
def test_the_discrete_recursion_converges_at_first_order(ctrl):
    """The discrete recursion is Euler's scheme for the moment ODE: its error is C h +
    O(h^2), so halving h halves it. Measured order ``log2(e(h) / e(h/2))`` over h = 0.04,
    0.02, 0.01 (2 s from an off-axis start, sigma 0.1) must lie in [0.8, 1.2] for the mean
    and the covariance: the O(h^2) remainder shifts the estimate by about ``(C2 / C1) h``,
    so the band admits a remainder ratio ``C2 / C1`` up to 5 at h = 0.04 (the measured
    estimates, 1.02-1.05, halve their distance to 1 with h as they should), while a
    recursion that is not consistent with the ODE (a wrong coefficient, a missing
    transpose) has an error that does not shrink with h (order near 0, the planted twin).
    Deterministic."""
    e = _discrete_errors(ctrl, np.array([-2.8, 0.6, 0.3]), 2.0, ORDER_HS)
    orders = np.log2(e[:-1] / e[1:])
    assert np.all((orders > 0.8) & (orders < 1.2)), orders


def test_the_order_check_catches_an_inconsistent_recursion(monkeypatch):
    """Planted twin: the discrete recursion with 2% too much diffusion (the ODE keeps the
    right one, computed first) has a covariance error that stays as h shrinks."""
    import importlib

    mom = importlib.import_module("bvphys.analysis.moments")
    p0 = np.array([-2.8, 0.6, 0.3])
    _, _, P_ode = moments(W, LinearController(), p0, 0.1, 2.0, min(ORDER_HS), method="ode")
    real = mom._fG
    monkeypatch.setattr(mom, "_fG", lambda *a: (real(*a)[0], real(*a)[1] * np.sqrt(1.02)))
    errs = []
    for h in ORDER_HS:
        _, _, P = moments(W, LinearController(), p0, 0.1, 2.0, h)
        errs.append(np.abs(P[-1] - P_ode[-1]).max() / np.abs(P_ode[-1]).max())
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert not np.all((orders > 0.8) & (orders < 1.2)), orders

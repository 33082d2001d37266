"""The 5-D moment equations of the filtered vehicle, term by term (issue 23).

Mutation testing found the ensemble checks (``tests/regression/test_filtered_moments.py``)
blind to most of this module: they use a line (F' the same at both sensors), constant
noise (g = 1) and the discrete method, so a Jacobian that swaps the sensors, a diffusion
that divides by g, the ODE's covariance and its settled start passed. Here a rippled RBF
(F' differs between the sensors), affine noise and an oblique pose make every term
count, each against an independent evaluation:

* the Jacobian against central differences of the drift (step 1e-6: truncation ~1e-12,
  rounding ~1e-10 relative; compared at rtol 1e-6, atol 1e-8);
* the curvature correction against second differences of the drift itself (step 1e-4:
  error ~1e-7 of terms of order 1; rtol 1e-5);
* the diffusion and both settled starts against their formulas;
* the ODE and the discrete recursion, mean and covariance, converging at first order.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from bvphys.analysis.filtered_moments import (
    curvature,
    diffusion,
    drift,
    filtered_moments,
    jacobian,
)
from bvphys.errors import BvphysError
from bvphys.model.controllers import RBFController
from bvphys.model.params import NoiseParams, steps_for
from bvphys.model.sensors import sensor_positions
from bvphys.model.world import World
from tests.analysis.finite_differences import half_curvature

WORLD = World(noise=NoiseParams(form="affine", offset=0.5, slope=0.3))
_base = RBFController.fit_line()
RIPPLED = _base.with_weights(_base.weights_array + 0.6 * np.sin(3.0 * np.arange(_base.n)))
TAU = 0.7
#: an oblique pose with filtered readings off the true ones (the two sensors differ)
Z = np.array([-1.3, 0.9, 0.7, 2.1, 2.6])


def _readings(world: World, z: np.ndarray) -> np.ndarray:
    xl, yl, xr, yr = sensor_positions(z[0], z[1], z[2], world.vehicle.delta)
    return np.array([world.stimulus.value(xl, yl), world.stimulus.value(xr, yr)])


def test_the_check_point_makes_the_sensors_differ():
    f1 = RIPPLED.dF(Z[3:])
    assert abs(f1[0] - f1[1]) > 0.15 * abs(f1).max()
    g = WORLD.noise.shape(_readings(WORLD, Z))
    assert abs(g[0] - g[1]) > 0.01 and np.all(np.abs(g - 1) > 0.05)


def test_the_jacobian_is_the_derivative_of_the_drift():
    eps = 1e-6
    fd = np.empty((5, 5))
    for k in range(5):
        e = np.zeros(5)
        e[k] = eps
        fd[:, k] = (drift(WORLD, RIPPLED, TAU, Z + e) - drift(WORLD, RIPPLED, TAU, Z - e)) / (
            2 * eps
        )
    np.testing.assert_allclose(jacobian(WORLD, RIPPLED, TAU, Z), fd, rtol=1e-6, atol=1e-8)


def test_the_curvature_is_half_the_second_derivative_of_the_drift_against_p():
    """``(1/2) sum_jk d2 f_i / dz_j dz_k P_jk`` by second differences of ``drift``."""
    rng = np.random.default_rng(3)
    a = rng.normal(size=(5, 5))
    P = 0.01 * (a @ a.T)  # a covariance with every entry non-zero
    want = half_curvature(lambda dz: drift(WORLD, RIPPLED, TAU, Z + dz), 5, P)
    got = curvature(WORLD, RIPPLED, TAU, Z, P)
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-9)
    assert np.abs(got).max() > 1e-3  # the check is not of zeros


def test_the_diffusion_is_the_reading_noise_over_tau_on_the_q_rows():
    sigma = 0.09
    g = WORLD.noise.shape(_readings(WORLD, Z))
    want = np.zeros((5, 2))
    want[3, 0], want[4, 1] = sigma * g[0] / TAU, sigma * g[1] / TAU
    np.testing.assert_allclose(diffusion(WORLD, sigma, TAU, Z), want, rtol=1e-15)


@pytest.mark.parametrize("method", ["discrete", "ode"])
def test_the_settled_start_and_the_grid(method):
    """Row 0: the pose and the true readings, the filters' stationary variance
    ``sigma^2 g^2 K / ((2 - K) h)`` (discrete) or ``sigma^2 g^2 / (2 tau)`` (ode), nothing
    else; times ``k h`` for k = 0..T."""
    sigma, h, pose = 0.05, 0.05, np.array([-2.5, 0.8, 0.6])
    times, mean, cov = filtered_moments(WORLD, RIPPLED, pose, sigma, TAU, 0.5, h, method)
    s0 = _readings(WORLD, np.concatenate([pose, [0.0, 0.0]]))
    g2 = WORLD.noise.shape(s0) ** 2
    k = h / TAU
    var = sigma**2 * g2 * k / ((2 - k) * h) if method == "discrete" else sigma**2 * g2 / (2 * TAU)
    np.testing.assert_allclose(times, 0.05 * np.arange(11), rtol=1e-15, atol=1e-17)
    assert mean.shape == (11, 5) and cov.shape == (11, 5, 5)
    np.testing.assert_allclose(mean[0], np.concatenate([pose, s0]), rtol=1e-15)
    want = np.zeros((5, 5))
    want[3, 3], want[4, 4] = var
    np.testing.assert_allclose(cov[0], want, rtol=1e-14, atol=0)


def test_the_recursion_tends_to_the_ode_mean_and_covariance_at_first_order():
    """Halving h halves the gap between the discrete recursion and the ODE (ratio 1.6-2.4
    of the first order's 2), for the mean and the covariance, with the curved F, affine
    noise and the second-order mean; the gap is small against the quantities."""
    pose, sigma = np.array([-2.5, 0.8, 0.6]), 0.05
    gm, gc = [], []
    for h in (0.01, 0.005):
        _, md, cd = filtered_moments(WORLD, RIPPLED, pose, sigma, TAU, 1.0, h)
        _, mo, co = filtered_moments(WORLD, RIPPLED, pose, sigma, TAU, 1.0, h, method="ode")
        gm.append(np.abs(md[-1] - mo[-1]).max())
        gc.append(np.abs(cd[-1] - co[-1]).max() / np.abs(co[-1]).max())
    assert gm[0] < 0.02 and 1.6 < gm[0] / gm[1] < 2.4, gm  # |mean| ~ 2
    assert gc[0] < 0.05 and 1.6 < gc[0] / gc[1] < 2.4, gc


@pytest.mark.parametrize("method", ["discrete", "ode"])
def test_the_second_order_mean_is_the_first_order_one_plus_the_curvature(method):
    """The two orders' means differ by the curvature's effect, of the order of P: well
    above the solver's tolerance and growing as sigma^2 (ratio 4 for sigma doubled, within
    3-5: the covariance itself moves with the mean at second order)."""
    pose = np.array([-2.5, 0.8, 0.6])
    runs = {
        (o, s): filtered_moments(WORLD, RIPPLED, pose, s, TAU, 1.0, 0.01, method, order=o)
        for o in (1, 2)
        for s in (0.05, 0.1)
    }
    d1 = np.abs(runs[2, 0.05][1] - runs[1, 0.05][1]).max()
    d2 = np.abs(runs[2, 0.1][1] - runs[1, 0.1][1]).max()
    assert 1e-4 < d1 and 3.0 < d2 / d1 < 5.0  # the correction is linear in P ~ sigma^2
    # with sigma = 0 the two orders agree
    z1 = filtered_moments(WORLD, RIPPLED, pose, 0.0, TAU, 1.0, 0.01, method, order=1)
    z2 = filtered_moments(WORLD, RIPPLED, pose, 0.0, TAU, 1.0, 0.01, method, order=2)
    np.testing.assert_allclose(z1[1], z2[1], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"sigma": -1e-9}, "sigma must be >= 0, got -1e-09"),
        ({"sigma": np.nan}, "sigma must be >= 0, got nan"),
        ({"order": 3}, "order must be 1 or 2, got 3"),
        ({"order": 0}, "order must be 1 or 2, got 0"),
        ({"h": 0.0}, "need h > 0, t_f > 0 and tau > h (a filter that filters)"),
        ({"t_f": 0.0}, "need h > 0, t_f > 0 and tau > h (a filter that filters)"),
        ({"tau": 0.05}, "need h > 0, t_f > 0 and tau > h (a filter that filters)"),
        ({"method": "euler"}, "method must be discrete or ode, got 'euler'"),
    ],
)
def test_bad_arguments_are_refused_with_their_line(kw, message):
    args = dict(sigma=0.01, tau=TAU, t_f=0.2, h=0.05, method="discrete", order=2) | kw
    with pytest.raises(BvphysError, match=f"^{re.escape(message)}$"):
        filtered_moments(WORLD, RIPPLED, np.array([-2.5, 0.8, 0.6]), **args)


def test_the_edges_of_the_arguments_are_accepted():
    """At each edge the result is a run on its grid: ``T + 1`` times ``k h``, a finite
    5-D mean starting at the pose, and a symmetric covariance that stays positive
    semi-definite (to rounding), starting with none in the pose (the filter's block
    starts settled: the filtered noise's stationary variance); sigma = 0 leaves the
    covariance 0 throughout (no noise, no spread)."""
    pose = np.array([-2.5, 0.8, 0.6])
    for kw in ({"sigma": 0.0}, {"tau": 0.0501}, {"order": 1}, {"t_f": 1e-9}):
        args = dict(sigma=0.01, tau=TAU, t_f=0.2, h=0.05) | kw
        times, mean, cov = filtered_moments(WORLD, RIPPLED, pose, **args)
        n = steps_for(args["t_f"], args["h"])  # at least one step
        assert times.shape == (n + 1,) and mean.shape == (n + 1, 5), kw
        assert cov.shape == (n + 1, 5, 5), kw
        np.testing.assert_allclose(times, 0.05 * np.arange(n + 1), rtol=0, atol=1e-15)
        assert np.all(np.isfinite(mean)) and np.all(np.isfinite(cov)), kw
        np.testing.assert_array_equal(mean[0, :3], pose)
        np.testing.assert_array_equal(cov[0, :3], 0.0)
        np.testing.assert_allclose(cov, cov.transpose(0, 2, 1), rtol=0, atol=1e-15)
        assert np.linalg.eigvalsh(cov).min() > -1e-12, kw
        if kw == {"sigma": 0.0}:
            np.testing.assert_array_equal(cov, 0.0)

"""Ensembles of the sde and physics backends against the moment equations.

sigma = 0.02, 4000 vehicles from the paper's Table I start, first 2 s. Tolerances:

* means: 4 standard errors of the ensemble mean (sample SE, sqrt(var/n)), plus 0.003 in
  x for what even the second-order mean equation misses (measured 0.0024 at 2 s; the
  plain linear mean is off by 0.022 there), plus, for the physics backend, 0.01 in x:
  its wheels turn the heading *during* each control step (an arc) where the Euler step
  moves along the chord, which shortens each noisy step by ``v h (omega h)^2 / 6``:
  about 0.005 over 2 s at this noise (O(sigma^2 h), measured).
* variances of y and theta: 4 standard errors of a sample variance (var * sqrt(2/(n-1)))
  plus 12% for the nonlinear growth beyond the linear approximation (measured: up to 9%
  for y at 2 s; the LNA is first order in the noise). The variance of x is not compared:
  on the axis x couples to theta only at second order (cos theta ~ 1 - theta^2/2), a
  fourth-moment effect outside any linear-noise approximation; its mean is compared with
  the second-order (curvature-corrected) mean equation.
"""

import numpy as np
import pytest

from bvphys.analysis.moments import moments
from bvphys.model.controllers import LinearController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

N, SIGMA, T = 4000, 0.02, 2.0
P0 = np.array([-2.8, 0.0, 0.0])


@pytest.fixture(scope="module")
def lna():
    return moments(World(), LinearController(), P0, SIGMA, T, 0.05, order=2)


@pytest.mark.parametrize(
    "backend, x_bias", [("sde", 0.003), ("kinematic", 0.003), ("physics", 0.013)]
)
def test_ensemble_matches_moments(lna, backend, x_bias):
    _, m, P = lna
    r = simulate(
        World(),
        LinearController(),
        np.tile(P0, (N, 1)),
        T,
        0.05,
        np.random.default_rng(7),
        sigma=SIGMA,
        backend=backend,
    )
    mean = r.poses.mean(axis=1)
    var = r.poses.var(axis=1, ddof=1)
    se = np.sqrt(var / N) + 1e-12
    allow = np.array([x_bias, 0.0, 0.0])
    assert np.all(np.abs(mean - m) <= 4 * se + allow), np.max(np.abs(mean - m) / se, axis=0)
    lna_var = np.einsum("kii->ki", P)[:, 1:]
    tol = 4 * lna_var * np.sqrt(2 / (N - 1)) + 0.12 * lna_var + 1e-10
    k0 = 10 if backend == "physics" else 1  # physics: from 0.5 s (arc start-up, see above)
    assert np.all(np.abs(var[k0:, 1:] - lna_var[k0:]) <= tol[k0:])

"""Ensembles of filtered vehicles against the 5-D moment equations (issue 17).

From the oblique start (-2.5, 0.8, 0.6), 16000 vehicles with the slow line 0.3 (4 - s)
acting on readings filtered with tau = 0.8 s (settled start), at sigma = 0.001 and
0.002, at 1 s and 2 s: the pose mean and full covariance, and at 2 s the 5-D mean and
covariance including the two filtered readings (the backends' final filter state),
against :func:`bvphys.analysis.filtered_moments.filtered_moments` (discrete, second-order
mean). Each comparison fails at Z = 4 standard errors (two-sided false alarm ~6e-5 per
entry): ``sqrt(var / n)`` for a mean, ``sqrt((P_ii P_jj + P_ij^2) / n)`` for a sample
covariance. No other allowance: the approximation's own error in the covariance is of
order sigma^4, below the sampling error here (measured: at sigma = 0.004 it reaches
5 SE at 2 s, at 0.01 over 30 SE, where the heading spreads 0.08 rad).

Both the kinematic and the sde backend (the 5-D SDE's split step) are held against it;
a planted tau 10% off in the moment equations is caught.
"""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.analysis.filtered_moments import filtered_moments
from bvphys.model.controllers import LinearController
from bvphys.model.filters import SensorFilter
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from tests.regression.test_moments_vs_ensembles import agrees  # Z = 4 SE

N = 16000
H = 0.05
TAU = 0.8
OBLIQUE = np.array([-2.5, 0.8, 0.6])
NOISE = ((0.001, 21), (0.002, 22))
CTRL = LinearController(a=0.3, filter=SensorFilter(TAU))


def checks(backend: str, sigma: float, seed: int, tau: float = TAU) -> list[bool]:
    roll = simulate(
        World(),
        CTRL,
        np.tile(OBLIQUE, (N, 1)),
        2.0,
        H,
        np.random.default_rng(seed),
        sigma=sigma,
        backend=backend,
    )
    _, mean, cov = filtered_moments(World(), CTRL, OBLIQUE, sigma, tau, 2.0, H)
    out = [agrees(roll.poses[20], mean[20, :3], cov[20, :3, :3])]
    full = np.concatenate([roll.poses[40], roll.state.ctrl_state.values], axis=1)
    out.append(agrees(full, mean[40], cov[40]))
    return out


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
@pytest.mark.parametrize(("sigma", "seed"), NOISE)
def test_filtered_ensembles_match_the_5d_moment_equations(backend, sigma, seed):
    assert all(checks(backend, sigma, seed)), (backend, sigma)


def test_a_planted_tau_error_is_caught():
    sigma, seed = NOISE[1]
    assert not any(checks("kinematic", sigma, seed, tau=1.1 * TAU))


def test_the_discrete_moments_tend_to_the_ode_as_h_shrinks():
    """The discrete recursion is the ODE's first-order scheme: halving h halves the gap
    (ratio within 1.6-2.4 of the first-order 2), and the gaps are small."""
    gaps = []
    for h in (0.02, 0.01):
        _, md, cd = filtered_moments(World(), CTRL, OBLIQUE, 0.01, TAU, 1.0, h)
        _, mo, co = filtered_moments(World(), CTRL, OBLIQUE, 0.01, TAU, 1.0, h, method="ode")
        gaps.append(np.abs(md[-1] - mo[-1]).max())
    assert gaps[0] < 5e-3 and 1.6 < gaps[0] / gaps[1] < 2.4, gaps

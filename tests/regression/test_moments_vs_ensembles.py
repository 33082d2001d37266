"""Ensembles against the moment equations, on quantities a wrong model would change.

From an oblique start (-2.5, 0.8, 0.6), where no mean is fixed by symmetry, at two noise
levels (sigma = 0.002, 0.004) and two times (1 s, 2 s), 16000 vehicles: the mean
(x, y, theta) and the full covariance (x-y, x-theta, y-theta included) against the
linear-noise approximation with the second-order mean. Each comparison fails at
Z = 4 standard errors (two-sided false alarm ~6e-5): ``sqrt(var / n)`` for a mean,
``sqrt((P_ii P_jj + P_ij^2) / n)`` for a sample covariance. No other allowance: at these
noise levels the approximation's own error (order sigma^4 in the mean) is below the
sampling error. (At sigma = 0.02 it is not: the heading spreads ~0.1 rad a step and the
ensemble differs from the approximation by tens of SE, which is why the old test needed
model allowances.)

* sde backend: eq. (5) itself, against the moment equations directly.
* kinematic backend: its mean differs from eq. (5)'s drift at second order in the sensor
  separation (exact readings at the sensors against the drift's expansion), a
  deterministic offset, so its mean is held against its own noise-free path plus the
  approximation's noise-induced shift; its covariance against the approximation.
* physics backend: see ``test_physics_vs_arc.py`` (a reference integrating its arcs).

A planted error (moment equations with sigma 5% off) is caught.
"""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.analysis.moments import moments
from bvphys.model.controllers import LinearController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

Z = 4.0
N = 16000
H = 0.05
OBLIQUE = np.array([-2.5, 0.8, 0.6])
TIMES = (1.0, 2.0)
NOISE = ((0.002, 11), (0.004, 12))


def agrees(poses: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> bool:
    """Ensemble poses ``(n, 3)`` against a mean ``(3,)`` and covariance ``(3, 3)``."""
    n = poses.shape[0]
    C = np.cov(poses.T)
    if np.any(np.abs(poses.mean(axis=0) - mean) > Z * np.sqrt(np.diag(C) / n)):
        return False
    d = np.sqrt(np.diag(cov))
    return bool(np.all(np.abs(C - cov) <= Z * np.sqrt((np.outer(d, d) ** 2 + cov**2) / n)))


def predicted(sigma: float, backend: str, sigma_factor: float = 1.0):
    """``(times -> (mean, cov))`` the moment equations give for ``backend``."""
    s = sigma * sigma_factor
    _, m1, _ = moments(World(), LinearController(), OBLIQUE, s, 2.0, H, order=1)
    _, m2, cov = moments(World(), LinearController(), OBLIQUE, s, 2.0, H, order=2)
    out = {}
    for t in TIMES:
        k = int(round(t / H))
        if backend == "sde":
            out[t] = (m2[k], cov[k])
        else:
            path = simulate(
                World(),
                LinearController(),
                OBLIQUE[None],
                t,
                H,
                np.random.default_rng(0),
                sigma=0.0,
            ).final_poses[0]
            out[t] = (path + (m2[k] - m1[k]), cov[k])
    return out


def ensemble(backend: str, sigma: float, seed: int):
    """``N`` vehicles from the oblique start over 2 s, recorded: ``(T+1, N, 3)`` poses."""
    return simulate(
        World(),
        LinearController(),
        np.tile(OBLIQUE, (N, 1)),
        2.0,
        H,
        np.random.default_rng(seed),
        sigma=sigma,
        backend=backend,
    ).poses


@pytest.mark.parametrize("backend", ["sde", "kinematic"])
@pytest.mark.parametrize("sigma, seed", NOISE)
def test_ensemble_matches_the_moment_equations(backend, sigma, seed):
    poses = ensemble(backend, sigma, seed)
    for t, (mean, cov) in predicted(sigma, backend).items():
        assert agrees(poses[int(round(t / H))], mean, cov), (backend, sigma, t)


def test_a_planted_sigma_error_is_caught():
    sigma, seed = NOISE[1]
    poses = ensemble("sde", sigma, seed)
    wrong = predicted(sigma, "sde", sigma_factor=1.05)
    assert not all(agrees(poses[int(round(t / H))], *wrong[t]) for t in TIMES)

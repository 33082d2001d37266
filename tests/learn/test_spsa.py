"""SPSA and Adam on objectives with known answers (fixed seeds)."""

import itertools

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.io.training import PRESETS, SpsaSettings, TrainParams, train_params
from bvphys.learn.spsa import Adam, perturbations, spsa_gradient

OPT = np.array([1.0, -2.0, 0.5, 3.0])
CURV = np.array([1.0, 2.0, 0.5, 1.5])


def quad(phi):
    return -np.sum(CURV * (phi - OPT) ** 2, axis=-1)


def test_spsa_adam_converges_on_a_noisy_quadratic():
    """R = -sum c_i (phi_i - opt_i)^2 + N(0, 0.1^2) per evaluation; 3000 iterations of
    SPSA (P = 1, c_k = 0.2 / k^0.101) + Adam (alpha = 0.01). Adam's steady-state jitter is
    about alpha, so every coordinate must end within 0.05 of the optimum."""
    rng = np.random.default_rng(0)
    phi = np.zeros(4)
    adam = Adam()
    for k in range(1, 3001):
        d = perturbations(rng, 1, 4, 0.2 / k**0.101)
        noise = rng.normal(0, 0.1, size=2)
        dR = np.array([quad(phi + d[0]) + noise[0] - quad(phi - d[0]) - noise[1]])
        phi = adam.step(phi, spsa_gradient(d, dR), 0.01)
    np.testing.assert_allclose(phi, OPT, atol=0.05)


def test_spsa_is_unbiased_on_a_quadratic():
    """Mean of 20000 single-perturbation estimates at phi = 0 is within 4 standard errors
    of the true gradient 2 c (opt - phi) (the estimate's sample SE per coordinate)."""
    rng = np.random.default_rng(1)
    phi = np.zeros(4)
    true = 2 * CURV * (OPT - phi)
    est = []
    for _ in range(20_000):
        d = perturbations(rng, 1, 4, 0.3)
        est.append(spsa_gradient(d, np.array([quad(phi + d[0]) - quad(phi - d[0])])))
    est = np.array(est)
    se = est.std(axis=0, ddof=1) / np.sqrt(len(est))
    assert np.all(np.abs(est.mean(axis=0) - true) < 4 * se)


def exact_mean_estimate(f, phi, c):
    """E over all 2^N sign vectors of the single-perturbation SPSA estimate (no MC error)."""
    n = phi.size
    total = np.zeros(n)
    for signs in itertools.product([-1.0, 1.0], repeat=n):
        d = c * np.array(signs)[None, :]
        total += spsa_gradient(d, np.array([f(phi + d[0]) - f(phi - d[0])]))
    return total / 2**n


def test_spsa_bias_shrinks_like_c_squared():
    """On R = sum sin(phi_i) + prod(phi) the bias is O(c^2): halving c quarters it."""

    def f(p):
        return np.sum(np.sin(p)) + np.prod(p)

    phi = np.array([0.3, -0.7, 1.1])
    true = np.cos(phi) + np.prod(phi) / phi
    b1 = np.linalg.norm(exact_mean_estimate(f, phi, 0.4) - true)
    b2 = np.linalg.norm(exact_mean_estimate(f, phi, 0.2) - true)
    assert b1 > 0
    assert b1 / b2 == pytest.approx(4.0, rel=0.15)


def test_regression_form_recovers_the_gradient_exactly_on_a_plane():
    rng = np.random.default_rng(2)
    g = np.array([0.5, -1.0, 2.0])
    d = perturbations(rng, 8, 3, 0.1)
    np.testing.assert_allclose(spsa_gradient(d, 2 * d @ g), g, atol=1e-12)


def test_presets_and_overrides():
    assert train_params({}, "paper") == TrainParams()
    best = train_params({}, "best")
    assert best.preset == "best" and best.episodes == PRESETS["best"]["episodes"]
    # the scenario's explicit keys win over the preset's
    assert train_params({"episodes": 7}, "best").episodes == 7
    assert train_params({"episodes": 7, "preset": "best"}).preset == "best"
    with pytest.raises(BvphysError, match="unknown preset"):
        train_params({}, "fastest")
    assert TrainParams().c_k(1) == pytest.approx(0.7)
    assert TrainParams(spsa=SpsaSettings(alpha=0.1, alpha_final=0.01), iterations=11).alpha_k(
        11
    ) == pytest.approx(0.01)


@pytest.mark.parametrize(
    ("table", "fragment"),
    [
        ({"perturbations": 4}, "[training.spsa] perturbations"),
        ({"cma_sigma0": 0.1}, "[training.cmaes] sigma0"),
        ({"spsa": {"c0": -1.0}}, "training.spsa.c0 must be a positive number"),
        ({"spsa": {"perturbation": 4}}, "perturbation"),
        ({"cmaes": {"population": 1}}, "population must be in 2..10000"),
        ({"start_r_min": 2.0}, "give both or neither"),
        ({"sigma_low": 0.0}, "give both or neither"),
        ({"reward": "success", "reward_times": []}, "must not be empty"),
        ({"filter_tau": 0.0}, "filter_tau must be a positive number"),
    ],
)
def test_optimiser_tables_and_absent_settings(table, fragment):
    """Issue 22: the optimisers' settings live in their own tables; a setting not used is
    absent (None), not a sentinel number, and a half-given pair is refused."""
    with pytest.raises(BvphysError) as err:
        train_params(table)
    assert fragment in str(err.value)


def test_presets_merge_the_optimiser_tables_key_by_key():
    p = train_params({"preset": "best", "spsa": {"c0": 0.2}})
    assert p.spsa.c0 == 0.2 and p.spsa.perturbations == 12 and p.spsa.alpha_final == 0.001
    assert TrainParams().start_ring is None and TrainParams().sigma_range is None
    assert train_params({}, "quick-cmaes").cmaes.population == 8

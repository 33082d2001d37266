import numpy as np
import pytest

from bvphys.analysis.evaluate import evaluate, summarize, wilson_interval
from bvphys.model.controllers import LinearController
from bvphys.model.world import World


def test_wilson_interval_known_values():
    # 23/50 (the paper's Fig. 5a), checked against scipy's Wilson interval
    from scipy.stats import binomtest

    ref = binomtest(23, 50).proportion_ci(0.95, method="wilson")
    lo, hi = wilson_interval(23, 50)
    assert lo == pytest.approx(ref.low, abs=1e-6)
    assert hi == pytest.approx(ref.high, abs=1e-6)
    assert wilson_interval(50, 50)[1] == 1.0
    assert wilson_interval(0, 50)[0] == pytest.approx(0.0, abs=1e-12)


def test_summarize_synthetic():
    w = World()
    final = np.array([[0.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [-3.0, 0.0, 1.0]])
    lost = np.array([False, True, False, False])
    s = summarize(w, final, lost)
    assert s["stimulus_at_mean_final_position"] == pytest.approx(4 / (1 + 0.25 * 0.75**2))
    assert s["mean_final_stimulus"] == pytest.approx(np.mean([4, 3.2, 3.2, 4 / 3.25]))
    # S >= 3.3 only at the origin (S = 4); S(+-1, 0) = 3.2 and S(-3, 0) = 1.23 fail
    assert s["successes"] == 1
    assert s["success_rate"] == pytest.approx(0.25)
    assert s["lost_fraction"] == pytest.approx(0.25)
    np.testing.assert_allclose(s["mean_final_pose"], [-0.75, 0.0, 0.25])


def test_evaluate_keys_and_noise_free_determinism():
    rows = evaluate(
        World(),
        LinearController(),
        [0.0, 0.05],
        (-2.8, 0.0, 0.0),
        20,
        8.0,
        0.05,
        np.random.default_rng(0),
    )
    assert [r["sigma"] for r in rows] == [0.0, 0.05]
    for key in (
        "stimulus_at_mean_final_position",
        "mean_final_stimulus",
        "success_rate",
        "success_ci95",
        "mean_final_pose",
        "lost_fraction",
    ):
        assert key in rows[0]
    # sigma = 0: all 20 identical, so the two Table I figures coincide
    assert rows[0]["stimulus_at_mean_final_position"] == pytest.approx(
        rows[0]["mean_final_stimulus"]
    )
    assert rows[0]["stimulus_at_mean_final_position_se"] == pytest.approx(0.0, abs=1e-12)

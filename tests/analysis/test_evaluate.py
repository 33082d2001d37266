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
        start=(-2.8, 0.0, 0.0),
        trajectories=20,
        duration=8.0,
        h=0.05,
        rng=np.random.default_rng(0),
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


def test_evaluate_returns_a_typed_result_with_its_json_and_table_views():
    """Issue 26: evaluate took 8 positional arguments and returned a list of dicts. Now
    the arguments after the first three are keyword-only, and the result is an
    Evaluation of frozen SigmaResult rows with to_dict() and table()."""
    import dataclasses
    import json

    from bvphys import Evaluation, SigmaResult

    res = evaluate(
        World(), LinearController(), [0.0, 0.1], start=(-2.8, 1.2, 0.0), trajectories=50, rng=0
    )
    assert isinstance(res, Evaluation) and len(res) == 2
    assert all(isinstance(r, SigmaResult) for r in res)
    assert res[1].sigma == 0.1 and res[1]["sigma"] == 0.1 and "success_rate" in res[1]
    with pytest.raises(dataclasses.FrozenInstanceError):
        res[0].sigma = 1.0  # type: ignore[misc]
    doc = json.loads(json.dumps(res.to_dict()))
    assert doc[0]["success_ci95"] == list(res[0].success_ci95)
    table = res.table().splitlines()
    assert len(table) == 3 and table[2].split()[0] == "0.100"
    with pytest.raises(TypeError):
        evaluate(World(), LinearController(), [0.1], (-2.8, 1.2, 0.0), 50)  # type: ignore[misc]

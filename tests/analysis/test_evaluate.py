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


def _row(sigma: float, s: float, k: int, n: int, stayed: int, lost: float):
    from bvphys.analysis.evaluate import SigmaResult

    lo, hi = wilson_interval(k, n)
    return SigmaResult(
        sigma=sigma,
        duration=8.0,
        backend="kinematic",
        stimulus_at_mean_final_position=s,
        stimulus_at_mean_final_position_se=0.01,
        mean_final_stimulus=s - 0.1,
        mean_final_stimulus_se=0.02,
        success_rate=k / n,
        success_ci95=(lo, hi),
        successes=k,
        trajectories=n,
        mean_final_pose=(0.1, 0.2, 0.3),
        lost_fraction=lost,
        contact_fraction=0.0,
        stayed_rate=stayed / n,
        stayed_ci95=wilson_interval(stayed, n),
        stayed=stayed,
    )


def test_the_table_view_has_its_columns_in_order_and_width():
    """The text table, written out by hand from its column spec (sigma 6.3f, S 10.4f,
    success 10.1f, the interval right-aligned in 15, stayed 9.1f, lost 7.1f)."""
    from bvphys.analysis.evaluate import Evaluation

    ev = Evaluation((_row(0.1, 3.5, 0, 8, 0, 0.125), _row(0.02, 3.98766, 8, 8, 4, 0.0)))
    assert ev.table().split("\n") == [
        " sigma  S(mean x)  success %          95% CI  stayed %  lost %",
        " 0.100     3.5000        0.0     [0.0, 32.4]       0.0    12.5",
        " 0.020     3.9877      100.0   [67.6, 100.0]      50.0     0.0",
    ]


def test_evaluate_tables_runs_each_table_from_its_start_on_its_own_stream():
    """Table I from (-2.8, 0, 0) with ``trajectories`` vehicles, Table II from
    (-2.8, 1.2, 0) with ``trials``, each on its own child stream of ``ss`` (the same as
    evaluating with those streams directly), on the kinematic backend by default."""
    from bvphys.analysis.evaluate import TABLE1_START, TABLE2_START, evaluate_tables

    world, ctrl = World(), LinearController()
    t1, t2 = evaluate_tables(world, ctrl, [0.1], 2.0, 40, 30, 0.05, 7)
    s1, s2 = np.random.default_rng(7).spawn(2)
    kw = dict(duration=2.0, h=0.05, backend="kinematic")
    r1 = evaluate(world, ctrl, [0.1], start=TABLE1_START, trajectories=40, rng=s1, **kw)
    r2 = evaluate(world, ctrl, [0.1], start=TABLE2_START, trajectories=30, rng=s2, **kw)
    assert t1.to_dict() == r1.to_dict() and t2.to_dict() == r2.to_dict()
    assert t1[0].backend == "kinematic" and t1[0].trajectories == 40 and t2[0].trajectories == 30
    other, _ = evaluate_tables(world, ctrl, [0.1], 2.0, 40, 30, 0.05, 8)
    assert other[0].mean_final_pose != t1[0].mean_final_pose  # the seed matters


def test_a_rows_json_form_has_lists_where_the_row_has_tuples():
    row = _row(0.1, 3.5, 3, 8, 2, 0.0)
    d = row.to_dict()
    assert d["success_ci95"] == list(row.success_ci95) and isinstance(d["success_ci95"], list)
    assert isinstance(d["mean_final_pose"], list) and isinstance(d["stayed_ci95"], list)
    assert d["sigma"] == 0.1 and d["successes"] == 3

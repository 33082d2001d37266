import numpy as np
import pytest

from bvphys.analysis.evaluate import evaluate, summarize, wilson_interval
from bvphys.errors import BvphysError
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


def test_wilson_bounds_are_exact_at_the_ends_and_open_inside():
    """0 successes: the lower bound is 0 exactly; n of n: the upper bound is 1 exactly;
    one success or one failure moves them off the ends; n = 1 is allowed, 0 refused."""
    for n in (1, 7, 13, 50, 2000):
        assert wilson_interval(0, n)[0] == 0.0 and wilson_interval(n, n)[1] == 1.0
        assert 0.0 < wilson_interval(1, n)[0] < 1 / n
        if n > 1:
            assert 1 - 1 / n < wilson_interval(n - 1, n)[1] < 1.0
    with pytest.raises(BvphysError, match=r"^a success rate needs at least one trial$"):
        wilson_interval(0, 0)


def _poses(xy: list[tuple[float, float]]) -> np.ndarray:
    return np.array([[x, y, 0.3] for x, y in xy])


def test_summarize_against_its_definitions_written_out():
    """S at the mean final position with the delta-method SE ``sqrt(g C g / n)`` (g the
    gradient of S at the mean, C the sample covariance), the mean of S with its SE, success
    counting S >= threshold (equality included), contacts as the fraction touching."""
    world = World()
    stim = world.stimulus
    xy = [(0.1, 0.2), (-0.4, 0.3), (0.5, -0.6), (1.5, 0.9), (-2.0, 0.1)]
    p = _poses(xy)
    s = stim.value(p[:, 0], p[:, 1])
    threshold = float(s[2])  # one vehicle exactly at the threshold
    out = summarize(world, p, np.array([0, 1, 0, 0, 1], bool), threshold, np.array([0, 2, 1, 0, 0]))
    m = p[:, :2].mean(axis=0)
    g = np.array(stim.grad(m[0], m[1]))
    C = np.cov(p[:, :2].T)
    assert out["stimulus_at_mean_final_position"] == pytest.approx(float(stim.value(*m)), rel=1e-15)
    assert out["stimulus_at_mean_final_position_se"] == pytest.approx(
        np.sqrt(g @ C @ g / 5), rel=1e-12
    )
    assert out["mean_final_stimulus"] == pytest.approx(s.mean(), rel=1e-15)
    assert out["mean_final_stimulus_se"] == pytest.approx(s.std(ddof=1) / np.sqrt(5), rel=1e-12)
    k = int((s >= threshold).sum())
    assert out["successes"] == k and out["success_rate"] == k / 5
    assert list(out["success_ci95"]) == list(wilson_interval(k, 5))
    assert out["lost_fraction"] == 0.4 and out["contact_fraction"] == 0.4
    assert out["mean_final_pose"] == pytest.approx(p.mean(axis=0).tolist(), rel=1e-15)
    assert out["trajectories"] == 5 and "stayed_rate" not in out
    # with the window's least stimuli: arrived and stayed, equality included
    low = np.array([3.0, threshold, 3.9, 1.0, threshold - 1e-12])
    stayed = summarize(world, p, np.zeros(5, bool), threshold, None, low)
    want = int((low >= threshold).sum())
    assert stayed["stayed"] == want and stayed["stayed_rate"] == want / 5
    assert stayed["contact_fraction"] == 0.0


def test_summarize_of_one_and_of_two_vehicles():
    """One vehicle: both standard errors 0 (no spread to measure), not NaN; two: the
    sample formulas."""
    world = World()
    one = summarize(world, _poses([(0.5, 0.5)]), np.zeros(1, bool))
    assert one["stimulus_at_mean_final_position_se"] == 0.0 and one["mean_final_stimulus_se"] == 0.0
    two = summarize(world, _poses([(0.5, 0.5), (1.0, -0.2)]), np.zeros(2, bool))
    s = world.stimulus.value(np.array([0.5, 1.0]), np.array([0.5, -0.2]))
    assert two["mean_final_stimulus_se"] == pytest.approx(s.std(ddof=1) / np.sqrt(2), rel=1e-12)
    assert two["stimulus_at_mean_final_position_se"] > 0


@pytest.mark.parametrize("duration", [1.0, 3.0])
def test_the_window_is_the_last_stretch_of_one_run(duration):
    """``arrivals``: the final poses of one recorded run with the same draws, the least
    true S over its last ``window`` (all of it when the run is shorter), and a state
    that continues the run; at two times of one run, each time's pose and window."""
    from bvphys.analysis.evaluate import arrivals
    from bvphys.model.params import steps_for
    from bvphys.sim.rollout import simulate

    world, ctrl, h, window = World(), LinearController(), 0.05, 2.0
    p0 = np.tile([-2.8, 1.2, 0.0], (6, 1))
    ref = simulate(world, ctrl, p0, duration, h, np.random.default_rng(4), sigma=0.1)
    rng = np.random.default_rng(4)
    got = arrivals(world, ctrl, p0, (duration,), h, rng, window=window, sigma=0.1)
    np.testing.assert_array_equal(got.poses[0], ref.final_poses)
    k0 = steps_for(duration - window, h) if duration > window else 0
    path = ref.poses[k0:]
    np.testing.assert_array_equal(
        got.low[0], world.stimulus.value(path[..., 0], path[..., 1]).min(0)
    )
    assert got.state.steps == ref.state.steps
    more = simulate(world, ctrl, None, 1.0, h, None, state=got.state, sigma=0.1)
    whole = simulate(world, ctrl, p0, duration + 1.0, h, np.random.default_rng(4), sigma=0.1)
    np.testing.assert_array_equal(more.final_poses, whole.final_poses)
    # a run handed a state continues it, its times counted from the state
    cont = arrivals(world, ctrl, None, (1.0,), h, None, window=window, state=got.state, sigma=0.1)
    np.testing.assert_array_equal(cont.poses[0], whole.final_poses)
    # two times of one run: each the run's pose there, each window its own
    longer = simulate(world, ctrl, p0, duration + 3.0, h, np.random.default_rng(4), sigma=0.1)
    rng = np.random.default_rng(4)
    two = arrivals(world, ctrl, p0, (duration, duration + 3.0), h, rng, window=window, sigma=0.1)
    n1, n2 = steps_for(duration, h), steps_for(duration + 3.0, h)
    np.testing.assert_array_equal(two.poses[0], longer.poses[n1])
    np.testing.assert_array_equal(two.poses[1], longer.poses[n2])
    tail = longer.poses[n2 - steps_for(window, h) :]
    np.testing.assert_array_equal(
        two.low[1], world.stimulus.value(tail[..., 0], tail[..., 1]).min(0)
    )


def test_the_window_on_the_physics_backend_is_the_same_run():
    from bvphys.analysis.evaluate import arrivals
    from bvphys.sim.rollout import simulate

    world, ctrl, h = World(), LinearController(), 0.05
    p0 = np.tile([-2.8, 1.2, 0.0], (3, 1))
    kw = dict(sigma=0.05, backend="physics")
    ref = simulate(world, ctrl, p0, 3.0, h, np.random.default_rng(2), **kw)
    got = arrivals(world, ctrl, p0, (3.0,), h, np.random.default_rng(2), window=2.0, **kw)
    np.testing.assert_array_equal(got.poses[0], ref.final_poses)
    path = ref.poses[20:]
    np.testing.assert_array_equal(
        got.low[0], world.stimulus.value(path[..., 0], path[..., 1]).min(0)
    )


def test_evaluate_defaults_and_its_stay_window():
    """The documented defaults (8 s, h = 0.05) and the stay window passed on."""
    world, ctrl, start = World(), LinearController(), (-2.8, 1.2, 0.0)
    a = evaluate(world, ctrl, [0.1], start=start, trajectories=60, rng=3)
    b = evaluate(world, ctrl, [0.1], start=start, trajectories=60, rng=3, duration=8.0, h=0.05)
    assert a.to_dict() == b.to_dict() and a[0].duration == 8.0
    short = evaluate(world, ctrl, [0.1], start=start, trajectories=60, rng=3, stay_window=0.5)
    assert short[0].stayed_rate != a[0].stayed_rate
    assert short[0].success_rate == a[0].success_rate


def test_evaluate_counts_obstacle_contacts_on_the_physics_backend():
    from bvphys.model.obstacles import Segment

    wall = World(obstacles=(Segment((-2.5, -1.0), (-2.5, 1.0)),))
    ev = evaluate(
        wall,
        LinearController(),
        [0.0],
        start=(-2.8, 0.0, 0.0),
        trajectories=4,
        duration=1.0,
        backend="physics",
        rng=0,
    )
    assert ev[0].contact_fraction == 1.0


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"trajectories": 0}, "trajectories must be >= 1, got 0"),
        ({"sigmas": []}, "give at least one sigma"),
        ({"sigmas": [[0.1]]}, "give at least one sigma"),
        ({"sigmas": [0.1, -0.1]}, "sigma must be >= 0, got [0.1, -0.1]"),
        ({"sigmas": [np.inf]}, "sigma must be >= 0, got [inf]"),
        ({"start": (1.0, 2.0)}, "the start pose must be X,Y,THETA, got [1.0, 2.0]"),
    ],
)
def test_evaluate_refuses_bad_input_with_its_line(kw, message):
    import re

    args = dict(sigmas=[0.1], start=(-2.8, 1.2, 0.0), trajectories=10) | kw
    sig = args.pop("sigmas")
    with pytest.raises(BvphysError, match=f"^{re.escape(message)}$"):
        evaluate(World(), LinearController(), sig, rng=0, **args)


def test_one_trajectory_is_enough():
    ev = evaluate(World(), LinearController(), [0.0], start=(-2.8, 1.2, 0.0), trajectories=1)
    assert ev[0].trajectories == 1


def test_evaluate_tables_passes_its_step_and_backend_on():
    from bvphys.analysis.evaluate import TABLE1_START, TABLE2_START, evaluate_tables

    world, ctrl = World(), LinearController()
    t1, t2 = evaluate_tables(world, ctrl, [0.05], 2.0, 20, 20, 0.1, 9, backend="sde")
    s1, s2 = np.random.default_rng(9).spawn(2)
    kw = dict(duration=2.0, h=0.1, backend="sde", trajectories=20)
    assert t1.to_dict() == evaluate(world, ctrl, [0.05], start=TABLE1_START, rng=s1, **kw).to_dict()
    assert t2.to_dict() == evaluate(world, ctrl, [0.05], start=TABLE2_START, rng=s2, **kw).to_dict()
    assert t1[0].backend == "sde"


def test_a_row_reads_like_its_json_and_refuses_other_keys():
    row = _row(0.1, 3.5, 3, 8, 2, 0.0)
    assert row["success_ci95"] == list(row.success_ci95) and isinstance(row["success_ci95"], list)
    assert row["sigma"] == 0.1
    with pytest.raises(KeyError, match="nonsense"):
        row["nonsense"]

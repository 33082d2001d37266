"""The sensor filter in every simulator: state, start, segments, the 5-D SDE step."""

import numpy as np
import pytest

from bvphys.analysis.evaluate import TABLE2_START, evaluate
from bvphys.errors import BvphysError
from bvphys.io.controllers import controller_from_json
from bvphys.model.controllers import LinearController, RBFBatch, RBFController
from bvphys.model.filters import SensorFilter
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

H = 0.05
START = np.array([-2.5, 0.8, 0.6])
#: a line that stays positive at every reading these runs see (s < 10): per-wheel and
#: displacement clipping then never bind, so kinematic and sde must agree exactly
POSITIVE = LinearController(a=0.3, s0=10.0, filter=SensorFilter(0.8))


def run(ctrl, backend="kinematic", n=200, t_f=4.0, seed=3, sigma=0.1, **kw):
    return simulate(
        World(),
        ctrl,
        np.tile(START, (n, 1)),
        t_f,
        H,
        np.random.default_rng(seed),
        sigma=sigma,
        backend=backend,
        **kw,
    )


@pytest.mark.parametrize("engine", ["numpy", "auto"])
def test_tau_at_most_h_is_no_filter_bit_for_bit(engine):
    plain = run(LinearController(a=0.3), record=False, engine=engine)
    same = run(LinearController(a=0.3, filter=SensorFilter(H)), record=False, engine=engine)
    np.testing.assert_array_equal(plain.final_poses, same.final_poses)


def test_the_filter_changes_the_run():
    plain = run(LinearController(a=0.3), record=False)
    filt = run(LinearController(a=0.3, filter=SensorFilter(0.8)), record=False)
    assert not np.allclose(plain.final_poses, filt.final_poses)


def test_kinematic_wheels_are_F_of_the_recursion_of_the_readings():
    """The recorded raw readings, filtered by hand from the recorded start, give the
    recorded wheel commands."""
    ctrl = LinearController(a=0.3, filter=SensorFilter(0.8, start="raw"))
    roll = run(ctrl, n=5, t_f=1.0, seed=1)
    q = roll.readings[0].copy()
    for k in range(roll.readings.shape[0]):
        if k:
            q = q + (H / 0.8) * (roll.readings[k] - q)
        np.testing.assert_allclose(roll.wheel_speeds[k], np.maximum(0.3 * (4 - q), 0), rtol=1e-13)
    np.testing.assert_allclose(roll.state.ctrl_state.values, q, rtol=1e-13)


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
def test_a_run_in_segments_continues_the_filter(backend):
    """8 s in one run equals 4 s + 4 s with the filter state handed over (the training
    objective and evaluate's arrival window run in segments; physics runs are never
    split, its bodies' velocities would restart); a second segment that restarts its
    filter (the planted twin) does not."""
    n = 100
    whole = run(POSITIVE, backend, n=n, t_f=8.0, record=False)
    rng = np.random.default_rng(3)
    poses0 = np.tile(START, (n, 1))
    kw = dict(sigma=0.1, backend=backend, record=False)
    head = simulate(World(), POSITIVE, poses0, 4.0, H, rng, **kw)
    tail = simulate(World(), POSITIVE, None, 4.0, H, rng, state=head.state, **kw)
    np.testing.assert_array_equal(tail.final_poses, whole.final_poses)
    rng2 = np.random.default_rng(3)
    head2 = simulate(World(), POSITIVE, poses0, 4.0, H, rng2, **kw)
    restarted = simulate(World(), POSITIVE, head2.final_poses, 4.0, H, rng2, **kw)
    assert not np.allclose(restarted.final_poses, whole.final_poses, atol=1e-6)


def test_kinematic_and_sde_agree_exactly_where_clipping_cannot_bind():
    """With the filter the pose equation has no noise, and the sde backend's split step
    shares the filter recursion with the kinematic one: with F > 0 the trajectories are
    the same to rounding. A planted tau 10% off in one of them is caught, by far."""
    kin = run(POSITIVE, "kinematic", record=False)
    sde = run(POSITIVE, "sde", record=False)
    np.testing.assert_allclose(sde.final_poses, kin.final_poses, rtol=0, atol=1e-9)
    wrong = LinearController(a=0.3, s0=10.0, filter=SensorFilter(0.88))
    off = run(wrong, "sde", record=False)
    assert np.abs(off.final_poses - kin.final_poses).max() > 1e-3


def test_physics_commands_F_of_the_filtered_readings():
    roll = run(LinearController(a=0.3, filter=SensorFilter(0.8, "raw")), "physics", n=3, t_f=0.5)
    q = roll.readings[0].copy()
    for k in range(1, roll.readings.shape[0]):
        q = q + (H / 0.8) * (roll.readings[k] - q)
    np.testing.assert_allclose(roll.wheel_speeds[-1], np.maximum(0.3 * (4 - q), 0), rtol=1e-12)


def test_a_batch_with_a_tau_per_vehicle_matches_each_controller_alone():
    base = RBFController.fit_line(line=LinearController(a=0.3))
    w = np.tile(base.weights_array, (2, 1))
    batch = RBFBatch.stack(base, np.repeat(w, 50, axis=0), np.repeat([0.4, 1.2], 50))
    both = run(batch, n=100, record=False, noise_index=np.tile(np.arange(50), 2))
    for i, tau in enumerate((0.4, 1.2)):
        ctrl = RBFController(base.centres, base.width, base.weights, filter=SensorFilter(tau))
        alone = run(ctrl, n=50, record=False)
        np.testing.assert_allclose(
            both.final_poses[50 * i : 50 * (i + 1)], alone.final_poses, atol=1e-12
        )


def test_auto_engine_runs_a_filtered_controller_in_the_kernels():
    """(Their agreement with numpy: tests/kernels/test_kernels.py.)"""
    ctrl = LinearController(a=0.3, filter=SensorFilter(0.8))
    auto = run(ctrl, engine="auto", record=False).final_poses
    np.testing.assert_array_equal(auto, run(ctrl, engine="compiled", record=False).final_poses)
    np.testing.assert_allclose(auto, run(ctrl, engine="numpy", record=False).final_poses, atol=1e-9)


def test_controller_json_round_trip_with_a_filter():
    for ctrl in (
        LinearController(filter=SensorFilter(0.8)),
        LinearController(a=0.3, filter=SensorFilter(0.5, "raw")),
        RBFController(RBFController.fit_line().centres, 0.4, (1.0,) * 11, filter=SensorFilter(0.7)),
    ):
        assert controller_from_json(ctrl.to_json()) == ctrl


@pytest.mark.parametrize(
    "bad", [{"tau": -1}, {"tau": 0}, {"tau": float("nan")}, {"tau": "x"}, {"t": 1}, [0.8]]
)
def test_bad_filters_in_json_are_refused(bad):
    with pytest.raises(BvphysError):
        controller_from_json({"type": "naive", "filter": bad})


def test_at_zero_noise_a_filtered_line_reaches_the_source_from_table2():
    """Deterministic (sigma = 0): the filtered slow line arrives from the Table II start
    in every trajectory (the lag costs no success without noise)."""
    ctrl = LinearController(a=0.3, filter=SensorFilter(0.8))
    row = evaluate(
        World(),
        ctrl,
        [0.0],
        start=TABLE2_START,
        trajectories=100,
        duration=8.0,
        h=H,
        rng=np.random.default_rng(0),
    )
    assert row[0]["success_rate"] == 1.0

"""`arrivals` and `Rollout.at / between` against a recorded run of the same draws: the
poses at each asked time, the least stimulus over each window, who was lost by then, the
controller state's ``fn`` values; and the refusals with their lines. Deterministic."""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.analysis.evaluate import arrivals
from bvphys.errors import BvphysError
from bvphys.model.controllers import LinearController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from bvphys.sim.saveat import SaveAt

W, C, H = World(), LinearController(), 0.05
P0 = np.array([[-2.8, 1.2, 0.0], [-1.0, 0.5, 3.0], [2.9, -2.9, 0.5]])


def test_arrivals_are_the_recorded_runs_poses_windows_and_losses():
    kw = dict(sigma=0.3, terminate=True)
    got = arrivals(W, C, P0, [1.0, 3.0], H, 7, window=0.5, **kw)
    full = simulate(W, C, P0, 3.0, H, 7, record=True, **kw)
    for j, t in enumerate((1.0, 3.0)):
        k = round(t / H)
        np.testing.assert_array_equal(got.poses[j], full.poses[k])
        seg = full.poses[k - 10 : k + 1]
        np.testing.assert_array_equal(
            got.low[j], W.stimulus.value(seg[..., 0], seg[..., 1]).min(axis=0)
        )
        np.testing.assert_array_equal(got.lost[j], ~full.alive[k])
    assert got.times == (1.0, 3.0)
    # the window is clipped at the run's start
    early = arrivals(W, C, P0, [0.2], H, 7, window=0.5, **kw)
    seg = full.poses[:5]
    np.testing.assert_array_equal(
        early.low[0], W.stimulus.value(seg[..., 0], seg[..., 1]).min(axis=0)
    )


def test_arrivals_keep_fn_of_the_controller_state_at_each_time():
    calls = []

    def fn(state):
        calls.append(state)
        return len(calls)

    got = arrivals(W, C, P0, [0.5, 1.0], H, 3, fn=fn)
    assert got.values == (1, 2)


@pytest.mark.parametrize("times", [[], [0.0], [1.0, -1.0]])
def test_arrivals_refuse_times_not_after_the_start(times):
    with pytest.raises(BvphysError) as err:
        arrivals(W, C, P0, times, H, 3)
    assert str(err.value) == f"arrival times must be > 0, got {[float(t) for t in times]}"


def test_a_rollout_gives_the_kept_poses_and_refuses_the_others():
    roll = simulate(W, C, P0, 2.0, H, 3, save=SaveAt(ts=(1.0,), spans=((0.5, 1.5),)))
    full = simulate(W, C, P0, 2.0, H, 3, record=True)
    np.testing.assert_array_equal(roll.at(1.0), full.poses[20])
    np.testing.assert_array_equal(roll.between(0.5, 1.5), full.poses[10:31])
    np.testing.assert_array_equal(roll.between(1.5, 1.5), full.poses[30:31])
    with pytest.raises(BvphysError) as err:
        roll.at(1.75)
    assert str(err.value) == "the run kept no poses at t = 1.75: ask for it with SaveAt"
    with pytest.raises(BvphysError):
        roll.at(2.5)  # beyond every kept step


def test_the_window_changes_the_least_stimulus_alone():
    """The window decides which recorded steps ``low`` (and so ``stayed``) reads; the
    poses at each time, the losses and the contacts are the same whatever it is (the
    training objective passes 0 for the rewards that do not read it)."""
    kw = dict(sigma=0.3, terminate=True)
    runs = [arrivals(W, C, P0, [1.0, 3.0], H, 7, window=w, **kw) for w in (0.0, 1.0, 2.0)]
    for other in runs[1:]:
        np.testing.assert_array_equal(other.poses, runs[0].poses)
        np.testing.assert_array_equal(other.lost, runs[0].lost)
        np.testing.assert_array_equal(other.success(W), runs[0].success(W))
        np.testing.assert_array_equal(other.contacts, runs[0].contacts)
    assert not np.array_equal(runs[0].low, runs[2].low)


def test_arrival_times_are_the_first_entry_that_stays():
    """Written out by hand: a vehicle above from the start (0), one that enters, leaves
    and enters again for good (the later entry), one that enters and leaves (NaN), one
    below throughout (NaN)."""
    from bvphys.analysis.evaluate import arrival_times

    s = np.array(
        [
            [3.5, 3.0, 3.0, 1.0],
            [3.6, 3.4, 3.4, 1.0],
            [3.9, 3.2, 3.5, 1.0],
            [3.8, 3.3, 3.1, 1.0],
            [3.7, 3.9, 3.0, 1.0],
        ]
    )
    got = arrival_times(s, 0.5)
    np.testing.assert_array_equal(got[:2], [0.0, 1.5])
    assert np.isnan(got[2:]).all()


def test_arrival_times_of_a_run_are_its_recorded_ones():
    """``arrive=True``: each vehicle's time from the recorded run of the same draws, by
    the hand-written rule; NaN exactly where the last pose is below 3.3. Planted twin:
    the first entry (not the one that stays) differs on this run."""
    p0 = np.tile([-2.8, 1.2, 0.0], (40, 1))
    got = arrivals(W, C, p0, [4.0, 10.0], H, 5, window=0.0, arrive=True, sigma=0.15)
    full = simulate(W, C, p0, 10.0, H, 5, record=True, sigma=0.15)
    s = W.stimulus.value(full.poses[..., 0], full.poses[..., 1])
    want = np.full(40, np.nan)
    first = np.full(40, np.nan)
    for b in range(40):
        above = s[:, b] >= 3.3
        if above[-1]:
            k = len(above) - 1
            while k > 0 and above[k - 1]:
                k -= 1
            want[b] = k * H
        if above.any():
            first[b] = np.argmax(above) * H
    np.testing.assert_array_equal(got.arrive, want)
    np.testing.assert_array_equal(np.isnan(got.arrive), ~got.success(W)[1])
    assert np.isfinite(got.arrive).sum() >= 10
    assert not np.array_equal(first, want, equal_nan=True)
    assert arrivals(W, C, p0, [1.0], H, 5).arrive is None

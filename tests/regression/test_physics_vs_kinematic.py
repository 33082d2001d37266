"""The physics backend against the kinematic reference (same noise draws)."""

import numpy as np
import pytest

from bvphys.analysis.evaluate import evaluate
from bvphys.model.controllers import LinearController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

STARTS = np.array(
    [[-2.8, 0.0, 0.0], [-2.8, 1.2, 0.0], [2.0, -2.0, 2.0], [1.0, 2.0, -2.0], [0.0, -2.5, 1.2]]
)


def test_noise_free_trajectories_agree_pose_by_pose():
    """Stiff servos, no obstacles, sigma = 0: max position error over 8 s below 0.02 from
    the paper's starts and from others heading roughly at the source."""
    a = simulate(World(), LinearController(), STARTS, 8.0, 0.05, np.random.default_rng(0))
    b = simulate(
        World(), LinearController(), STARTS, 8.0, 0.05, np.random.default_rng(0), backend="physics"
    )
    err = np.hypot(*(a.poses[..., :2] - b.poses[..., :2]).transpose(2, 0, 1))
    assert err.max() < 0.02, err.max(axis=0)


def test_difference_is_the_euler_step_and_shrinks_with_h():
    """The residual difference is the Euler step's O(h) error (the chord of each step
    against the physical arc), so it shrinks as h does, from sharp-turn starts too."""
    rng = np.random.default_rng(3)
    xy = rng.uniform(-3, 3, (60, 2))
    p0 = np.column_stack([xy, np.arctan2(-xy[:, 1], -xy[:, 0]) + rng.uniform(-0.8, 0.8, 60)])
    errs = []
    for h in (0.05, 0.0125):
        a = simulate(World(), LinearController(), p0, 4.0, h, np.random.default_rng(0))
        b = simulate(
            World(), LinearController(), p0, 4.0, h, np.random.default_rng(0), backend="physics"
        )
        errs.append(np.median(np.hypot(*(a.poses[-1, :, :2] - b.poses[-1, :, :2]).T)))
    assert errs[1] < errs[0] / 2.5, errs


@pytest.mark.parametrize(
    "start, n, key", [((-2.8, 0.0, 0.0), 4000, "t1"), ((-2.8, 1.2, 0.0), 2000, "t2")]
)
def test_tables_agree_within_monte_carlo_error(start, n, key):
    """Table I / II figures for the naive line at sigma = 0.05 and 0.1, 8 s: within 4
    combined standard errors (ensembles treated as independent) plus 0.02 (Table I) or 2
    points (Table II) for the O(h) step difference above."""
    rows = {}
    for backend in ("kinematic", "physics"):
        rows[backend] = evaluate(
            World(),
            LinearController(),
            [0.05, 0.1],
            start=start,
            trajectories=n,
            duration=8.0,
            h=0.05,
            rng=np.random.default_rng(11),
            backend=backend,
        )
    for a, b in zip(rows["kinematic"], rows["physics"]):
        if key == "t1":
            k = "stimulus_at_mean_final_position"
            se = np.hypot(a[k + "_se"], b[k + "_se"])
            assert abs(a[k] - b[k]) < 4 * se + 0.02, (a["sigma"], a[k], b[k], se)
        else:
            p = 0.5 * (a["success_rate"] + b["success_rate"])
            se = np.sqrt(2 * p * (1 - p) / n)
            assert abs(a["success_rate"] - b["success_rate"]) < 4 * se + 0.02

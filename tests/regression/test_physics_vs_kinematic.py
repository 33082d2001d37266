"""The physics backend against the kinematic reference (same noise draws: paired)."""

import numpy as np
from scipy.stats import chi2

from bvphys.model.controllers import LinearController
from bvphys.model.params import VehicleParams
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from tests.regression.test_kinematic_vs_sde import final_s, mean_se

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


def first_order_chi2(world_physics: World, n: int = 4000, seed: int = 11) -> float:
    """The p-value that the paired (physics - kinematic) gap of the final true S is the
    Euler step's O(h) error alone, over the tables' starts and sigma = 0.05, 0.1.

    Each setting's gap G(h) is the mean over ``n`` trajectories that share their draws
    (paired SE); if G is c h, G(h / 4) - G(h) / 4 is zero, and its z (the two gaps'
    independent paired SEs) is standard normal. The four squared z sum to a chi-squared
    with 4 degrees of freedom."""
    stat = 0.0
    for start in ((-2.8, 0.0, 0.0), (-2.8, 1.2, 0.0)):
        for sigma in (0.05, 0.1):
            gaps = []
            for h in (0.05, 0.0125):
                kin = final_s(World(), LinearController(), start, n, sigma, seed, "kinematic", h)
                phy = final_s(
                    world_physics, LinearController(), start, n, sigma, seed, "physics", h
                )
                gaps.append(mean_se(phy - kin))
            (g1, se1), (g4, se4) = gaps
            stat += ((g4 - g1 / 4) / np.hypot(se4, se1 / 4)) ** 2
    return float(chi2.sf(stat, 4))


def test_the_tables_differ_by_the_euler_step_alone():
    """Table I / II settings with noise (the naive line, 8 s, 4000 paired trajectories):
    the physics and kinematic runs share their draws, and their paired gap in final S
    (about -0.02 at h = 0.05, 4 paired SE) is the O(h) chord-against-arc error, so a
    quarter of the step leaves a quarter of it. Fails at p < 1e-3 (false alarm 1e-3, seed
    11). Resolves a step-independent error of about 0.015 in S per setting (the paired SEs
    are 0.003-0.008); the noise-free pose test above is the finer guard for the model's
    terms. Replaces an unpaired 4 SE + 0.02 band, whose 0.02 was not derived."""
    assert first_order_chi2(World()) > 1e-3


def test_the_first_order_check_catches_a_wrong_wheelbase():
    """Planted twin: the physics vehicle's wheelbase 0.055 against the kinematic 0.045 (a
    model error that does not shrink with h) fails it (measured p 4.5e-11; with 0.05,
    an 11% error, p 4e-4: about the smallest it resolves; unchanged, p 0.74)."""
    assert first_order_chi2(World(vehicle=VehicleParams(wheelbase=0.055))) < 1e-3

"""The kinematic backend against the sde backend (eq. 5), trajectory by trajectory.

Both draw the same standard normals for the same seed, so the comparison is *paired*:
the statistic is the mean of the per-trajectory difference of the final true stimulus,
with the standard error of that difference (5-100 times smaller than that of two
independent ensembles). Tests fail at 4 paired standard errors (two-sided false alarm
about 6e-5 each under a normal approximation); seeds are stated.

The gap and its cause (docs, research/clipping-gap.md): the kinematic backend clips each
wheel at zero (MODEL.md), eq. (5) has no per-wheel clipping. With clipping switched off
(``VehicleParams(clip_wheels=False)``, which also drops the sde backend's forward clip)
the two agree to the paired error; with it, the kinematic vehicles end closer to the
source: +0.0289 (paired SE 0.0039) in mean final S at sigma = 0.1 and +0.0174 (0.0031)
at sigma = 0.06, measured on 16000 trajectories with seeds 101-104 (not the seeds below;
with the earlier numpy-Generator noise the same runs gave +0.0387 (0.0040) and +0.0156
(0.0030), within their Monte Carlo error of these). The size is held to MODEL.md's
stated gap (+0.02 at 0.06, +0.035 at 0.1, each +- 0.005), as the power suite holds it:
the 4-SE band of the difference (our paired SE and the stated allowance) resolves a
size error of about 0.025 at 0.1. The size check runs 16000 paired
trajectories (seed 8): at sigma = 0.1 the gap is then about 7 SE, so "clearly there"
(> 4 SE) fails by chance with probability below 1e-3.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import ArrayLike

from bvphys.model.controllers import Controller, LinearController
from bvphys.model.params import VehicleParams
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from tests.regression.stated import CLIPPING_GAP

Z = 4.0
N = 4000
P0 = np.array([-2.8, 0.0, 0.0])
#: The gap MODEL.md states (`tests.regression.stated`): sigma -> (gap, allowance). Our own
#: measurement (+0.0289, paired SE 0.0039, at 0.1; +0.0174 (0.0031) at 0.06, seeds
#: 101-104) is not the target.
STATED = CLIPPING_GAP
#: Trajectories of the gap's size check (SE ~ 0.0039 at sigma = 0.1).
N_GAP = 16_000


def final_s(
    world: World,
    ctrl: Controller,
    start: ArrayLike,
    n: int,
    sigma: float,
    seed: int,
    backend: str,
    h: float = 0.05,
) -> np.ndarray:
    """True stimulus ``(n,)`` at the final poses of ``n`` vehicles after 8 s from
    ``start``; the same ``seed`` gives every backend the same draws (paired)."""
    r = simulate(
        world,
        ctrl,
        np.tile(start, (n, 1)),
        8.0,
        h,
        np.random.default_rng(seed),
        sigma=sigma,
        backend=backend,
        record=False,
    )
    f = r.final_poses
    return world.stimulus.value(f[:, 0], f[:, 1])


def mean_se(d: np.ndarray) -> tuple[float, float]:
    """Mean of the per-trajectory differences ``d`` and its (paired) standard error."""
    return float(d.mean()), float(d.std(ddof=1) / np.sqrt(d.size))


def paired_gap(
    world_kin: World,
    world_sde: World,
    sigma: float,
    seed: int,
    h_sde: float = 0.05,
    n: int = N,
) -> tuple[float, float]:
    """Mean and standard error of (kinematic - sde) final true stimulus, same draws."""
    line = LinearController()
    kin = final_s(world_kin, line, P0, n, sigma, seed, "kinematic")
    sde = final_s(world_sde, line, P0, n, sigma, seed, "sde", h_sde)
    return mean_se(kin - sde)


UNCLIPPED = World(vehicle=VehicleParams(clip_wheels=False))


@pytest.mark.parametrize("sigma", [0.06, 0.1])
def test_unclipped_kinematic_and_sde_agree_trajectory_by_trajectory(sigma: float) -> None:
    gap, se = paired_gap(UNCLIPPED, UNCLIPPED, sigma, seed=7)
    assert abs(gap) <= Z * se + 1e-12, (gap, se)


@pytest.mark.parametrize("sigma", [0.06, 0.1])
def test_clipping_explains_the_gap_and_its_size_holds(sigma: float) -> None:
    gap, se = paired_gap(World(), World(), sigma, seed=8, n=N_GAP)
    assert gap > 0
    # the same size as stated (independent seeds): 4 SE of the difference of the two
    stated, allowance = STATED[sigma]
    assert abs(gap - stated) <= Z * np.hypot(se, allowance), (gap, se)
    if sigma == 0.1:
        assert gap > Z * se  # clearly there at high noise


def test_the_paired_check_catches_a_planted_error() -> None:
    """Planted error: the kinematic wheels clipped while eq. (5) is not (the gap put back
    in one backend only). The unclipped pair's agreement check must fail on it.

    Errors that decorrelate the pairs (a different step h in one backend) make the paired
    error as large as the independent one, and this mean-difference check has little
    power against them; the moment checks are the ones for those."""
    gap, se = paired_gap(World(), UNCLIPPED, 0.1, seed=7)
    assert abs(gap) > Z * se, ("clipping in one backend only", gap, se)


def _rbf_gap(amp: float, seed: int, n: int = 8000) -> tuple[float, float]:
    """Paired (kinematic - sde) final S, unclipped, for the RBF fit of 0.3 (4 - s) with an
    alternating ripple of ``amp`` (speed units) on its weights, from the Table II start."""
    from bvphys.model.controllers import RBFController

    base = RBFController.fit_line(line=LinearController(a=0.3))
    ctrl = base.with_weights(base.weights_array + amp * (-1.0) ** np.arange(base.n))
    start = [-2.8, 1.2, 0.0]
    kin = final_s(UNCLIPPED, ctrl, start, n, 0.1, seed, "kinematic")
    return mean_se(kin - final_s(UNCLIPPED, ctrl, start, n, 0.1, seed, "sde"))


def test_an_F_that_varies_on_the_reading_noise_scale_separates_the_models() -> None:
    """Why controllers learnt on one backend do not match on the other (README,
    "Learnt controllers: a second, larger gap"): eq. (5) keeps F and F' at the true
    reading, the kinematic wheel is F of the noisy reading (noise sd sigma / sqrt(h) =
    0.45 at sigma 0.1). For the smooth fit of a line they agree (within 4 paired SE,
    seed 9); with a ripple of 0.6 on the weights (bumps 0.4 apart, like a learnt F's) the
    unclipped models differ by more than 4 paired SE (seed 9; measured +0.088, SE 0.015
    on 4000 with seed 7): the planted twin of the agreement."""
    smooth, se0 = _rbf_gap(0.0, 9)
    rippled, se1 = _rbf_gap(0.6, 9)
    assert abs(smooth) <= Z * se0, (smooth, se0)
    assert abs(rippled) > Z * se1, (rippled, se1)

"""The naive controller against the paper's Tables I and II (MODEL.md settings, 8 s).

These are reproduction checks, not the guards of the model: the paper's numbers carry
their own sampling error (Table II: 50 trajectories, about 7 points) and our wheelbase was
fitted to them (MODEL.md), so they resolve only large errors (stated per test). The
guards are the paired cross-model checks (`test_kinematic_vs_sde.py`, the power suite)
and, here, the paired kinematic-vs-sde agreement over the tables' settings.
"""

import numpy as np
import pytest
from scipy.stats import chi2

from bvphys.analysis.evaluate import evaluate
from bvphys.model.controllers import LinearController
from bvphys.model.params import VehicleParams
from bvphys.model.world import World
from tests.regression.stated import PAPER_TABLE2_TRIALS, TABLE1_RMSE, UNCLIPPED_AGREEMENT
from tests.regression.test_kinematic_vs_sde import final_s, mean_se

SIGMAS = [round(0.01 * i, 2) for i in range(11)]
PAPER_T1 = [3.979, 3.980, 3.985, 3.991, 3.979, 3.991, 3.711, 3.647, 2.967, 2.821, 2.415]
PAPER_T2 = [100, 100, 100, 100, 92, 90, 80, 68, 62, 54, 46]


def _naive_rows(start, trajectories, seed):
    """The naive line's figures per sigma from ``start``, kinematic, 8 s at h = 0.05."""
    return evaluate(
        World(), LinearController(), SIGMAS, start=start, trajectories=trajectories,
        duration=8.0, h=0.05, rng=np.random.default_rng(seed), backend="kinematic",
    )  # fmt: skip


@pytest.fixture(scope="module")
def table1():
    return {"kinematic": _naive_rows((-2.8, 0.0, 0.0), 4000, 2019)}


@pytest.fixture(scope="module")
def table2():
    return {"kinematic": _naive_rows((-2.8, 1.2, 0.0), 2000, 2020)}


def test_table1_naive_reproduces_the_paper(table1):
    """RMSE over the 11 sigmas of the stimulus at the mean final position against Table I,
    held to MODEL.md's stated fit ("about 0.1", `stated.TABLE1_RMSE`): at most 0.15.
    Measured 0.148 with seed 2019 (the misfit is systematic, the 4-SE Monte Carlo error of
    each entry is 0.02-0.2 at sigma >= 0.05): a reproduction at the edge of the stated fit,
    not a guard; it resolves an error that moves the table by about 0.1 in RMS."""
    assert table1_rmse(table1) <= sum(TABLE1_RMSE), table1_rmse(table1)


def table1_rmse(table1, shift: float = 0.0) -> float:
    """RMSE of our Table I (moved by ``shift``) against the paper's."""
    ours = np.array([r["stimulus_at_mean_final_position"] for r in table1["kinematic"]])
    return float(np.sqrt(np.mean((ours + shift - np.array(PAPER_T1)) ** 2)))


def test_the_table1_check_catches_a_shifted_table(table1):
    """Planted twin: our table moved by -0.15 in S (an error of the size the check is
    stated to resolve, on top of the measured misfit) fails it."""
    assert table1_rmse(table1, -0.15) > sum(TABLE1_RMSE)


def table2_chi2(rates: list[float], n_ours: int) -> float:
    """Sum over the sigmas of the squared z of (ours - paper) success rate, each with the
    binomial SE of both (the paper's 50 trials and ours, the common rate the pooled one);
    sigmas where both are at 0 or 100% carry no information and are left out. Under the
    hypothesis that our model is the paper's it is chi-squared with that many degrees of
    freedom."""
    stat, dof = 0.0, 0
    for ours, paper in zip(rates, PAPER_T2):
        n0 = PAPER_TABLE2_TRIALS
        p = (n0 * paper / 100 + n_ours * ours) / (n0 + n_ours)
        if 0.0 < p < 1.0:
            se = np.sqrt(p * (1 - p) * (1 / n0 + 1 / n_ours))
            stat += ((ours - paper / 100) / se) ** 2
            dof += 1
    return float(chi2.sf(stat, dof)) if dof else 1.0


def test_table2_naive_reproduces_the_paper(table2):
    """Pooled chi-squared over the sigmas of ours (2000 trials) against Table II (50
    trials): fails at a p-value below 1e-3 (false alarm 1e-3, seed 2020). Its power is the
    paper's: a shift of all informative rates by about 11 points reaches the limit (the 7
    rates between 46 and 92% with SEs of 4-7 points), the 10-point band it replaces
    resolved no better and had no stated false-alarm rate."""
    rates = [r["success_rate"] for r in table2["kinematic"]]
    assert table2_chi2(rates, 2000) > 1e-3, rates


def test_the_table2_check_catches_a_shifted_table(table2):
    """Planted twin: our rates moved down by 15 points (the size the check is stated to
    resolve, with margin) fail it."""
    rates = [max(r["success_rate"] - 0.15, 0.0) for r in table2["kinematic"]]
    assert table2_chi2(rates, 2000) < 1e-3, rates


UNCLIPPED = World(vehicle=VehicleParams(clip_wheels=False))


def paired_table_gaps(world_kin: World, world_sde: World) -> list[tuple[float, float, float]]:
    """(sigma, mean, paired SE) of kinematic - sde final true S over the tables' sigmas and
    both tables' starts (4000 trajectories each, one seed per sigma: paired draws)."""
    line = LinearController()
    out = []
    for start in ((-2.8, 0.0, 0.0), (-2.8, 1.2, 0.0)):
        for i, sigma in enumerate(SIGMAS):
            seed = 500 + i
            kin = final_s(world_kin, line, start, 4000, sigma, seed, "kinematic")
            sde = final_s(world_sde, line, start, 4000, sigma, seed, "sde")
            out.append((sigma, *mean_se(kin - sde)))
    return out


def test_sde_and_kinematic_agree_for_the_naive_line():
    """MODEL.md: unclipped, eq. (5) and the kinematic vehicle "agree to the third digit":
    over the tables' 11 sigmas and both starts the paired mean gap of the final true S
    lies within 4 paired SEs (the two share their draws) plus `UNCLIPPED_AGREEMENT`
    (0.005). 22 comparisons at a two-sided 6e-5 each: false alarm below 1.4e-3 (seeds
    500-510). Measured: 0.0016 at low noise (deterministic: the sensors' mean reading is
    S at the centre plus an O(delta^2) curvature term, which eq. (5) leaves out), within
    0.001 from sigma = 0.04. The clipped tables differ by MODEL.md's clipping gap, held
    to its stated size by `test_kinematic_vs_sde.py`. Resolves a gap of 0.005 + 4 paired
    SE (the SE is 1e-6 to 1e-3 here)."""
    for sigma, gap, se in paired_table_gaps(UNCLIPPED, UNCLIPPED):
        assert abs(gap) <= 4 * se + UNCLIPPED_AGREEMENT, (sigma, gap, se)


def test_the_paired_table_check_catches_clipping_in_one_model():
    """Planted twin: the kinematic wheels clipped and eq. (5) not (MODEL.md's clipping gap
    put in one backend: +0.012 at sigma = 0.02, paired SE 1e-4) fails the agreement."""
    bad = [
        (sigma, gap, se)
        for sigma, gap, se in paired_table_gaps(World(), UNCLIPPED)
        if abs(gap) > 4 * se + UNCLIPPED_AGREEMENT
    ]
    assert bad, "clipping in one backend only passed"

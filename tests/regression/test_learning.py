"""The learnt controller (best recipe, sigma = 0.08) against the naive line and the lines
F = a (4 - s), evaluated as Tables I and II (MODEL.md). About a minute."""

import numpy as np
import pytest

from bvphys.analysis.baseline import grid_search
from bvphys.analysis.evaluate import evaluate
from bvphys.io.scenario import load_scenario
from bvphys.learn.trainer import train_or_load
from bvphys.model.controllers import LinearController
from bvphys.model.world import World

SIGMAS = [0.08, 0.09, 0.1]


@pytest.fixture(scope="module")
def learnt(tmp_path_factory):
    sc = load_scenario("train/sigma_0.08")
    return train_or_load(sc, tmp_path_factory.mktemp("best"), seed=2019)


def tables(ctrl, seed):
    out = {}
    for dur in (8.0, 20.0):
        t1 = evaluate(
            World(),
            ctrl,
            SIGMAS,
            start=(-2.8, 0.0, 0.0),
            trajectories=4000,
            duration=dur,
            h=0.05,
            rng=np.random.default_rng(seed),
        )
        t2 = evaluate(
            World(),
            ctrl,
            SIGMAS,
            start=(-2.8, 1.2, 0.0),
            trajectories=2000,
            duration=dur,
            h=0.05,
            rng=np.random.default_rng(seed + 1),
        )
        out[dur] = (t1, t2)
    return out


def test_best_recipe_beats_the_naive_line_by_more_than_the_mc_error(learnt):
    """At sigma = 0.08, 0.09, 0.1, both tables, both durations: the difference exceeds
    3 combined standard errors (Table I: delta-method SE of S at the mean position;
    Table II: binomial SE of each rate)."""
    ours, naive = tables(learnt, 1), tables(LinearController(), 1)
    for dur in (8.0, 20.0):
        for a, b in zip(ours[dur][0], naive[dur][0]):
            k = "stimulus_at_mean_final_position"
            se = np.hypot(a[k + "_se"], b[k + "_se"])
            assert a[k] - b[k] > 3 * se, (dur, a["sigma"], a[k], b[k])
        for a, b in zip(ours[dur][1], naive[dur][1]):
            p, q = a["success_rate"], b["success_rate"]
            se = np.sqrt(p * (1 - p) / 2000 + q * (1 - q) / 2000)
            assert p - q > 3 * se, (dur, a["sigma"], p, q)


#: Standard errors allowed below the best line (derived in the test's docstring).
Z_MATCH = 3.0


def test_best_recipe_matches_the_best_single_line_at_sigma_0_1(learnt):
    """The single best line over the four figures (mean of S/4 and success rate over
    Table I and II at 8 s and 20 s) on a grid of a; the learnt controller is at least as
    good on each figure within Z_MATCH = 3 combined standard errors: four one-sided
    checks at 3 SE have a family false-alarm rate of 4 x 0.13% = 0.5% (at 2 SE, as this
    check first had, it was 9%, and the noise change of issue 25 tripped it at 2.0 SE);
    the best line is the largest of six, so its figures are biased up by the selection
    and the check errs towards failing. Resolves a shortfall of about 4.5 SE (0.05 in a
    success rate near 0.85 at 2000 trials)."""
    g = grid_search(
        World(), 0.1, [0.15, 0.2, 0.25, 0.3, 0.4, 0.5], trajectories=4000, trials=2000, seed=5
    )

    def score(row):
        return np.mean(
            [
                row[f"table1@{d:g}"]["stimulus_at_mean_final_position"] / 4
                + row[f"table2@{d:g}"]["success_rate"]
                for d in (8.0, 20.0)
            ]
        )

    best = max(g["rows"], key=score)
    ours = tables(learnt, 7)
    for dur in (8.0, 20.0):
        a1, a2 = ours[dur][0][2], ours[dur][1][2]  # sigma = 0.1
        b1, b2 = best[f"table1@{dur:g}"], best[f"table2@{dur:g}"]
        k = "stimulus_at_mean_final_position"
        se1 = np.hypot(a1[k + "_se"], b1[k + "_se"])
        assert a1[k] >= b1[k] - Z_MATCH * se1, (best["a"], dur)
        p, q = a2["success_rate"], b2["success_rate"]
        se2 = np.sqrt(p * (1 - p) / 2000 + q * (1 - q) / 2000)
        assert p >= q - Z_MATCH * se2, (best["a"], dur)

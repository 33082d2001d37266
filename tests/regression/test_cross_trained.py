"""Controllers trained on one backend, judged on both (issue 13 (b)).

Issue 13 asked that a controller trained on the sde backend and one trained on the
kinematic backend (same seed, same settings) perform the same on each other's backend.
Measured (README, "Learnt controllers: a second, larger gap"), they do not, and not by a
little: CMA-ES on the sde backend (eq. 5, which keeps F, F' and F'' at the *true*
reading) finds weights that succeed there and fail on the kinematic vehicle, whose wheels
are F of the *noisy* reading (noise sd sigma / sqrt(h) = 0.45 at sigma 0.1, wider than
the RBF's 0.4-wide bumps). Seeds 1-4 of the run below, with the counter-based noise
(2026-12-17, `examples/cross_backend.py table`): 81.1 / 74.2 / 84.5 / 83.0% on sde
against 50.4 / 48.6 / 80.5 / 42.8% on kinematic (4000 trajectories each).

The check is paired: both backends draw the same standard normals for the same seed,
so the per-trajectory difference of the success indicators has its own standard error.
It fires at 4 paired SE (one-sided false alarm about 3e-5 under a normal approximation)
and needs a gap of at least 20 points as well (seed 1: measured +30.7 points, paired SE
0.9; its weights ripple: +0.95, -0.75, +0.64 on the centres 0-0.8; with numpy's Generator
noise, the run before issue 25, +41.3 points). Its twin: on the same noise, the smooth
fit of the line 0.3 (4 - s) that CMA-ES starts from does not fire it (measured -0.8
points, paired SE 0.37), so the check does not fire on every RBF and what it catches is
what training on eq. (5) learnt.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from bvphys.analysis.evaluate import TABLE2_START
from bvphys.io.scenario import load_scenario
from bvphys.learn.trainer import train_or_load
from bvphys.model.controllers import Controller, LinearController, RBFController
from bvphys.model.params import SUCCESS_THRESHOLD
from bvphys.model.world import World
from tests.regression.test_kinematic_vs_sde import final_s, mean_se

Z = 4.0
N = 4000
SIGMA = 0.1
#: CMA-ES on Table II success at 8 s from the Table II start: the issue's "same settings"
#: on a budget that trains in seconds (60 generations x 16 candidates x 300 episodes).
SETTINGS = {
    "t_f": 8.0,
    "reward_times": (8.0,),
    "start_pose": TABLE2_START,
    "iterations": 60,
    "episodes": 300,
}


def _gap(ctrl: Controller) -> tuple[float, float]:
    """Paired (sde - kinematic) success rate and its standard error."""
    ok = {
        b: (final_s(World(), ctrl, TABLE2_START, N, SIGMA, 5, b) >= SUCCESS_THRESHOLD)
        for b in ("sde", "kinematic")
    }
    return mean_se(ok["sde"].astype(np.float64) - ok["kinematic"])


def _fires(gap: float, se: float) -> bool:
    """The check: sde ahead by more than 4 paired SE and by at least 20 points."""
    return gap > max(Z * se, 0.20)


def test_cmaes_on_the_sde_backend_finds_an_F_that_fails_on_the_kinematic_vehicle(
    tmp_path: Path,
) -> None:
    sc = load_scenario("train/sigma_0.1_cmaes")
    sc = replace(sc, training=replace(sc.training, backend="sde", **SETTINGS))
    gap, se = _gap(train_or_load(sc, tmp_path, seed=1))
    assert _fires(gap, se), (gap, se)
    # the twin: the smooth start of the same run, on the same noise
    smooth, se0 = _gap(RBFController.fit_line(line=LinearController(a=0.3)))
    assert not _fires(smooth, se0), (smooth, se0)
    assert abs(smooth) < Z * se0, (smooth, se0)

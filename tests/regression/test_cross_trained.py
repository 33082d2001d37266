"""Controllers trained on one backend, judged on both (issue 13 (b)).

Issue 13 asked that a controller trained on the sde backend and one trained on the
kinematic backend (same seed, same settings) perform the same on each other's backend.
Measured (README, "Learnt controllers: a second, larger gap"), they do not, and not by a
little: CMA-ES on the sde backend (eq. 5, which keeps F, F' and F'' at the *true*
reading) finds weights that succeed there and fail on the kinematic vehicle, whose wheels
are F of the *noisy* reading (noise sd sigma / sqrt(h) = 0.45 at sigma 0.1, wider than
the RBF's 0.4-wide bumps). Seeds 1-4 of the run below: 81.7 / 63.8 / 84.0 / 82.6% on sde
against 40.4 / 56.4 / 40.8 / 76.4% on kinematic (4000 trajectories each).

The check is paired: both backends draw the same standard normals for the same seed,
so the per-trajectory difference of the success indicators has its own standard error.
It fires at 4 paired SE (one-sided false alarm about 3e-5 under a normal approximation)
and needs a gap of at least 20 points as well (seed 1: measured +41.3 points, paired SE
0.9; its weights ripple: -0.91, +0.99, -0.15 on the centres 0.4-1.2). Its twin: on the
same noise, the smooth fit of the line 0.3 (4 - s) that CMA-ES starts from does not fire
it (measured -0.7 points, paired SE 0.35), so the check does not fire on every RBF and
what it catches is what training on eq. (5) learnt.
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from bvphys.analysis.evaluate import TABLE2_START
from bvphys.io.scenario import load_scenario
from bvphys.learn.trainer import train_or_load
from bvphys.model.controllers import Controller, LinearController, RBFController
from bvphys.model.params import SUCCESS_THRESHOLD
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

Z = 4.0
N = 4000
SIGMA = 0.1
#: CMA-ES on Table II success at 8 s from the Table II start: the issue's "same settings"
#: on a budget that trains in seconds (60 generations x 16 candidates x 300 episodes).
SETTINGS = {
    "t_f": 8.0,
    "reward_times": (8.0,),
    "reward_weights": (),
    "start_pose": TABLE2_START,
    "iterations": 60,
    "episodes": 300,
}


def _success(ctrl: Controller, backend: str) -> np.ndarray:
    w = World()
    r = simulate(
        w,
        ctrl,
        np.tile(TABLE2_START, (N, 1)),
        8.0,
        0.05,
        np.random.default_rng(5),
        sigma=SIGMA,
        backend=backend,
        record=False,
    )
    f = r.final_poses
    return (w.stimulus.value(f[:, 0], f[:, 1]) >= SUCCESS_THRESHOLD).astype(np.float64)


def _gap(ctrl: Controller) -> tuple[float, float]:
    """Paired (sde - kinematic) success rate and its standard error."""
    d = _success(ctrl, "sde") - _success(ctrl, "kinematic")
    return float(d.mean()), float(d.std(ddof=1) / np.sqrt(d.size))


def test_cmaes_on_the_sde_backend_finds_an_F_that_fails_on_the_kinematic_vehicle() -> None:
    sc = load_scenario("train/sigma_0.1_cmaes")
    sc = replace(sc, training=replace(sc.training, backend="sde", **SETTINGS))
    with tempfile.TemporaryDirectory() as tmp:
        trained = train_or_load(sc, Path(tmp), seed=1)
    gap, se = _gap(trained)
    assert gap > max(Z * se, 0.20), (gap, se)
    # the twin: the smooth start of the same run, on the same noise
    smooth, se0 = _gap(RBFController.fit_line(line=LinearController(a=0.3)))
    assert not smooth > max(Z * se0, 0.20), (smooth, se0)
    assert abs(smooth) < Z * se0, (smooth, se0)

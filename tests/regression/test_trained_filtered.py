"""The shipped filtered training (issue 17): `train/sigma_0.1_filtered` must reach the
issue's targets, evaluated on 4000 fresh trajectories from the Table II start.

Targets (the issue's probe less its noise): at sigma = 0.1, at least 83% at 8 s and at
least 87% at 20 s; at sigma = 0, every trajectory. Training takes about 30 s on the
compiled kernels (seed 0 as `bvphys train`); measured here 85.15% and 88.60% (Wilson
95% intervals [84.0, 86.2] and [87.6, 89.5]). The rates are compared with the targets
themselves: the numbers are deterministic for the seed, so this is a regression check of
the claim, not a statistical test.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bvphys.analysis.evaluate import TABLE2_START, evaluate
from bvphys.io.scenario import load_scenario
from bvphys.learn.trainer import Trainer


def test_the_filtered_training_reaches_the_targets(tmp_path: Path) -> None:
    sc = load_scenario("train/sigma_0.1_filtered")
    ctrl = Trainer(sc, sc.training, 0, tmp_path).run()
    assert ctrl.filter is not None and 0.05 < ctrl.filter.tau < 20
    rates = {}
    for sigma, dur, seed in ((0.1, 8.0, 1), (0.1, 20.0, 2), (0.0, 8.0, 3)):
        row = evaluate(
            sc.world, ctrl, [sigma], TABLE2_START, 4000, dur, 0.05, np.random.default_rng(seed)
        )[0]
        rates[(sigma, dur)] = row["success_rate"]
    assert rates[(0.1, 8.0)] >= 0.83, rates
    assert rates[(0.1, 20.0)] >= 0.87, rates
    assert rates[(0.0, 8.0)] == 1.0, rates

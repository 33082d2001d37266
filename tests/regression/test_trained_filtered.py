"""The shipped filtered training (issue 17): `train/sigma_0.1_filtered` over five training
seeds, evaluated on 4000 fresh trajectories from the Table II start.

Targets (issue 17's probe less its noise) on the **mean over training seeds 0-4**: at
sigma = 0.1 at least 83% at 8 s and at least 87% at 20 s; at sigma = 0 every trajectory
of every seed. Measured on 2026-12-16 (after issue 22 gave the filter's settled start its
own random stream, which changed every training's draws): per seed 77.1, 84.8, 84.2,
85.6, 86.1% at 8 s (mean 83.6, worst 77.1) and 83.5, 89.4, 89.0, 92.4, 91.2% at 20 s
(mean 89.1, worst 83.5). The recipe is not robust to the seed: the worst seed misses
both targets (it learns tau = 0.47 s where the others learn 0.97-1.29 s), which is why
the claim is the mean and the README quotes the worst too. The numbers are deterministic
for the seeds, so this is a regression check of the claim, not a statistical test. Five
trainings take about 4 minutes: ``slow``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bvphys.analysis.evaluate import TABLE2_START, evaluate
from bvphys.io.scenario import load_scenario
from bvphys.learn.trainer import Trainer

SEEDS = (0, 1, 2, 3, 4)


@pytest.mark.slow
def test_the_filtered_training_reaches_the_targets_on_average(tmp_path: Path) -> None:
    sc = load_scenario("train/sigma_0.1_filtered")
    rates: dict[tuple[float, float], list[float]] = {}
    for seed in SEEDS:
        ctrl = Trainer(sc, sc.training, seed, tmp_path / str(seed)).run()
        assert ctrl.filter is not None and 0.05 < ctrl.filter.tau < 20
        for sigma, dur, ev in ((0.1, 8.0, 1), (0.1, 20.0, 2), (0.0, 8.0, 3)):
            row = evaluate(
                sc.world,
                ctrl,
                [sigma],
                start=TABLE2_START,
                trajectories=4000,
                duration=dur,
                h=0.05,
                rng=np.random.default_rng(ev),
            )[0]
            rates.setdefault((sigma, dur), []).append(row["success_rate"])
    assert np.mean(rates[(0.1, 8.0)]) >= 0.83, rates
    assert np.mean(rates[(0.1, 20.0)]) >= 0.87, rates
    assert min(rates[(0.0, 8.0)]) == 1.0, rates

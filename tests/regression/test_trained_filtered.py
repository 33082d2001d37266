"""The shipped filtered training (issue 17): `train/sigma_0.1_filtered` over five training
seeds, evaluated on 4000 fresh trajectories from the Table II start.

Targets (issue 17's probe less its noise) on the **mean over training seeds 0-4**: at
sigma = 0.1 at least 83% at 8 s and at least 87% at 20 s; at sigma = 0 every trajectory
of every seed. Measured on 2026-12-17 with the counter-based noise (issue 25;
`examples/training_seeds.py`, evaluation seeds 11-13, not this test's 1-3): per seed
85.6, 84.3, 84.9, 87.1, 87.6% at 8 s (mean 85.9, worst 84.3) and 91.7, 91.2, 90.2, 91.8,
91.8% at 20 s (mean 91.3, worst 90.2); learnt tau 0.92-1.07 s. With numpy's Generator
noise (2026-12-16) the worst seed (tau 0.47 s) missed both targets (77.1% / 83.5%, mean
83.6 / 89.1), which is why the claim is the mean and the README quotes the worst too.
The numbers are deterministic for the seeds, so this is a regression check of the claim,
not a statistical test. Five trainings take under a minute with the compiled kernels
(about 4 on the numpy engine): ``slow``.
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

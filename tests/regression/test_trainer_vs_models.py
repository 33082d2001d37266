"""The trainer against the models: its estimate of the objective for a fixed controller
is the evaluation of that controller, on every backend.

With the same seed the trainer's episodes (fixed Table II start, success at 8 s) draw
exactly the noise an evaluation of the same vehicles draws, so the two estimates are
paired with zero paired error: they must agree episode for episode. The planted twin
(a trainer that scores success from S >= 3.0 instead of 3.3) must be caught.
"""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.analysis.evaluate import TABLE2_START, evaluate
from bvphys.io.training import train_params
from bvphys.learn.objective import episode_returns
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.world import World

E = 1000
OBJECTIVE = {
    "t_f": 8.0,
    "reward": "success",
    "terminate": False,
    "start_pose": list(TABLE2_START),
}


def _both(backend: str, threshold: float = 3.3) -> tuple[float, float]:
    base = RBFController.fit_line(11, 4.0, LinearController(0.3, 4.0))
    p = train_params(OBJECTIVE | {"backend": backend, "success_threshold": threshold})
    starts = np.tile(TABLE2_START, (E, 1))
    r, _ = episode_returns(
        World(),
        base,
        base.weights_array[None],
        starts,
        np.full(E, 0.1),
        np.random.default_rng(5),
        p,
        0.05,
    )
    row = evaluate(
        World(),
        base,
        [0.1],
        start=TABLE2_START,
        trajectories=E,
        duration=8.0,
        h=0.05,
        rng=np.random.default_rng(5),
        backend=backend,
    )[0]
    return float(r[0].mean()), row["success_rate"]


@pytest.mark.parametrize("backend", ["kinematic", "sde", "physics"])
def test_the_trainers_objective_is_the_evaluation(backend: str) -> None:
    trainer, evaluation = _both(backend)
    assert trainer == evaluation


def test_a_planted_wrong_reward_is_caught() -> None:
    trainer, evaluation = _both("sde", threshold=3.0)
    se = np.sqrt(evaluation * (1 - evaluation) / E)
    assert abs(trainer - evaluation) > 4 * se

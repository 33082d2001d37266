"""The trainer against the models: its estimate of the objective for a fixed controller
is the evaluation of that controller, on every backend.

With the same seed the trainer's episodes (fixed Table II start, success at 8 s) draw
exactly the noise an evaluation of the same vehicles draws, so the two estimates are
paired with zero paired error: they must agree episode for episode. The planted twin
(a trainer that scores success from S >= 3.0 instead of 3.3) must be caught. Both go
through ``simulate``; the kinematic objective is also held to the model written out
in this file (issue 23: a check that does not compare the code with itself).
"""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.analysis.evaluate import TABLE2_START, evaluate
from bvphys.io.training import train_params
from bvphys.learn.objective import episode_returns
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.params import VehicleParams
from bvphys.model.philox import run_key, step_normals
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


def _by_hand(f, n: int, seed: int, sigma: float = 0.1, h: float = 0.05) -> np.ndarray:
    """The kinematic model of MODEL.md written out here, independent of ``simulate``:
    readings ``S(x_i) + sigma eps_i / sqrt(h)`` at the sensors ``+-delta/2`` off the
    axis, wheels ``max(F(s_i), 0)``, an Euler step of the unicycle; the noise is the
    specified step noise (MODEL.md's white noise as :mod:`bvphys.model.philox` draws it:
    the run's key from the seed's Generator, Philox at the (step, episode) counters,
    itself held to Random123's known answers). Returns the final true stimulus ``(n,)``."""
    steps = int(round(8.0 / h))
    eps = step_normals(run_key(np.random.default_rng(seed)), np.arange(n), 0, steps)
    x, y, th = (np.full(n, v) for v in TABLE2_START)
    delta, d = 0.1, 0.045

    def light(px: np.ndarray, py: np.ndarray) -> np.ndarray:
        return 4.0 / (1.0 + 0.25 * (px * px + py * py))

    for k in range(steps):
        sl = light(x - 0.5 * delta * np.sin(th), y + 0.5 * delta * np.cos(th))
        sr = light(x + 0.5 * delta * np.sin(th), y - 0.5 * delta * np.cos(th))
        vl = np.maximum(f(sl + sigma * eps[k, :, 0] / np.sqrt(h)), 0.0)
        vr = np.maximum(f(sr + sigma * eps[k, :, 1] / np.sqrt(h)), 0.0)
        v, omega = 0.5 * (vl + vr), (vr - vl) / d
        x, y, th = x + v * np.cos(th) * h, y + v * np.sin(th) * h, th + omega * h
    return light(x, y)


@pytest.mark.parametrize("planted", [False, True])
def test_the_trainers_objective_is_the_model_written_out(planted: bool) -> None:
    """The trainer's kinematic objective against :func:`_by_hand`, which shares no code
    with it: the same draws, so the success of every episode must agree (the final
    stimulus to 1e-9: only the order of floating-point operations differs). The planted
    twin: the trainer run on a vehicle with the wheelbase 20% off (0.054) disagrees.
    (The other backends are held to the evaluation above, through the one simulate;
    this is the check that does not share it.)"""
    base = RBFController.fit_line(11, 4.0, LinearController(0.3, 4.0))
    p = train_params(OBJECTIVE | {"backend": "kinematic", "reward": "final"})
    n = 400
    world = World(vehicle=VehicleParams(wheelbase=0.054)) if planted else World()
    r, _ = episode_returns(
        world,
        base,
        base.weights_array[None],
        np.tile(TABLE2_START, (n, 1)),
        np.full(n, 0.1),
        np.random.default_rng(9),
        p,
        0.05,
    )
    hand = _by_hand(base.F, n, 9)
    close = np.allclose(r[0], hand, rtol=0, atol=1e-9)
    assert close != planted

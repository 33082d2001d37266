"""The ladder's learner (issue 24): parameters to controllers, the shared-episode
objective, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.analysis.evaluate import TABLE2_START
from bvphys.errors import BvphysError
from bvphys.io.ladder import RUNGS, Recipe
from bvphys.learn.ladder import batch, controller, objective, theta0, train
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.params import SUCCESS_THRESHOLD, VehicleParams
from bvphys.model.recurrent import RecurrentController
from bvphys.model.steer import SteerController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

WORLD = World(vehicle=VehicleParams(v_max=4.0))
RECIPE = Recipe(generations=2, population=4, episodes=12, tau0=0.5, speed_tau0=2.0)


@pytest.mark.parametrize("rung", [r for r in RUNGS if r != "recurrent"])
def test_the_start_is_the_naive_line(rung: str) -> None:
    """theta0 is the naive line's least-squares fit, with tau0 (and speed_tau0)."""
    ctrl = controller(rung, WORLD, theta0(rung, WORLD, RECIPE), {})
    assert ctrl.filter is not None and np.isclose(ctrl.filter.tau, 0.5)
    if isinstance(ctrl, RBFController):
        assert ctrl.weights == RBFController.fit_line().weights
    else:
        naive = SteerController.naive(WORLD.vehicle)
        assert ctrl.v_weights == naive.v_weights and ctrl.k_weights == naive.k_weights
        assert (ctrl.speed_tau is not None) == (rung in ("steer2", "trend"))


def test_the_recurrent_rung_starts_at_its_designed_start_on_the_body() -> None:
    """The learnt-memory rung's start is the recurrent vehicle's designed start, on the
    world's body (v_max 4), its meta kept."""
    ctrl = controller("recurrent", WORLD, theta0("recurrent", WORLD, RECIPE), {"seed": 3})
    assert isinstance(ctrl, RecurrentController) and ctrl.v_max == 4.0
    assert ctrl.weights == tuple(RecurrentController.start()) and ctrl.meta == {"seed": 3}


@pytest.mark.parametrize("rung", RUNGS)
def test_batch_rows_are_the_single_controllers(rung: str) -> None:
    """Candidate m of a batch drives rows m * E ... exactly as its own controller."""
    rng = np.random.default_rng(0)
    thetas = theta0(rung, WORLD, RECIPE) + 0.3 * rng.standard_normal(
        (3, theta0(rung, WORLD, RECIPE).size)
    )
    b = batch(rung, WORLD, thetas, 2)
    start = np.tile(TABLE2_START, (6, 1))
    together = simulate(
        WORLD, b, start, 2.0, 0.05, 4, sigma=0.1, noise_index=np.tile(np.arange(2), 3)
    )
    for m in range(3):
        alone = simulate(
            WORLD, controller(rung, WORLD, thetas[m], {}), start[:2], 2.0, 0.05, 4, sigma=0.1
        )
        assert np.allclose(together.poses[:, 2 * m : 2 * m + 2], alone.poses, atol=1e-12)


def test_the_objective_is_success_plus_shaping_on_shared_episodes() -> None:
    """With shaping 0 the objective is the success fraction at the end, computed here
    from a direct run of the naive line on the same draws; every candidate sees the
    same episodes (two equal candidates score equally)."""
    recipe = Recipe(generations=1, population=2, episodes=40, shaping=0.0, tau0=0.01)
    th = theta0("filtered", WORLD, recipe)
    score = objective("filtered", WORLD, np.stack([th, th]), 0.1, recipe, 7)
    assert score[0] == score[1]
    ok = _successes(controller("filtered", WORLD, th, {}), 40, 7)
    assert score[0] == pytest.approx(ok.mean(), abs=1e-12)
    # tau0 = 0.01 s is no filter at h = 0.05: the fit of the naive line, near it
    assert abs(_successes(LinearController(), 40, 7).mean() - ok.mean()) < 0.2


def _successes(ctrl, n: int, seed: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    """``(n,)`` success at 8 s from the Table II start, sigma 0.1, a direct run."""
    roll = simulate(
        WORLD,
        ctrl,
        np.tile(TABLE2_START, (n, 1)),
        8.0,
        0.05,
        np.random.default_rng(seed),
        sigma=0.1,
        record=False,
    )
    p = roll.final_poses
    return WORLD.stimulus.value(p[:, 0], p[:, 1]) >= SUCCESS_THRESHOLD


def test_training_is_deterministic_and_moves() -> None:
    a, ha = train("steer", WORLD, 0.1, RECIPE, 3)
    b, hb = train("steer", WORLD, 0.1, RECIPE, 3)
    c, _ = train("steer", WORLD, 0.1, RECIPE, 4)
    assert a.to_json() == b.to_json() and ha == hb
    assert a.to_json() != c.to_json()
    assert a.v_weights != SteerController.naive(WORLD.vehicle).v_weights
    assert len(ha) == RECIPE.generations


def test_bad_recipes_and_rungs_are_refused() -> None:
    with pytest.raises(BvphysError, match="population"):
        Recipe(population=1)
    with pytest.raises(BvphysError, match="rung"):
        theta0("memory", WORLD, RECIPE)

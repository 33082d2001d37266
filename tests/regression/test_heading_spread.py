"""The heading's spread over one step sees the wheelbase and the step (issue 23).

After one step from a common start the kinematic ensemble's heading variance is what
eq. (5)'s diffusion says, ``h (D+^2 + D-^2) / d^2`` (its heading row), with D+-
evaluated at the start. That depends on ``1 / d^2`` and on ``h``, which the paired
kinematic-vs-sde checks cannot see once the trajectories decorrelate. One step, because
from the second on the heading feeds back through the readings (the drift's Jacobian,
``delta / d`` = 2.2 here: the moment equations' job); small noise (sigma 0.01) and a
positive F keep the clip off and the linearisation exact to O(delta^2).

Statistics: N = 40000 vehicles (seed 8); the variance estimate's standard error is
``Var sqrt(2 / (N - 1))``, 0.7% of it; the check allows 4 SE (two-sided false-alarm rate
~6e-5) plus the O(delta^2) model error, bounded by 1% (the sensors' offset changes
F'(S_i) sigma(S_i) by delta |grad S| |F''/F'| / 2 ~ 1e-2 here, entering squared and
symmetrically, so to second order). It resolves a change of the variance by about 4%:
a wheelbase 20% off moves it by 31%, a doubled step by 100% (twins below). Measured
here: 0.0049425 against 0.0049383 predicted (0.08%).
"""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.model.controllers import LinearController
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.sde import vehicle_coefficients
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

N, STEPS, SIGMA, H = 40_000, 1, 0.01, 0.05
POSE = np.array([-1.6, 0.5, 0.3])
Z = 4.0


def predicted_var(world: World, h: float) -> float:
    """Eq. (5)'s heading variance after STEPS steps of ``h`` from POSE."""
    _, G = vehicle_coefficients(
        world.stimulus, LinearController(), world.vehicle, world.noise, SIGMA, POSE[None, :]
    )
    return float(STEPS * h * (G[0, 2, 0] ** 2 + G[0, 2, 1] ** 2))


def ensemble_var(world: World, h: float) -> float:
    roll = simulate(
        world,
        LinearController(),
        np.tile(POSE, (N, 1)),
        STEPS * h,
        h,
        np.random.default_rng(8),
        sigma=SIGMA,
        record=False,
    )
    return float(np.var(roll.final_poses[:, 2], ddof=1))


def agrees(measured: float, predicted: float) -> bool:
    se = predicted * np.sqrt(2.0 / (N - 1))
    return abs(measured - predicted) <= Z * se + 0.01 * predicted


def test_heading_spread_follows_eq5():
    world = World()
    assert agrees(ensemble_var(world, H), predicted_var(world, H))


@pytest.mark.parametrize(
    ("vehicle", "h"),
    [(VehicleParams(wheelbase=0.054), H), (VehicleParams(), 2 * H)],
    ids=["wheelbase+20%", "h doubled"],
)
def test_planted_wheelbase_and_step_are_caught(vehicle, h):
    """The simulator run with the planted error, the prediction with the model's own
    (wheelbase 0.045, h 0.05 for STEPS steps): the check fails."""
    planted = World(vehicle=vehicle, noise=NoiseParams())
    assert not agrees(ensemble_var(planted, h), predicted_var(World(), H))

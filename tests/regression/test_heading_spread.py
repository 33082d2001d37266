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

from bvphys.model.controllers import LinearController, RBFController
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


#: a curved F (ripples: F'' of order 10) and affine noise (sigma' != 0): D2 of eq. (4) is
#: a large part of D+- here, and its sign sets the sign of cov(forward, turn)
_BASE = RBFController.fit_line()
RIPPLED = _BASE.with_weights(_BASE.weights_array + 0.6 * np.sin(3.0 * np.arange(_BASE.n)))
AFFINE = NoiseParams(form="affine", offset=0.5, slope=0.3)
#: heading across the gradient (g_p = -|grad S|) where F'' / F' is large: D2 / D1 ~ 13%
CURVED_POSE = np.array([-0.75, 0.0, np.pi / 2])
#: noise small enough that the kinematic response is linear in it: the second-order
#: term F'' sigma^2 / h against F' sigma / sqrt(h) is ~3% at 0.002 (14% at 0.01, where
#: the measured covariance departs from eq. (5) by 9%)
SIGMA_CURVED = 0.002


def _one_step(world: World, ctrl, seed: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """Forward displacement (along the start heading) and heading change, one step."""
    roll = simulate(
        world,
        ctrl,
        np.tile(CURVED_POSE, (N, 1)),
        H,
        H,
        np.random.default_rng(seed),
        sigma=SIGMA_CURVED,
        record=False,
    )
    d = roll.final_poses - CURVED_POSE
    c, s = np.cos(CURVED_POSE[2]), np.sin(CURVED_POSE[2])
    return d[:, 0] * c + d[:, 1] * s, d[:, 2]


def _d_pm(world: World, ctrl) -> tuple[float, float]:
    _, G = vehicle_coefficients(
        world.stimulus, ctrl, world.vehicle, world.noise, SIGMA_CURVED, CURVED_POSE[None, :]
    )
    d = world.vehicle.wheelbase
    return float(-d * G[0, 2, 0]), float(d * G[0, 2, 1])  # D+, D- from the heading row


def test_the_sign_and_size_of_d2_show_in_cov_of_forward_and_turn():
    """One step, N = 40000 (seed 9): cov(forward, turn) = h (D-^2 - D+^2) / (2 d) =
    -2 h D1 D2 / d by eq. (5), against the kinematic ensemble (whose one-step response to
    each sensor's noise is F'(S_i) sigma(S_i), D+- to first order in delta). Allowance: 4
    SE of the covariance (SE from the sample, 2% of it; false-alarm rate ~6e-5) plus 5%
    for eq. (4)'s O(delta^2) terms (F''' and the Hessian of S enter there, bounded by
    delta^2 |F'''| / (8 |F'|) + delta^2 |grad S|^2 |F''| / (4 |F'|) ~ 4% at this pose;
    measured 2.3% at sigma 0.002, converging to 2.2% as sigma -> 0). It resolves a change
    of the covariance by about 13%. Twins: D2's sign flipped (D+ and D- swapped: the
    covariance's sign flips) and D2 dropped (both their mean: zero) fail."""
    world = World(noise=AFFINE)
    fwd, turn = _one_step(world, RIPPLED)
    cov = float(np.cov(fwd, turn)[0, 1])
    se = float(np.std((fwd - fwd.mean()) * (turn - turn.mean()), ddof=1) / np.sqrt(N))
    dp, dm = _d_pm(world, RIPPLED)
    d = world.vehicle.wheelbase

    def predicted(p: float, m: float) -> float:
        return H * (m * m - p * p) / (2 * d)

    def ok(pred: float) -> bool:
        return abs(cov - pred) <= Z * se + 0.05 * abs(pred)

    assert abs(dp - dm) > 0.1 * abs(dp + dm)  # D2 matters at this pose
    assert ok(predicted(dp, dm)), (cov, predicted(dp, dm), se)
    assert not ok(predicted(dm, dp))  # D2's sign flipped
    mean = 0.5 * (dp + dm)
    assert not ok(predicted(mean, mean))  # D2 dropped

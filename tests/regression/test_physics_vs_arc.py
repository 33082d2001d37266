"""The physics backend against a reference that integrates the same arc motion, with
noise, trajectory by trajectory (the same draws).

Within a control step the physics vehicle's wheels hold their commanded speeds, so its
chassis follows the arc of constant (v, omega); the kinematic backend's Euler step moves
along the chord instead. The reference here is the kinematic model with the exact arc
(``x += v h sinc(omega h / 2) cos(theta + omega h / 2)``, ...). The physics backend
integrates that arc with ``substeps`` semi-implicit sub-steps, a first-order scheme, so
its paired distance to the reference must halve when the sub-steps double (order 1),
while its distance to the chord model stays at the model difference. The ratio's
allowance is 20% of 2 (the O(dt) term of the expansion; measured 1.99-2.00 on 500
trajectories). Planted twin: a physics vehicle with its wheelbase 20% off does not
converge to the reference.
"""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.model.controllers import LinearController
from bvphys.model.params import PhysicsParams, VehicleParams
from bvphys.model.philox import run_key, step_normals
from bvphys.model.sensors import noisy_readings
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

H, T, SIGMA, N = 0.05, 4.0, 0.05, 500
P0 = np.tile([-2.8, 0.0, 0.0], (N, 1))


def arc_reference(world: World, seed: int) -> np.ndarray:
    """Final poses ``(N, 3)`` of the kinematic model moving along each step's arc."""
    ctrl, p = LinearController(), P0.copy()
    steps = int(round(T / H))
    # simulate's step noise for this seed: the run's key, then (step, vehicle) counters
    noise = step_normals(run_key(np.random.default_rng(seed)), np.arange(N), 0, steps)
    for eps in noise:
        w = ctrl.speed(noisy_readings(world.stimulus, world.vehicle, world.noise, SIGMA, p, eps, H))
        v = 0.5 * (w[:, 0] + w[:, 1])
        dth = (w[:, 1] - w[:, 0]) / world.vehicle.wheelbase * H
        chord = v * H * np.sinc(dth / (2 * np.pi))  # np.sinc(x) = sin(pi x) / (pi x)
        mid = p[:, 2] + dth / 2
        p = np.column_stack(
            [p[:, 0] + chord * np.cos(mid), p[:, 1] + chord * np.sin(mid), p[:, 2] + dth]
        )
    return p


def _physics(substeps: int, vehicle: VehicleParams | None = None) -> np.ndarray:
    world = World(vehicle=vehicle or VehicleParams(), physics=PhysicsParams(substeps=substeps))
    roll = simulate(
        world,
        LinearController(),
        P0,
        T,
        H,
        np.random.default_rng(3),
        sigma=SIGMA,
        backend="physics",
        record=False,
    )
    return roll.final_poses


def _median_distance(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.median(np.hypot(*(a[:, :2] - b[:, :2]).T)))


@pytest.fixture(scope="module")
def reference() -> np.ndarray:
    return arc_reference(World(), 3)


def test_physics_converges_to_the_arc_at_first_order(reference) -> None:
    e = [_median_distance(_physics(s), reference) for s in (10, 20, 40)]
    for coarse, fine in zip(e, e[1:]):
        assert 1.6 <= coarse / fine <= 2.4, e
    chord = simulate(
        World(),
        LinearController(),
        P0,
        T,
        H,
        np.random.default_rng(3),
        sigma=SIGMA,
        record=False,
    ).final_poses
    assert _median_distance(_physics(40), chord) > 3 * e[-1]  # the chord is another model


def test_a_planted_wheelbase_error_does_not_converge(reference) -> None:
    wrong = VehicleParams(wheelbase=0.054)
    e = [_median_distance(_physics(s, wrong), reference) for s in (10, 20)]
    assert not 1.6 <= e[0] / e[1] <= 2.4, e

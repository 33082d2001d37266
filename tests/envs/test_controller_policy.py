"""Controllers as policies of the Gymnasium environment (issue 33): the environment runs
the simulators' loop with its agent at the action seam, so an episode of a controller's
adapter is ``simulate``'s trajectory, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.envs.braitenberg import BraitenbergEnv, BraitenbergVectorEnv
from bvphys.envs.evaluation import controller_adapter, controller_policy, success_in_env
from bvphys.errors import BvphysError
from bvphys.model.controllers import LinearController
from bvphys.model.filters import SensorFilter
from bvphys.model.params import VehicleParams
from bvphys.model.recurrent import RecurrentController, theta_size
from bvphys.model.seeker import BayesSeeker
from bvphys.model.steer import SteerController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from tests.vehicles import Smoothed

#: The body the adapter clips to: wheels in [0, v_max] as the environment's speeds are.
WORLD = World(vehicle=VehicleParams(v_max=4.0))
START = (-2.8, 1.2, 0.0)
SPEEDS = {"action_mode": "speeds", "filter_tau": 0.0, "world": WORLD}


def _episode(ctrl, seed, backend, engine, sigma=0.1, world=WORLD):  # type: ignore[no-untyped-def]
    env = BraitenbergEnv(sigma=sigma, backend=backend, engine=engine, **SPEEDS | {"world": world})
    policy = controller_policy(ctrl, env)
    obs, info = env.reset(seed=seed, options={"pose": START})
    poses, done = [info["pose"]], False
    while not done:
        obs, _, term, trunc, info = env.step(policy(obs))
        poses.append(info["pose"])
        done = term or trunc
    env.close()
    return np.array(poses)


CONTROLLERS = {
    "naive": LinearController(),
    "filtered": LinearController(filter=SensorFilter(0.8)),
    "bayes": BayesSeeker.for_world(WORLD, grid=33),
    "outside": Smoothed(),
    # the recurrent vehicle with its own wheels as inputs (random weights, seed 2)
    "recurrent": RecurrentController(
        4,
        2,
        tuple(np.random.default_rng(2).normal(0.0, 0.7, theta_size(4, 2, True))),
        feedback=True,
    ),
}


@pytest.mark.parametrize("engine", ["numpy", "auto"])
@pytest.mark.parametrize("backend", ["kinematic", "physics"])
@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_an_env_episode_is_simulates_trajectory_bit_for_bit(name, backend, engine) -> None:
    """Seed 7, Table II start, sigma 0.1, 8 s: every pose of the episode equals the
    ``simulate`` run of the same controller, seed, start and engine exactly (the settled
    filter's start, the seeker's dead reckoning and a class from outside bvphys
    included). The planted twin: the episode of another seed is not the run."""
    ctrl = CONTROLLERS[name]
    got = _episode(ctrl, 7, backend, engine)
    kw = dict(sigma=0.1, backend=backend, engine=engine)
    want = simulate(WORLD, ctrl, np.array([START]), 8.0, 0.05, 7, **kw).poses[:, 0]
    np.testing.assert_array_equal(got, want)
    other = _episode(ctrl, 8, backend, engine)
    assert np.abs(other - want).max() > 1e-3


def test_a_vector_env_lane_is_the_single_env_of_its_seed() -> None:
    """Sub-environment i with seed 5 + i is the single environment seeded 5 + i, and so
    simulate's run of that seed: the filtered line on 3 lanes."""
    ctrl = CONTROLLERS["filtered"]
    env = BraitenbergVectorEnv(3, sigma=0.1, **SPEEDS)
    policy = controller_policy(ctrl, env)
    obs, info = env.reset(seed=5, options={"pose": START})
    poses = [info["pose"]]
    for _ in range(40):
        obs, *_, info = env.step(policy(obs))
        poses.append(info["pose"])
    lanes = np.array(poses)
    for i in range(3):
        run = simulate(WORLD, ctrl, np.array([START]), 2.0, 0.05, 5 + i, sigma=0.1)
        np.testing.assert_array_equal(lanes[:, i], run.poses[:, 0])


def test_the_seeker_reaches_the_source_in_the_environment() -> None:
    """Table II start, sigma 0.1, 8 s, 200 episodes (seed 3): at least 95% (if the true
    rate is 0.99, 190 or fewer of 200 has probability below 1e-4). The planted twin: a
    seeker that believes a wheelbase of 0.07 (the body's is 0.045) dead-reckons its
    turns wrong and does worse."""
    seeker = BayesSeeker(grid=49)
    kw = dict(n=200, seed=3, sigma=0.1, **SPEEDS)
    ok = success_in_env(controller_adapter(seeker), **kw)
    assert ok.rate >= 0.95
    bad = success_in_env(controller_adapter(BayesSeeker(grid=49, wheelbase=0.07)), **kw)
    assert bad.rate < ok.rate - 0.1


def test_a_filtered_steering_controller_runs_as_a_policy() -> None:
    st = SteerController.naive(filter=SensorFilter(0.5), speed_tau=1.0)
    res = success_in_env(controller_adapter(st), n=50, seed=0, sigma=0.05, **SPEEDS)
    assert 0.0 <= res.rate <= 1.0 and res.n == 50


def test_the_adapter_needs_the_speeds_action_mode() -> None:
    env = BraitenbergEnv(sigma=0.1)
    with pytest.raises(BvphysError, match="action_mode='speeds'"):
        controller_policy(LinearController(), env)

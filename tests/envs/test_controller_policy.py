"""Ladder classes as policies of the Gymnasium environment (issue 24)."""

from __future__ import annotations

import numpy as np

from bvphys.envs.braitenberg import BraitenbergVectorEnv
from bvphys.envs.evaluation import controller_policy, line_policy, success_in_env
from bvphys.model.controllers import LinearController
from bvphys.model.filters import SensorFilter
from bvphys.model.seeker import BayesSeeker
from bvphys.model.steer import SteerController

RAW = {"filter_tau": 0.0, "action_mode": "wheels"}


def test_the_naive_line_as_a_policy_is_the_line_policy() -> None:
    """Same observations, the same actions to the bit: the wrapper adds nothing."""
    env = BraitenbergVectorEnv(64, sigma=0.1, **RAW)
    obs, _ = env.reset(seed=1)
    a, b = controller_policy(LinearController(), sigma=0.1), line_policy()
    for _ in range(20):
        act = a(obs)
        assert np.array_equal(act, b(obs))
        obs, *_ = env.step(act)
    env.close()


def test_the_seeker_reaches_the_source_in_the_environment() -> None:
    """Table II start, sigma 0.1, 8 s, 200 episodes (seed 3): at least 95%, as on the
    kinematic backend (the env's step is the same model; if the true rate is 0.99, 190
    or fewer of 200 has probability below 1e-4). The planted twin: a seeker that
    believes a wheelbase of 0.07 (the body's is 0.045) dead-reckons its turns wrong
    and does worse (68% of 100 here). (A start told 0.5 off is no twin: the posterior
    is over the source relative to the vehicle's own frame, so a shifted frame shifts
    the estimate with it.)"""
    seeker = BayesSeeker(grid=49)
    ok = success_in_env(controller_policy(seeker, sigma=0.1), n=200, seed=3, sigma=0.1, **RAW)
    assert ok.rate >= 0.95
    off = controller_policy(BayesSeeker(grid=49, wheelbase=0.07), sigma=0.1)
    bad = success_in_env(off, n=200, seed=3, sigma=0.1, **RAW)
    assert bad.rate < ok.rate - 0.1


def test_a_filtered_steering_controller_runs_as_a_policy() -> None:
    st = SteerController.naive(filter=SensorFilter(0.5), speed_tau=1.0)
    res = success_in_env(controller_policy(st, sigma=0.05), n=50, seed=0, sigma=0.05, **RAW)
    assert 0.0 <= res.rate <= 1.0 and res.n == 50

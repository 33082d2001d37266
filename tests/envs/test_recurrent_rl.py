"""The recurrent RL recipe's adapter (issue 36; needs the ``rl`` extra's sb3-contrib):
a recurrent SB3 policy's memory carried from step to step and restarted exactly where
the environment starts an episode. Deterministic."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

pytest.importorskip("sb3_contrib")
pytest.importorskip("torch")

from sb3_contrib import RecurrentPPO  # noqa: E402

from bvphys.envs import BraitenbergVectorEnv  # noqa: E402
from bvphys.envs.evaluation import success_in_env  # noqa: E402
from bvphys.envs.sb3 import SB3VecEnv, recurrent_policy_of, without_log_folder  # noqa: E402


class Spy:
    """A recurrent model that records the ``episode_start`` it is handed and counts
    steps in its state (so a restart shows as a count of 1)."""

    def __init__(self) -> None:
        self.starts: list[np.ndarray] = []

    def predict(self, obs: Any, state: Any, episode_start: Any, deterministic: bool) -> Any:
        assert deterministic
        self.starts.append(np.asarray(episode_start, dtype=bool).copy())
        count = np.zeros(len(obs)) if state is None else state
        count = np.where(episode_start, 1.0, count + 1.0)
        return np.zeros((len(obs), 2), np.float32), count


def _drive(policy: Any, steps: int = 17) -> tuple[Spy, list[np.ndarray]]:
    """Three sub-environments of 5-step episodes (t_f 0.25 at h 0.05), next-step
    autoreset: the flags the model got, and the episode-first observations (time left
    observed, 1 exactly at an episode's first observation)."""
    spy = Spy()
    env = BraitenbergVectorEnv(3, sigma=0.1, t_f=0.25, filter_tau=0.0)
    act = policy(spy)(env)
    obs, _ = env.reset(seed=4)
    firsts = []
    for _ in range(steps):
        firsts.append(obs[:, -1] == 1.0)
        obs, *_ = env.step(act(obs))
    env.close()
    return spy, firsts


def test_the_memory_restarts_where_an_episode_starts() -> None:
    spy, firsts = _drive(recurrent_policy_of)
    assert len(spy.starts) == 17
    np.testing.assert_array_equal(np.array(spy.starts), np.array(firsts))
    assert np.array(firsts)[:, 0].sum() == 3  # steps 0, 6 and 12: the check sees restarts


def test_the_restart_check_can_fail() -> None:
    """Planted twin: a policy that starts its memory at the first call only (a plain
    stateful loop) is told apart at the second episode."""

    def once(model: Any) -> Any:
        def make(env: Any) -> Any:
            state: Any = None
            first = True

            def act(obs: Any) -> Any:
                nonlocal state, first
                start = np.full(len(obs), first)
                first = False
                a, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
                return a

            return act

        return make

    spy, firsts = _drive(once)
    assert not np.array_equal(np.array(spy.starts), np.array(firsts))


def test_a_recurrent_ppo_is_judged_in_the_environment() -> None:
    """An (untrained) RecurrentPPO of 4 LSTM units through `success_in_env` on the raw
    readings: a rate in [0, 1], the same twice (the judge is deterministic)."""
    env = SB3VecEnv(num_envs=4, sigma=0.1, filter_tau=0.0)
    model = RecurrentPPO(
        "MlpLstmPolicy", env, n_steps=16, batch_size=32, seed=0, device="cpu",
        policy_kwargs={"lstm_hidden_size": 4},
    )  # fmt: skip
    without_log_folder(model).learn(64)
    a = success_in_env(recurrent_policy_of(model), 16, seed=3, sigma=0.1, filter_tau=0.0)
    b = success_in_env(recurrent_policy_of(model), 16, seed=3, sigma=0.1, filter_tau=0.0)
    assert 0.0 <= a.rate <= 1.0 and a == b

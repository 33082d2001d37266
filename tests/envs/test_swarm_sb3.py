"""The swarm's Stable-Baselines3 adapter (needs the ``rl`` extra; skipped without it):
every vehicle a sub-environment, the batch ending and starting again together at t_f,
seeds that fix every number, and SB3's PPO running on it."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("torch")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402

from bvphys.envs.sb3 import without_log_folder  # noqa: E402
from bvphys.envs.swarm_sb3 import SwarmSB3VecEnv  # noqa: E402
from bvphys.errors import BvphysError  # noqa: E402

KW = {"n_vehicles": 4, "sigma": 0.1, "h": 0.05, "t_f": 0.5}


def _episode(env: SwarmSB3VecEnv, actions: np.ndarray) -> tuple[list, list]:
    obs = [env.reset()]
    out = []
    for a in actions:
        o, r, d, infos = env.step(a)
        obs.append(o)
        out.append((r, d, infos))
    return obs, out


@pytest.mark.filterwarnings("error")
def test_the_batch_ends_together_hands_over_last_observations_and_starts_again() -> None:
    env = SwarmSB3VecEnv(3, time_left=True, **KW)
    assert env.num_envs == 12 and env.observation_space.shape == (3,)
    assert SwarmSB3VecEnv(3, **KW).observation_space.shape == (2,)  # no clock by default
    env.seed(5)
    acts = np.random.default_rng(0).uniform(-1, 1, (10, 12, 2)).astype(np.float32)
    obs, steps = _episode(env, acts)
    dones = [d for _, d, _ in steps]
    assert [bool(d.any()) for d in dones] == [False] * 9 + [True]
    assert dones[-1].all()  # t_f = 0.5 s: every vehicle at the 10th step
    last = steps[-1][2]
    assert all(i["TimeLimit.truncated"] and "terminal_observation" in i for i in last)
    assert all(isinstance(i["is_success"], bool) for i in last)
    assert np.allclose(obs[-1][:, 2], 1.0)  # the new episode's first observation
    assert np.allclose(last[0]["terminal_observation"][2], 0.0)
    assert all(not i for _, _, infos in steps[:-1] for i in infos)


def test_seeds_fix_every_number() -> None:
    acts = np.random.default_rng(1).uniform(-1, 1, (10, 8, 2)).astype(np.float32)
    runs = []
    for seed in (7, 7, 8):
        env = SwarmSB3VecEnv(2, **KW)
        env.seed(seed)
        obs, steps = _episode(env, acts)
        runs.append((np.stack(obs), np.stack([r for r, _, _ in steps])))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert not np.array_equal(runs[0][0], runs[2][0])  # another seed, other draws


def test_ppo_learns_through_it_and_the_refusals() -> None:
    env = VecMonitor(SwarmSB3VecEnv(2, **KW))
    model = PPO("MlpPolicy", env, n_steps=20, batch_size=40, n_epochs=1, seed=0, device="cpu")
    # two rollouts: SB3 steps, resets and updates through the adapter
    without_log_folder(model).learn(160)
    assert model.num_timesteps >= 160
    with pytest.raises(BvphysError, match="terminate_lost"):
        SwarmSB3VecEnv(2, terminate_lost=True, **KW)
    with pytest.raises(BvphysError, match="fixed"):
        SwarmSB3VecEnv(2, **KW).set_attr("sigma", 0.2)

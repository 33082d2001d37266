"""The Stable-Baselines3 adapter (needs the ``rl`` extra; skipped without it)."""

import math

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.env_checker import check_env as sb3_check_env  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize  # noqa: E402

from bvphys.envs import BraitenbergEnv, BraitenbergVectorEnv  # noqa: E402
from bvphys.envs.evaluation import line_policy, success_in_env  # noqa: E402
from bvphys.envs.sb3 import (  # noqa: E402
    SB3VecEnv,
    policy_of,
    ppo_settings,
    without_log_folder,
)
from bvphys.errors import BvphysError  # noqa: E402


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("action_mode", ["unicycle", "wheels", "rbf"])
@pytest.mark.parametrize("objective", ["reach", "paper"])
def test_sb3_check_env_passes_with_warnings_as_errors(objective, action_mode):
    sb3_check_env(BraitenbergEnv(objective=objective, action_mode=action_mode), warn=True)


def test_adapter_hands_over_terminal_observations_and_resets_in_the_same_step():
    """8 sub-environments, seed 3: at t_f every episode ends in one step; the adapter's
    terminal_observation is the vector env's last observation of the episode (same seed,
    same stream), TimeLimit.truncated is set, and the returned observation starts the
    next episode (time left 1)."""
    venv = SB3VecEnv(num_envs=8, sigma=0.08)
    ref = BraitenbergVectorEnv(8, sigma=0.08, autoreset_mode="same_step")
    venv.seed(3)
    obs = venv.reset()
    ref_obs, _ = ref.reset(seed=[3 + i for i in range(8)])
    np.testing.assert_array_equal(obs, ref_obs)
    act = np.tile(np.array([0.0, 0.3], np.float32), (8, 1))
    for k in range(160):
        venv.step_async(act)
        obs, rew, done, infos = venv.step_wait()
        ref_obs, ref_rew, _, _, ref_info = ref.step(act)
        assert rew.dtype == np.float32 and obs.dtype == np.float32
        np.testing.assert_allclose(rew, ref_rew.astype(np.float32))
        if k < 159:
            assert not done.any() and all(i == {} for i in infos)
    assert done.all()
    np.testing.assert_array_equal(obs, ref_obs)
    assert np.all(obs[:, 2] == 1.0)  # a new episode: all its time left
    for i, info in enumerate(infos):
        np.testing.assert_array_equal(info["terminal_observation"], ref_info["final_obs"][i])
        assert info["TimeLimit.truncated"] is True and info["episode"]["l"] == 160
        assert info["is_success"] == ref_info["final_info"]["is_success"][i]


def test_sb3_wrappers_and_evaluate_policy_run_without_warnings(recwarn):
    venv = VecNormalize(VecMonitor(SB3VecEnv(num_envs=4, sigma=0.05)))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, seed=0, device="cpu")
    without_log_folder(model).learn(256)
    mean, _ = evaluate_policy(model, venv, n_eval_episodes=4)
    assert math.isfinite(mean)
    assert not [w for w in recwarn.list if "bvphys" in str(w.filename) or "Monitor" in str(w)]


def test_adapter_refuses_a_next_step_env():
    with pytest.raises(BvphysError, match="same_step"):
        SB3VecEnv(BraitenbergVectorEnv(2))


def test_ppo_learns_beyond_the_naive_line():
    """PPO with the example's settings (examples/sb3_ppo.py) for 655 360 steps (40
    rollouts, seed 0, one torch thread: about 30 s here) against the naive line, both
    judged in the environment on 2000 episodes from the Table II start at sigma 0.08
    (seed [0, 2]). PPO must lead by more than 4 combined standard errors (false-alarm
    rate ~3e-5 if they were equal; independent episodes, so unpaired)."""
    torch.set_num_threads(1)
    env = SB3VecEnv(num_envs=64, sigma=0.08)
    model = PPO("MlpPolicy", env, seed=0, device="cpu", **ppo_settings())
    without_log_folder(model).learn(40 * 64 * 256)
    ppo = success_in_env(policy_of(model), 2000, seed=20_000, sigma=0.08)
    line = success_in_env(
        line_policy(), 2000, seed=20_000, sigma=0.08, action_mode="wheels", filter_tau=0
    )
    se = math.sqrt(ppo.rate * (1 - ppo.rate) / ppo.n + line.rate * (1 - line.rate) / line.n)
    assert ppo.rate - line.rate > 4 * se, (ppo, line)


def test_the_ppo_example_writes_its_json_and_model(tmp_path):
    """examples/sb3_ppo.py with a 3-second budget: the JSON has the documented keys and
    a rate inside its own interval; the model file loads back."""
    import json

    from examples.sb3_ppo import main

    out, model = tmp_path / "ppo.json", tmp_path / "m" / "model.zip"
    argv = ["--budget-minutes", "0.05", "--envs", "8", "--out", str(out), "--save", str(model)]
    assert main(argv) == 0
    res = json.loads(out.read_text())
    keys = {"algorithm", "sigma", "timesteps", "wall_s", "success_rate", "success_ci95"}
    assert keys <= set(res) and res["sigma"] == 0.08
    lo, hi = res["success_ci95"]
    assert lo <= res["success_rate"] <= hi
    assert PPO.load(model).num_timesteps == res["kept_timesteps"] <= res["timesteps"]
    # budget mode says its wall clock; how many validations fit in 3 s depends on the
    # machine's load (none, on a loaded one), so their curve is checked in step mode below
    assert "wall_s" in res and isinstance(res["validation"], list)


def test_the_ppo_example_is_reproducible_in_timesteps(tmp_path):
    """Issue 26: with --timesteps the run is a function of its inputs: twice the same
    JSON, bit for bit (PPO on CPU, one torch thread, seeded; the environment's streams
    seeded). A short run (16 384 steps) stands for the README's 500 000."""
    import json

    from examples.sb3_ppo import main

    outs = []
    for i in range(2):
        out = tmp_path / f"r{i}.json"
        argv = ["--timesteps", "16384", "--envs", "8", "--check-every", "2", "--seed", "3"]
        assert main([*argv, "--out", str(out), "--save", str(tmp_path / f"m{i}.zip")]) == 0
        outs.append(out.read_text())
    assert outs[0] == outs[1] and "wall_s" not in outs[0]
    curve = json.loads(outs[0])["validation"]  # validations every 2 rollouts, in order
    steps = [v["timesteps"] for v in curve]
    assert len(steps) >= 2 and steps == sorted(steps) and steps[-1] <= 16384
    assert all(0.0 <= v["success_rate"] <= 1.0 for v in curve)


@pytest.mark.parametrize(
    "bad", [["--sigma", "-1"], ["--budget-minutes", "0"], ["--envs", "0"], ["--timesteps", "0"]]
)
def test_the_ppo_example_refuses_bad_input_and_writes_nothing(tmp_path, bad, capsys):
    from examples.sb3_ppo import main

    out = tmp_path / "x.json"
    assert main([*bad, "--out", str(out), "--save", str(tmp_path / "m" / "a.zip")]) == 2
    assert "sb3_ppo: error:" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []


def test_set_attr_changes_the_simulation_and_get_attr_tells_the_truth():
    """Issue 26: ``set_attr("sigma", 0.2)`` did nothing (get_attr said 0.2, the run kept
    its sigma). Now it changes the running simulation: the same seed and actions give
    other observations than the untouched adapter (twin); a subset of sub-environments
    and a setting that cannot change are refused."""
    a, b = SB3VecEnv(num_envs=8, sigma=0.08), SB3VecEnv(num_envs=8, sigma=0.08)
    for v in (a, b):
        v.seed(4)
        v.reset()
    a.set_attr("sigma", 0.3)
    assert a.get_attr("sigma") == [0.3] * 8 and a.env.params.sigma == 0.3
    assert b.get_attr("sigma") == [0.08] * 8
    act = np.zeros((8, 2), np.float32)
    for v in (a, b):
        v.step_async(act)
    assert not np.allclose(a.step_wait()[0], b.step_wait()[0])
    with pytest.raises(BvphysError, match="every sub-environment"):
        a.set_attr("sigma", 0.1, indices=[0, 1])
    with pytest.raises(BvphysError, match="cannot set"):
        a.set_attr("objective", "paper")


def test_evaluate_policy_on_the_adapter_itself_does_not_warn(recwarn):
    """Issue 26: ``evaluate_policy`` on the adapter warned that it was not wrapped in a
    Monitor. The adapter is SB3's VecMonitor over the batch: no warning, and whole
    160-step episodes are reported."""
    venv = SB3VecEnv(num_envs=4, sigma=0.05)
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, seed=0, device="cpu")
    rewards, lengths = evaluate_policy(
        model, venv, n_eval_episodes=4, return_episode_rewards=True, warn=True
    )
    assert lengths == [160] * 4 and all(math.isfinite(r) for r in rewards)
    assert not [w for w in recwarn.list if "Monitor" in str(w.message)]


def test_training_writes_no_log_folder_outside_what_the_user_named(monkeypatch):
    """SB3's default logger creates an empty ``SB3-<time>`` folder in the temp directory
    at each ``learn``; with `without_log_folder` its maker is never called (made to raise
    here). Planted twin: the plain model calls it."""
    import stable_baselines3.common.utils as sb3_utils

    def refuse(*args, **kwargs):
        raise AssertionError("SB3's default logger was made")

    monkeypatch.setattr(sb3_utils, "configure_logger", refuse)
    venv = SB3VecEnv(num_envs=2, sigma=0.08)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, seed=0, device="cpu")
    without_log_folder(model).learn(32)
    plain = PPO("MlpPolicy", venv, n_steps=16, batch_size=32, seed=0, device="cpu")
    with pytest.raises(AssertionError, match="default logger was made"):
        plain.learn(32)

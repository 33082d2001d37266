"""The Gymnasium environments."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

from bvphys.envs import ENV_ID, BraitenbergEnv, BraitenbergVectorEnv
from bvphys.model.controllers import LinearController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize(
    "kwargs", [{}, {"action_mode": "rbf"}, {"include_pose": True}, {"backend": "physics"}]
)
def test_check_env_passes(kwargs):
    check_env(BraitenbergEnv(**kwargs), skip_render_check=True)


def test_make_and_make_vec():
    env = gym.make(ENV_ID, sigma=0.05)
    assert isinstance(env.unwrapped, BraitenbergEnv)
    venv = gym.make_vec(ENV_ID, num_envs=3)
    assert isinstance(venv, BraitenbergVectorEnv) and venv.num_envs == 3
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP


def run_episode(env, seed, pose=None):
    obs, _ = env.reset(seed=seed, options=None if pose is None else {"pose": pose})
    total, obs_seq = 0.0, [obs]
    for _ in range(1000):
        obs, r, term, trunc, _ = env.step(np.clip(4.0 - obs[:2], 0.0, 4.0))
        total += r
        obs_seq.append(obs)
        if term or trunc:
            break
    return total, np.array(obs_seq)


def test_same_seed_same_episode():
    env = BraitenbergEnv(sigma=0.08)
    a, oa = run_episode(env, 7)
    b, ob = run_episode(env, 7)
    c, _ = run_episode(env, 8)
    assert a == b and np.array_equal(oa, ob) and a != c


@pytest.mark.parametrize("pose", [(-2.8, 0.0, 0.0), (1.5, -2.0, 2.0)])
def test_naive_policy_return_equals_the_trainer_episode_return(pose):
    """Same start, same noise stream (seed s): the env episode's return is the trainer's
    episode return (simulate with terminate=True, reward eq. 11 while moving)."""
    env = BraitenbergEnv(sigma=0.08)
    total, _ = run_episode(env, 11, pose)
    roll = simulate(
        World(),
        LinearController(),
        np.array([pose]),
        8.0,
        0.05,
        np.random.default_rng(11),
        sigma=0.08,
        terminate=True,
        record=False,
    )
    assert total == pytest.approx(roll.returns[0], rel=1e-12, abs=1e-12)


def test_vector_env_contract_and_next_step_autoreset():
    n = 64
    venv = BraitenbergVectorEnv(num_envs=n, sigma=0.1)
    obs, info = venv.reset(seed=3)
    assert obs.shape == (n, 2) and venv.observation_space.contains(obs)
    assert venv.action_space.shape == (n, 2)
    assert isinstance(venv.single_action_space, gym.spaces.Box)
    done_prev = np.zeros(n, dtype=bool)
    seen_reset = False
    for _ in range(200):
        act = venv.action_space.sample()
        obs, r, term, trunc, info = venv.step(act)
        assert obs.shape == (n, 2) and r.shape == (n,) and r.dtype == np.float64
        assert term.dtype == np.bool_ and trunc.dtype == np.bool_
        assert venv.observation_space.contains(obs)
        # NEXT_STEP: the step after an episode ended is a reset: reward 0, not done
        if np.any(done_prev):
            seen_reset = True
            assert np.all(r[done_prev] == 0.0)
            assert not np.any(term[done_prev] | trunc[done_prev])
        done_prev = term | trunc
    assert seen_reset
    # determinism of the whole batch under a seed
    a = BraitenbergVectorEnv(num_envs=8, sigma=0.1)
    b = BraitenbergVectorEnv(num_envs=8, sigma=0.1)
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    for _ in range(50):
        act = np.clip(4.0 - oa, 0.0, 4.0)
        oa, ra, *_ = a.step(act)
        ob, rb, *_ = b.step(act)
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)


def test_vector_env_matches_single_env_for_one_sub_env():
    single = BraitenbergEnv(sigma=0.05)
    vec = BraitenbergVectorEnv(num_envs=1, sigma=0.05)
    o1, _ = single.reset(seed=2, options={"pose": (-2.0, 1.0, -0.3)})
    o2, _ = vec.reset(seed=2, options={"pose": (-2.0, 1.0, -0.3)})
    np.testing.assert_array_equal(o1, o2[0])
    for _ in range(160):
        o1, r1, term, trunc, _ = single.step(np.clip(4.0 - o1, 0, 4))
        o2, r2, *_ = vec.step(np.clip(4.0 - o2, 0, 4))
        np.testing.assert_array_equal(o1, o2[0])
        assert r1 == r2[0]
        if term or trunc:  # from here the vector env autoresets, the single one stops
            break


@pytest.mark.parametrize(
    "bad", [np.zeros(3), np.array([5.0, 1.0]), np.array([-0.1, 1.0]), np.array([np.nan, 1.0])]
)
def test_bad_actions_raise(bad):
    env = BraitenbergEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(bad)
    venv = BraitenbergVectorEnv(num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ValueError):
        venv.step(np.stack([bad, bad]) if bad.shape == (2,) else np.zeros((2, 3)))


def test_rgb_array_render():
    env = BraitenbergEnv(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([1.0, 1.0]))
    img = env.render()
    assert img.shape == (400, 400, 3) and img.dtype == np.uint8


def test_make_with_the_module_prefix_needs_no_import():
    env = gym.make("bvphys.envs:bvphys/Braitenberg3a-v0")
    assert isinstance(env.unwrapped, BraitenbergEnv)


def test_registration_sets_the_episode_length():
    env = gym.make(ENV_ID)
    assert env.spec.max_episode_steps == 160  # t_f / h = 8 / 0.05
    obs, _ = env.reset(seed=0)
    steps, done = 0, False
    while not done:
        obs, _, term, trunc, info = env.step(np.zeros(2, dtype=np.float64))  # stand still
        steps += 1
        done = term or trunc
    assert steps == 160 and trunc
    assert "is_success" in info and info["is_success"] is False  # it stood at its start


def test_info_says_success_stimulus_and_loss_at_episode_end():
    env = BraitenbergEnv(sigma=0.0)
    env.reset(seed=0, options={"pose": (-0.3, 0.0, 0.0)})  # at the source, heading on
    _, _, term, trunc, info = env.step(np.zeros(2))
    assert "is_success" not in info and info["stimulus"] > 3.3 and info["lost"] is False
    for _ in range(200):
        _, _, term, trunc, info = env.step(np.zeros(2))
        if term or trunc:
            break
    assert info["is_success"] is True  # it stood within the success radius to the end


def test_vector_env_info_and_a_list_of_seeds():
    venv = BraitenbergVectorEnv(num_envs=4, sigma=0.08)
    a, _ = venv.reset(seed=[1, 2, 3, 4])
    b, _ = BraitenbergVectorEnv(num_envs=4, sigma=0.08).reset(seed=[1, 2, 3, 4])
    c, _ = BraitenbergVectorEnv(num_envs=4, sigma=0.08).reset(seed=[1, 2, 3, 5])
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)  # every seed of the list counts, not only the first
    ends = 0
    for _ in range(200):
        _, _, term, trunc, info = venv.step(np.full((4, 2), 1.0))
        done = term | trunc
        np.testing.assert_array_equal(info["_is_success"], done)
        assert not np.any(info["is_success"] & ~done)
        ends += int(done.sum())
    assert ends > 0
    assert info["stimulus"].shape == (4,) and info["lost"].dtype == bool

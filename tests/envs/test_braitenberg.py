"""The Gymnasium environments: conventions, objectives, action modes, autoreset."""

import itertools
import math
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

from bvphys.envs import ENV_ID, BraitenbergEnv, BraitenbergVectorEnv
from bvphys.envs.params import REACH_BONUS, REACH_SCALE
from bvphys.errors import BvphysError
from bvphys.model.controllers import LinearController
from bvphys.model.philox import run_key
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from bvphys.sim.state import SimState

MODES = list(itertools.product(["reach", "paper"], ["unicycle", "wheels", "rbf"]))


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize(("objective", "action_mode"), MODES)
def test_check_env_passes_with_warnings_as_errors(objective, action_mode):
    env = gym.make(ENV_ID, objective=objective, action_mode=action_mode, render_mode="rgb_array")
    check_env(env.unwrapped)


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize(
    "kwargs",
    [{"include_pose": True, "time_left": False}, {"backend": "physics"}, {"filter_start": "raw"}],
)
def test_check_env_passes_for_the_other_options(kwargs):
    check_env(gym.make(ENV_ID, **kwargs).unwrapped, skip_render_check=True)


@pytest.mark.parametrize(("objective", "action_mode"), MODES)
def test_spaces_are_float32_with_finite_bounds(objective, action_mode):
    env = BraitenbergEnv(objective=objective, action_mode=action_mode, include_pose=True)
    for space in (env.observation_space, env.action_space):
        assert space.dtype == np.float32
        assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)


def test_make_and_make_vec():
    env = gym.make(ENV_ID, sigma=0.05)
    assert isinstance(env.unwrapped, BraitenbergEnv)
    assert env.spec.max_episode_steps is None  # the env ends its episodes at t_f / h
    venv = gym.make_vec(ENV_ID, num_envs=3)
    assert isinstance(venv, BraitenbergVectorEnv) and venv.num_envs == 3
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    same = BraitenbergVectorEnv(2, autoreset_mode="same_step")
    assert same.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP


def _episode_length(env, seed=0):
    env.reset(seed=seed)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for k in range(1, 10_000):
        _, _, term, trunc, _ = env.step(zero)
        if term or trunc:
            return k, trunc
    raise AssertionError("the episode never ended")


@pytest.mark.parametrize("t_f, steps", [(8.0, 160), (20.0, 400), (2.0, 40)])
def test_t_f_passed_to_make_sets_the_episode_length(t_f, steps):
    """Issue 22: on e0987ed ``gym.make(ENV_ID, t_f=20.0)`` still ended every episode after
    the registered 160 steps (TimeLimit). The reach objective never terminates, so the
    episode's end is the time limit alone; the vector env agrees."""
    env = gym.make(ENV_ID, t_f=t_f, objective="reach")
    assert _episode_length(env) == (steps, True)
    venv = gym.make_vec(ENV_ID, num_envs=2, t_f=t_f, objective="reach")
    venv.reset(seed=0)
    zero = np.zeros((2, *venv.single_action_space.shape), dtype=np.float32)
    for k in range(1, steps + 1):
        obs, _, term, trunc, _ = venv.step(zero)
        if k < steps:
            assert not trunc.any() and not term.any()
    assert trunc.all()


def test_make_with_the_module_prefix_needs_no_import():
    env = gym.make("bvphys.envs:bvphys/Braitenberg3a-v0")
    assert isinstance(env.unwrapped, BraitenbergEnv)


def episode(env, seed, policy, pose=None):
    """(return, observations, last info) of one episode."""
    obs, _ = env.reset(seed=seed, options=None if pose is None else {"pose": pose})
    total, seq = 0.0, [obs]
    for _ in range(1000):
        obs, r, term, trunc, info = env.step(policy(obs))
        total += r
        seq.append(obs)
        if term or trunc:
            return total, np.array(seq), info
    raise AssertionError("the episode never ended")


def naive(obs):
    """The naive line v = 4 - s on the wheels mode (readings back from m and d)."""
    m, half = 4.0 * float(obs[0]), float(obs[1]) / 10.0
    v = 4.0 - np.array([m + half, m - half])
    return np.clip(v / 2.0 - 1.0, -1.0, 1.0).astype(np.float32)


def test_same_seed_same_episode():
    env = BraitenbergEnv(sigma=0.08)
    turn = lambda obs: np.array([0.0, np.clip(-obs[1], -1, 1)], dtype=np.float32)  # noqa: E731
    a, oa, _ = episode(env, 7, turn)
    b, ob, _ = episode(env, 7, turn)
    c, _, _ = episode(env, 8, turn)
    assert a == b and np.array_equal(oa, ob) and a != c


@pytest.mark.parametrize("pose", [(-2.8, 0.0, 0.0), (1.5, -2.0, 2.0)])
def test_paper_objective_return_equals_the_trainer_episode_return(pose):
    """Same start, same noise (seed 11: the env's vehicle draws the step noise
    ``simulate(..., rng=11)`` draws): with the paper's objective, raw readings and the
    naive line, the env's return is the trainer's eq. (11) return. The observations
    are float32, so readings come back to ~1e-7: agreement to 1e-5. A step of noise out
    of line (the twin: the run keyed alike, started at step 1) is far off."""
    env = BraitenbergEnv(sigma=0.08, objective="paper", action_mode="wheels")
    total, _, _ = episode(env, 11, naive, pose)

    def trainer_return(shift):
        kw = dict(sigma=0.08, terminate=True, record=False)
        if not shift:
            return simulate(World(), LinearController(), np.array([pose]), 8.0, 0.05, 11, **kw)
        key = run_key(np.random.default_rng(11))
        state = replace(SimState.start(np.array([pose])), noise_key=key, steps=1)
        return simulate(World(), LinearController(), None, 8.0, 0.05, 0, state=state, **kw)

    assert total == pytest.approx(trainer_return(False).returns[0], rel=1e-5)
    assert total != pytest.approx(trainer_return(True).returns[0], rel=1e-3)


def test_reach_return_telescopes_to_the_final_stimulus_and_the_bonus():
    """The reach reward is 10 dS per step plus 10 if S >= 3.3 at t_f: the return is
    10 (S_T - S_0) + 10 [success], whatever the policy (here random, seed 4)."""
    env = BraitenbergEnv(sigma=0.05)
    rng = np.random.default_rng(4)
    for pose in [(-2.0, 0.3, 0.0), (-0.3, 0.0, 0.0)]:  # far, and at the source
        _, info0 = env.reset(seed=4, options={"pose": pose})
        total, done = 0.0, False
        while not done:
            # creeping (forward speed <= 0.02) with random turns
            act = np.array([-1 + 0.01 * rng.uniform(), rng.uniform(-1, 1)], np.float32)
            _, r, term, trunc, info = env.step(act)
            total += r
            done = term or trunc
        assert not term and trunc  # reach never terminates early
        expect = REACH_SCALE * (info["stimulus"] - info0["stimulus"])
        expect += REACH_BONUS * info["is_success"]
        assert total == pytest.approx(expect, rel=1e-9, abs=1e-9)
    assert info["is_success"] is True  # the second start stayed at the source


def test_unicycle_mode_maps_forward_speed_and_turn_rate():
    env = BraitenbergEnv(sigma=0.0)
    env.reset(seed=0, options={"pose": (-2.0, 0.0, 0.0)})
    _, _, _, _, info = env.step(np.array([0.0, 0.5], dtype=np.float32))
    # forward speed (0 + 1) 4 / 2 = 2, turn rate 0.5 * 3 = 1.5 rad/s, one Euler step h
    np.testing.assert_allclose(info["pose"], [-2.0 + 2.0 * 0.05, 0.0, 1.5 * 0.05], atol=1e-12)


def test_vector_env_next_step_autoreset():
    n = 64
    venv = BraitenbergVectorEnv(num_envs=n, sigma=0.1, objective="paper")
    obs, _ = venv.reset(seed=3)
    assert obs.shape == (n, 3) and venv.observation_space.contains(obs)
    done_prev, seen_reset = np.zeros(n, dtype=bool), False
    for _ in range(200):
        obs, r, term, trunc, _ = venv.step(venv.action_space.sample())
        assert obs.dtype == np.float32 and venv.observation_space.contains(obs)
        if np.any(done_prev):  # NEXT_STEP: the step after an end is a reset
            seen_reset = True
            assert np.all(r[done_prev] == 0.0)
            assert not np.any(term[done_prev] | trunc[done_prev])
        done_prev = term | trunc
    assert seen_reset


def test_vector_env_matches_the_single_env_in_both_autoreset_modes():
    """One sub-environment, same seed: the same episode as the single env. SAME_STEP hands
    the ended episode over in final_obs / final_info and returns the next episode's first
    observation, which is the single env's next reset."""
    single = BraitenbergEnv(sigma=0.05)
    same = BraitenbergVectorEnv(num_envs=1, sigma=0.05, autoreset_mode="same_step")
    nxt = BraitenbergVectorEnv(num_envs=1, sigma=0.05)
    pose = {"pose": (-2.0, 1.0, -0.3)}
    o1, _ = single.reset(seed=2, options=pose)
    o2, _ = same.reset(seed=2, options=pose)
    o3, _ = nxt.reset(seed=2, options=pose)
    np.testing.assert_array_equal(o1, o2[0])
    act = np.array([0.2, -0.1], dtype=np.float32)
    for k in range(160):
        o1, r1, term, trunc, i1 = single.step(act)
        o2, r2, _, tr2, i2 = same.step(act[None])
        o3, r3, *_ = nxt.step(act[None])
        assert r1 == r2[0] == r3[0]
        np.testing.assert_array_equal(o1, o3[0])
        if k < 159:
            np.testing.assert_array_equal(o1, o2[0])
            assert "final_obs" not in i2
    assert trunc and tr2[0] and i2["_final_obs"][0] and i2["_final_info"][0]
    np.testing.assert_array_equal(i2["final_obs"][0], o1)
    assert i2["final_info"]["is_success"][0] == i1["is_success"]
    np.testing.assert_array_equal(single.reset()[0], o2[0])


def test_vector_env_info_and_a_list_of_seeds():
    venv = BraitenbergVectorEnv(num_envs=4, sigma=0.08, objective="paper")
    a, _ = venv.reset(seed=[1, 2, 3, 4])
    b, _ = BraitenbergVectorEnv(num_envs=4, sigma=0.08, objective="paper").reset(seed=[1, 2, 3, 4])
    c, _ = BraitenbergVectorEnv(num_envs=4, sigma=0.08, objective="paper").reset(seed=[1, 2, 3, 5])
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)  # every seed of the list counts, not only the first
    ends = 0
    for _ in range(200):
        _, _, term, trunc, info = venv.step(np.full((4, 2), -0.5, dtype=np.float32))
        done = term | trunc
        np.testing.assert_array_equal(info["_is_success"], done)
        assert not np.any(info["is_success"] & ~done)
        ends += int(done.sum())
    assert ends > 0
    assert info["stimulus"].shape == (4,) and info["lost"].dtype == bool


def test_registration_sets_the_episode_length_and_is_success():
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    steps, done = 0, False
    while not done:  # stand still: forward speed 0, no turn
        _, _, term, trunc, info = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        steps += 1
        done = term or trunc
    assert steps == 160 and trunc and info["is_success"] is False


def test_filtered_observation_is_less_noisy_than_the_raw_one():
    """Seed 0, 4000 vehicles standing still at one pose: the observed difference d has
    the filter's stationary sd 5 sqrt(2) sigma sqrt(K / ((2 - K) h)) with tau 0.5 s, and
    sd 5 sqrt(2) sigma / sqrt(h) raw; each within 4 SE (sd / sqrt(2 n))."""
    out = {}
    for tau in (0.5, 0.0):
        venv = BraitenbergVectorEnv(4000, sigma=0.1, filter_tau=tau)
        venv.reset(seed=0, options={"pose": (-2.0, 0.0, 0.0)})
        obs, *_ = venv.step(np.tile(np.array([-1.0, 0.0], np.float32), (4000, 1)))
        out[tau] = obs[:, 1].astype(float)
    k = 0.1
    for tau, sd in ((0.5, 0.1 * math.sqrt(k / ((2 - k) * 0.05))), (0.0, 0.1 / math.sqrt(0.05))):
        sd *= 5 * math.sqrt(2)
        assert abs(out[tau].std(ddof=1) - sd) <= 4 * sd / math.sqrt(2 * 3999), tau


@pytest.mark.parametrize(
    "bad",
    [
        np.zeros(3, np.float32),
        np.array([1.5, 0.0], np.float32),
        np.array([-1.01, 0.0]),
        np.array([np.nan, 0.0]),
        np.array(["a", "b"]),
    ],
)
def test_bad_actions_raise(bad):
    """Gymnasium's error for an action not in the space (``gymnasium.error.InvalidAction``),
    which is a ValueError too."""
    env = BraitenbergEnv()
    env.reset(seed=0)
    with pytest.raises(gym.error.InvalidAction) as err:
        env.step(bad)
    assert isinstance(err.value, ValueError)
    venv = BraitenbergVectorEnv(num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(gym.error.InvalidAction):
        venv.step(np.stack([bad, bad]) if bad.shape == (2,) else np.zeros((2, 3)))


@pytest.mark.parametrize(
    ("kwargs", "choices"),
    [
        ({"objective": "win"}, "reach, paper"),
        ({"action_mode": "legs"}, "unicycle, wheels, rbf"),
        ({"start": "moon"}, "ring, square"),
        ({"backend": "sde"}, "kinematic, physics"),
        ({"filter_start": "cold"}, "settled, raw"),
        ({"filter_tau": -1.0}, "tau"),
        ({"sigma": -0.1}, "sigma"),
    ],
)
def test_unknown_options_name_the_choices(kwargs, choices):
    with pytest.raises(BvphysError, match=choices):
        BraitenbergEnv(**kwargs)
    with pytest.raises(BvphysError, match="next_step, same_step, disabled"):
        BraitenbergVectorEnv(2, autoreset_mode="later")


def test_render_and_close_single_and_vector():
    env = BraitenbergEnv(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([1.0, 0.0], np.float32))
    img = env.render()
    assert img.shape == (400, 400, 3) and img.dtype == np.uint8
    env.close()
    # issue 26: the vector env drew only its first sub-environment; it tiles them now
    venv = BraitenbergVectorEnv(5, render_mode="rgb_array")
    venv.reset(seed=0)
    for _ in range(10):
        venv.step(np.tile(np.array([1.0, 0.0], np.float32), (5, 1)))
    frame = venv.render()
    assert frame.shape == (400, 600, 3) and frame.std() > 0  # 3 tiles a row, 200 px each
    tiles = [frame[r : r + 200, c : c + 200] for r in (0, 200) for c in (0, 200, 400)]
    assert all(t.std() > 0 for t in tiles[:5]) and tiles[5].max() == 0  # one blank tile
    assert len({t.tobytes() for t in tiles[:5]}) == 5  # each its own vehicle
    venv.close()
    many = BraitenbergVectorEnv(40, render_mode="rgb_array")
    many.reset(seed=0)
    assert many.render().shape == (800, 800, 3)  # the first 16, 4 x 4
    assert BraitenbergVectorEnv(2).render() is None


def test_vector_env_follows_gymnasiums_order_and_seed_conventions():
    """Issue 26: step() before reset() raised nothing; a seed list of the wrong length was
    accepted; reading np_random_seed replaced the generator (its seed was never set)."""
    from gymnasium.error import ResetNeeded

    venv = BraitenbergVectorEnv(3)
    zero = np.zeros((3, 2), dtype=np.float32)
    with pytest.raises(ResetNeeded):
        venv.step(zero)
    with pytest.raises(BvphysError, match="one seed per sub-environment"):
        venv.reset(seed=[1, 2])

    def episode(read_seed):
        v = BraitenbergVectorEnv(3)
        obs = [v.reset(seed=7)[0]]
        if read_seed:
            assert v.np_random_seed == 7
        obs += [v.step(zero)[0] for _ in range(5)]
        return np.array(obs)

    np.testing.assert_array_equal(episode(True), episode(False))


def test_every_vector_info_key_has_its_mask():
    venv = BraitenbergVectorEnv(4)
    _, info = venv.reset(seed=0)
    for _ in range(2):
        keys = [k for k in info if not k.startswith("_")]
        assert keys and all(f"_{k}" in info and info[f"_{k}"].shape == (4,) for k in keys), info
        _, _, _, _, info = venv.step(np.zeros((4, 2), dtype=np.float32))


def test_set_attr_changes_the_running_simulation():
    """Issue 26: setting sigma on the SB3 adapter did nothing to the simulation. The
    vector env's set_attr changes it (a noise curriculum); twin: the untouched env keeps
    its noise, so the two runs part; unknown or space-changing settings are refused."""
    a, b = BraitenbergVectorEnv(64, sigma=0.08), BraitenbergVectorEnv(64, sigma=0.08)
    a.reset(seed=3)
    b.reset(seed=3)
    a.set_attr("sigma", 0.0)
    assert a.get_attr("sigma") == (0.0,) * 64 and b.get_attr("sigma") == (0.08,) * 64
    act = np.zeros((64, 2), dtype=np.float32)
    oa, ob = a.step(act)[0], b.step(act)[0]
    assert not np.allclose(oa, ob)
    a.set_attr("sigma", [0.05] * 64)
    assert a.params.sigma == 0.05
    for name, value, fragment in (
        ("objective", "paper", "cannot set"),
        ("sigma", [0.1, 0.2] + [0.1] * 62, "equal ones"),
        ("sigma", -1.0, "sigma"),
    ):
        with pytest.raises(BvphysError, match=fragment):
            a.set_attr(name, value)


@pytest.mark.parametrize("objective", ["reach", "paper"])
@pytest.mark.parametrize("mode", ["next_step", "same_step", "disabled"])
@pytest.mark.parametrize("seed", [[5, 9, 2026], 7])
def test_vector_env_equals_gymnasiums_sync_vector_env_of_the_single_env(objective, mode, seed):
    """Issue 26: sub-environment i with seed[i] (or, for one int, seed + i) is the single
    env with that seed, episode for episode, through Gymnasium's own SyncVectorEnv, with
    its autoresets (1 s episodes: several in 70 steps; the paper objective also ends
    episodes early), so switching the vectorisation mode does not change the data. Each
    vehicle draws its own counter-based stream; on e0987ed one stream fed the batch and
    sub-environment 0 with seed 1 was not the single env with seed 1."""
    from gymnasium.vector import SyncVectorEnv

    from bvphys.envs.braitenberg import AUTORESET_MODES

    kw = dict(sigma=0.1, t_f=1.0, objective=objective)
    ours = BraitenbergVectorEnv(3, autoreset_mode=mode, **kw)
    ref = SyncVectorEnv(
        [lambda: BraitenbergEnv(**kw) for _ in range(3)],
        autoreset_mode=AUTORESET_MODES[mode],
    )
    o1, _ = ours.reset(seed=seed)
    o2, _ = ref.reset(seed=seed)
    np.testing.assert_array_equal(o1, o2)
    acts = np.random.default_rng(0).uniform(-1, 1, (70, 3, 2)).astype(np.float32)
    ends = 0
    for a in acts:
        s1, s2 = ours.step(a), ref.step(a)
        for x, y in zip(s1[:4], s2[:4]):
            np.testing.assert_array_equal(x, y)
        if mode == "disabled" and (s1[2] | s1[3]).any():  # the user resets the ended ones
            mask = s1[2] | s1[3]
            r1, r2 = (
                ours.reset(options={"reset_mask": mask}),
                ref.reset(options={"reset_mask": mask.copy()}),
            )
            np.testing.assert_array_equal(r1[0], r2[0])
        if mode == "same_step" and s1[2].any() | s1[3].any():
            for i in np.flatnonzero(s1[2] | s1[3]):
                np.testing.assert_array_equal(s1[4]["final_obs"][i], s2[4]["final_obs"][i])
        ends += int((s1[2] | s1[3]).sum())
    assert ends >= 6  # the comparison went through autoresets


def test_disabled_autoreset_refuses_to_step_an_ended_episode():
    venv = BraitenbergVectorEnv(2, autoreset_mode="disabled", t_f=0.1)
    venv.reset(seed=0)
    zero = np.zeros((2, 2), np.float32)
    venv.step(zero)
    *_, trunc, _ = venv.step(zero)
    assert trunc.all()
    with pytest.raises(BvphysError, match="reset_mask"):
        venv.step(zero)
    with pytest.raises(BvphysError, match="at least one"):
        venv.reset(options={"reset_mask": np.zeros(2, bool)})
    obs, info = venv.reset(options={"reset_mask": np.array([True, False])})
    assert info["_pose"].tolist() == [True, False]
    with pytest.raises(BvphysError, match="ended"):  # sub-environment 1 still ended
        venv.step(zero)

"""The swarm as a PettingZoo environment (``bvphys.envs.swarm_v0``).

PettingZoo's own checks (the Parallel API test, the seed test, the AEC API test through
its wrapper) with every warning an error; the environment driven by a controller equals
``bvphys.simulate``'s physics run from the same seed and starts, bit for bit (a planted
twin, one draw of another seed, is caught); the batched form equals M single worlds.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import bvphys
from bvphys.envs import swarm_v0
from bvphys.errors import BvphysError
from bvphys.model.controllers import LinearController
from bvphys.model.swarm import VehicleLight, crowd_start

TABLE2 = (-2.8, 1.2, 0.0)


def test_parallel_api_and_seed_tests_pass() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parallel_api_test(swarm_v0.parallel_env(n_vehicles=5, t_f=2.0), num_cycles=1000)
        parallel_seed_test(lambda: swarm_v0.parallel_env(n_vehicles=5, t_f=1.0))
        light = {"light": VehicleLight(), "fixed_light": False, "start": "scatter"}
        parallel_api_test(swarm_v0.parallel_env(n_vehicles=4, t_f=1.0, **light))
        parallel_seed_test(lambda: swarm_v0.parallel_env(n_vehicles=4, t_f=0.5, **light))


def test_aec_form_passes_the_api_test() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        api_test(swarm_v0.env(n_vehicles=3, t_f=0.5), num_cycles=100)


def _drive(env, seed: int, controller) -> np.ndarray:
    """Poses ``(T + 1, N, 3)`` of an episode with ``controller`` acting on the observations."""
    obs, infos = env.reset(seed=seed)
    poses = [np.array([infos[a]["pose"] for a in env.possible_agents])]
    while env.agents:
        readings = np.array([obs[a] for a in env.agents])
        wheels, _ = controller.act(None, readings, env.params.h)
        obs, _, _, _, infos = env.step({a: wheels[i] for i, a in enumerate(env.agents)})
        poses.append(np.array([infos[a]["pose"] for a in env.possible_agents]))
    return np.array(poses)


@pytest.mark.parametrize("engine", ["auto", "numpy"])
@pytest.mark.parametrize(
    "settings",
    [{}, {"light": VehicleLight()}, {"light": VehicleLight(), "fixed_light": False}],
    ids=["dark", "lit", "no-fixed-light"],
)
def test_env_driven_by_a_controller_is_simulate(settings, engine: str) -> None:
    ctrl = LinearController()
    env = swarm_v0.parallel_env(n_vehicles=6, t_f=1.0, terminate_lost=False, engine=engine,
                                **settings)  # fmt: skip
    got = _drive(env, 7, ctrl)
    ref = bvphys.simulate(env.params.sim_world, ctrl, crowd_start(6, TABLE2), 1.0, 0.01,
                          rng=7, backend="physics", sigma=0.1, engine=engine)  # fmt: skip
    assert np.array_equal(got, ref.poses)
    other = bvphys.simulate(env.params.sim_world, ctrl, crowd_start(6, TABLE2), 1.0, 0.01,
                            rng=8, backend="physics", sigma=0.1, engine=engine)  # fmt: skip
    assert not np.array_equal(got, other.poses)  # the twin keyed by another seed


def test_batched_worlds_equal_single_worlds() -> None:
    kw = {"n_vehicles": 5, "t_f": 0.5, "light": VehicleLight(), "sigma": 0.4}
    vec = swarm_v0.vector_env(3, **kw)
    singles = [swarm_v0.parallel_env(**kw) for _ in range(3)]
    obs, _ = vec.reset(seed=10)
    first = [s.reset(seed=10 + m)[0] for m, s in enumerate(singles)]
    for m, s in enumerate(singles):
        assert np.array_equal(obs[m], [first[m][a] for a in s.possible_agents])
    rng = np.random.default_rng(0)
    ended = 0
    while singles[0].agents or singles[1].agents or singles[2].agents:
        act = rng.uniform(0, 4, (3, 5, 2))
        obs, rew, term, trunc, info = vec.step(act)
        for m, s in enumerate(singles):
            if not s.agents:
                continue
            o, r, te, tr, inf = s.step({a: act[m, s._index[a]] for a in s.agents})
            for a in o:
                i = s._index[a]
                assert np.array_equal(obs[m, i], o[a])
                assert (rew[m, i], term[m, i], trunc[m, i]) == (r[a], te[a], tr[a])
                assert np.array_equal(info["pose"][m, i], inf[a]["pose"])
                ended += te[a]
    assert ended > 0  # at sigma 0.4 some vehicles lost the light: ends were compared too
    assert vec.state().shape == (3, 20)


def test_agents_end_and_leave() -> None:
    env = swarm_v0.parallel_env(n_vehicles=8, sigma=0.4, t_f=2.0)
    env.reset(seed=1)
    assert env.agents == env.possible_agents
    seen = []
    while env.agents:
        _, _, term, trunc, infos = env.step({a: np.array([2.0, 2.0]) for a in env.agents})
        seen.append(len(env.agents))
        for a in term:
            assert infos[a]["pose"] and isinstance(infos[a]["contacts"], int)
    assert seen[0] <= 8 and seen[-1] == 0
    assert env.radius == 0.03
    assert env.state().shape == (32,)
    with pytest.raises(BvphysError, match="call reset"):
        env.step({})


def test_bad_settings_and_actions_are_refused() -> None:
    with pytest.raises(BvphysError, match="start"):
        swarm_v0.parallel_env(start="line")
    with pytest.raises(BvphysError, match="needs swarm.light"):
        swarm_v0.parallel_env(fixed_light=False)
    env = swarm_v0.parallel_env(n_vehicles=2)
    env.reset(seed=0)
    with pytest.raises(BvphysError, match="missing"):
        env.step({"vehicle_0": np.zeros(2)})
    with pytest.raises(BvphysError, match="unknown"):
        env.step({"vehicle_0": np.zeros(2), "vehicle_1": np.zeros(2), "car": np.zeros(2)})
    with pytest.raises(BvphysError, match="two finite"):
        env.step({"vehicle_0": np.zeros(3), "vehicle_1": np.zeros(2)})


def test_render_shows_the_world() -> None:
    env = swarm_v0.parallel_env(n_vehicles=4, render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(3):
        env.step({a: np.array([3.0, 3.0]) for a in env.agents})
    frame = env.render()
    assert frame is not None and frame.shape == (480, 640, 3) and frame.dtype == np.uint8
    env.close()

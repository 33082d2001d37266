"""A Stable-Baselines3 ``VecEnv`` over the swarm: one shared policy for every vehicle.

Needs the ``rl`` extra (stable-baselines3 and torch). `SwarmSB3VecEnv` makes every
vehicle of M swarm worlds (`bvphys.envs.swarm.SwarmVectorEnv`) one of SB3's
sub-environments, so a standard algorithm (PPO, SAC) learns one policy that all the
vehicles share (parameter sharing, the usual baseline for homogeneous swarms).

- **Observation** (float32, as the single-vehicle environment's): ``m = (s~_l + s~_r) /
  (2 g0)``, ``d = 5 (s~_l - s~_r)`` and, with ``time_left``, the fraction of the episode
  left; ``s~`` the readings low-pass filtered with time constant ``tau`` (seconds; 0:
  the raw readings), started at the first readings. The time left is off by default:
  with it and a start that is always the same relative to the source (the crowd ring),
  a policy can learn an open-loop path by the clock instead of using the sensors
  (measured: docs, "Swarms").
- **Action**: ``[-1, 1]^2`` float32, as the single-vehicle environment's ``unicycle``
  mode: forward speed ``(a_0 + 1) v_max / 2`` and turn rate ``a_1 turn_max``, the wheels
  ``u -+ a_1 turn_max d / 2`` (clipped by the body to ``[0, v_max]``).
- **Episodes**: every vehicle of a world ends together at t_f (``terminate_lost`` is
  refused: SB3 resets a sub-environment alone, a shared world cannot), so the batch
  resets at once, each ended episode's last observation in
  ``info["terminal_observation"]`` with ``TimeLimit.truncated`` (SB3 bootstraps it) and
  ``is_success`` (true S >= 3.3 at t_f).
- **Reward**: the swarm environment's (the rise of the sensed field, the bonus at t_f).
- **Seeds**: ``seed(s)`` keys world m with ``s + m`` at the next ``reset()``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.vec_env import VecEnv

from bvphys.envs.params import DIFF_SCALE, OBS_LIMIT
from bvphys.envs.swarm import SwarmVectorEnv
from bvphys.errors import BvphysError
from bvphys.model.filters import SensorFilter, filter_update
from bvphys.model.params import SUCCESS_THRESHOLD

F32 = NDArray[np.float32]


class SwarmSB3VecEnv(VecEnv):
    """M swarm worlds of N vehicles as ``M N`` SB3 sub-environments (module docstring).

    Args:
        num_worlds: M.
        tau: the observed readings' filter time constant (seconds; 0 = raw).
        turn_max: the turn rate of a full turn action (rad per time unit).
        time_left: observe the fraction of the episode left.
        **settings: `bvphys.envs.swarm_core.SwarmParams` fields (``n_vehicles``,
            ``sigma``, ``h``, ``light``, ...); ``terminate_lost`` must stay false.
    """

    def __init__(
        self,
        num_worlds: int = 8,
        tau: float = 0.5,
        turn_max: float = 3.0,
        time_left: bool = False,
        **settings: Any,
    ) -> None:
        if settings.setdefault("terminate_lost", False):
            raise BvphysError(
                "SwarmSB3VecEnv needs terminate_lost = False: SB3 resets one sub-environment "
                "at a time, and a vehicle of a shared world cannot start again alone"
            )
        self.env = SwarmVectorEnv(num_worlds, **settings)
        p = self.env.params
        self._gain = SensorFilter(tau).gain(p.h) if tau > 0 else 1.0
        self._turn = turn_max
        self._time_left = time_left
        self._g0 = max(p.sim_world.stimulus.peak if p.fixed_light else 1.0, 1e-12)
        self._limit = p.max_steps
        self._steps = 0
        self._filtered = np.zeros((num_worlds * p.n_vehicles, 2))
        self._actions: NDArray[Any] | None = None
        self._seed: int | None = None
        low = [-OBS_LIMIT, -OBS_LIMIT, 0.0][: 2 + time_left]
        high = [OBS_LIMIT, OBS_LIMIT, 1.0][: 2 + time_left]
        obs = spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)
        act = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        super().__init__(num_worlds * p.n_vehicles, obs, act)

    def _obs(self) -> F32:
        f = self._filtered
        out = np.empty((self.num_envs, 2 + self._time_left), dtype=np.float32)
        out[:, 0] = (f[:, 0] + f[:, 1]) * (0.5 / self._g0)
        out[:, 1] = (f[:, 0] - f[:, 1]) * DIFF_SCALE
        if self._time_left:
            out[:, 2] = 1.0 - self._steps / self._limit
        np.clip(out[:, :2], -OBS_LIMIT, OBS_LIMIT, out=out[:, :2])
        return out

    def _start(self, raw: NDArray[np.float64]) -> F32:
        self._steps = 0
        self._filtered = raw.reshape(-1, 2).copy()
        return self._obs()

    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        """World m is keyed with ``seed + m`` at the next ``reset()``."""
        self._seed = seed
        m = self.env.num_worlds
        return [
            None if seed is None else seed + i // (self.num_envs // m) for i in range(self.num_envs)
        ]

    def reset(self) -> F32:
        raw, _ = self.env.reset(seed=self._seed)
        self._seed = None
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._start(raw)

    def step_async(self, actions: NDArray[Any]) -> None:
        self._actions = np.asarray(actions, dtype=np.float64)

    def step_wait(self) -> tuple[F32, NDArray[np.float32], NDArray[np.bool_], list[Any]]:
        if self._actions is None:
            raise BvphysError("step_wait() called before step_async()")
        a = np.clip(self._actions, -1.0, 1.0)
        u = (a[:, 0] + 1.0) * (0.5 * self.env.params.v_max)
        half = a[:, 1] * (self._turn * 0.5 * self.env.params.world.vehicle.wheelbase)
        wheels = np.column_stack([u - half, u + half])
        self._actions = None
        raw, reward, _, trunc, info = self.env.step(wheels.reshape(self.env.action_space.shape))
        g = np.full(self.num_envs, self._gain)
        self._filtered = filter_update(self._filtered, raw.reshape(-1, 2), g)
        self._steps += 1
        obs = self._obs()
        done = trunc.reshape(-1)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done.all():  # every world's episode ends at t_f: report them, start anew
            s = info["stimulus"].reshape(-1)
            for i in range(self.num_envs):  # SB3's API is a list of dicts
                infos[i] = {
                    "terminal_observation": obs[i],
                    "TimeLimit.truncated": True,
                    "is_success": bool(s[i] >= SUCCESS_THRESHOLD),
                    "stimulus": float(s[i]),
                }
            obs = self._start(self.env.reset()[0])
        return obs, reward.reshape(-1).astype(np.float32), done, infos

    def close(self) -> None:
        self.env.close()

    def _indices(self, indices: None | int | Iterable[int]) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)

    def get_attr(self, attr_name: str, indices: None | int | Iterable[int] = None) -> list[Any]:
        """A setting (`SwarmParams` field) or attribute of the vector env, per index."""
        src = self.env.params if hasattr(self.env.params, attr_name) else self.env
        return [getattr(src, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        raise BvphysError("the swarm's settings are fixed: make a new SwarmSB3VecEnv")

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any) -> list[Any]:
        out = getattr(self.env, method_name)(*args, **kw)
        return [out] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._indices(indices))

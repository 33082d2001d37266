"""A Stable-Baselines3 ``VecEnv`` over the batched :class:`BraitenbergVectorEnv`.

Needs the ``rl`` extra (``pip install 'bvphys[rl]'``; stable-baselines3 and torch);
importing :mod:`bvphys.envs` alone never imports it.

SB3 wants the reset in the step that ends an episode, with the last observation of the
ended episode in ``info["terminal_observation"]``: the adapter runs the vector env in
Gymnasium's ``SAME_STEP`` autoreset mode, which is exactly that, so no sample is a dummy
step. Each ended episode's info also has ``TimeLimit.truncated`` (truncated and not
terminated, for SB3's bootstrapping), ``is_success`` (SB3 logs ``rollout/success_rate``
from it), the true ``stimulus``, ``lost``, and ``episode`` ``{"r", "l", "t"}`` (return,
length in steps, seconds since the adapter was made), as SB3's ``Monitor`` would add.

Seeds: ``VecEnv.seed(s)`` gives SB3's list ``[s, s+1, ...]``: at the next ``reset()``
sub-environment i is the single env seeded with ``s + i``
(:meth:`BraitenbergVectorEnv.reset`).
"""

from __future__ import annotations

import io
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np
import torch
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv

from bvphys.envs.braitenberg import BraitenbergVectorEnv
from bvphys.envs.evaluation import TABLE2_START, success_in_env
from bvphys.errors import BvphysError
from bvphys.model.seeding import seed_of

#: episodes of each validation (Table II start, its own seed)
VALIDATION_EPISODES = 500


class SB3VecEnv(VecEnv):
    """SB3's VecEnv interface over one batched vector environment.

    Args:
        env: a :class:`BraitenbergVectorEnv` in ``same_step`` autoreset mode; or None to
            make one from ``num_envs`` and ``kwargs`` (any :class:`EnvParams` option).
        num_envs: sub-environments when ``env`` is None.
    """

    def __init__(
        self, env: BraitenbergVectorEnv | None = None, num_envs: int = 64, **kwargs: Any
    ) -> None:
        if env is None:
            env = BraitenbergVectorEnv(num_envs, autoreset_mode="same_step", **kwargs)
        elif kwargs:
            raise BvphysError("pass either an environment or its options, not both")
        if env.autoreset_mode != AutoresetMode.SAME_STEP:
            raise BvphysError(
                "SB3VecEnv needs the vector env's autoreset_mode='same_step' (SB3 resets in "
                "the step that ends an episode)"
            )
        self.env = env
        self.render_mode = env.render_mode
        self._actions: NDArray[Any] | None = None
        self._returns = np.zeros(env.num_envs)
        self._lengths = np.zeros(env.num_envs, dtype=np.int64)
        self._t0 = time.perf_counter()
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)

    def reset(self) -> NDArray[np.float32]:
        seeds = self._seeds
        seed = None if all(s is None for s in seeds) else [int(s or 0) for s in seeds]
        options = self._options[0] if self._options and self._options[0] else None
        obs, _ = self.env.reset(seed=seed, options=options)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return obs

    def step_async(self, actions: NDArray[Any]) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[NDArray[np.float32], NDArray[np.float32], Any, list[Any]]:
        if self._actions is None:
            raise BvphysError("step_wait() called before step_async()")
        obs, reward, term, trunc, info = self.env.step(self._actions)
        self._actions = None
        self._returns += reward
        self._lengths += 1
        done = term | trunc
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        idx = np.flatnonzero(done)
        if len(idx):
            final, last = info["final_info"], info["final_obs"]
            now = round(time.perf_counter() - self._t0, 6)
            for i in idx:  # SB3's API is a list of dicts; only ended episodes fill theirs
                infos[i] = {
                    "terminal_observation": last[i],
                    "TimeLimit.truncated": bool(trunc[i] and not term[i]),
                    "is_success": bool(final["is_success"][i]),
                    "stimulus": float(final["stimulus"][i]),
                    "lost": bool(final["lost"][i]),
                    "episode": {"r": float(self._returns[i]), "l": int(self._lengths[i]), "t": now},
                }
            self._returns[idx] = 0.0
            self._lengths[idx] = 0
        return obs, reward.astype(np.float32), done, infos

    def close(self) -> None:
        self.env.close()

    def _indices(self, indices: None | int | Iterable[int]) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices: None | int | Iterable[int] = None) -> list[Any]:
        """A setting (an ``EnvParams`` field) or attribute of the vector env, once per
        index (the batch shares its settings)."""
        n = len(self._indices(indices))
        if hasattr(self.env.params, attr_name):
            return [getattr(self.env.params, attr_name)] * n
        return [getattr(self.env, attr_name)] * n

    def set_attr(
        self, attr_name: str, value: Any, indices: None | int | Iterable[int] = None
    ) -> None:
        """Change a setting of the running simulation for the whole batch
        (:meth:`bvphys.envs.BraitenbergVectorEnv.set_attr`: sigma and the other settable
        ones; anything else, or a subset of the sub-environments, is refused)."""
        if indices is not None and sorted(self._indices(indices)) != list(range(self.num_envs)):
            raise BvphysError(
                "set_attr changes every sub-environment at once (they share their settings)"
            )
        self.env.set_attr(attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: None | int | Iterable[int] = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a method of the vector env once; its result is given for every index."""
        out = getattr(self.env, method_name)(*method_args, **method_kwargs)
        return [out] * len(self._indices(indices))

    def env_is_wrapped(
        self, wrapper_class: type, indices: None | int | Iterable[int] = None
    ) -> list[bool]:
        return [False] * len(self._indices(indices))

    def get_images(self) -> Sequence[NDArray[Any] | None]:
        """The first sub-environment's frame (rgb_array mode), as SB3's render expects."""
        return [self.env.render()]


def ppo_settings() -> dict[str, Any]:
    """PPO hyperparameters that learn here (examples/sb3_ppo.py): 64 environments x 256
    steps a rollout, minibatch 2048, 5 epochs, gamma 0.995, log_std_init -1 (SB3's
    default 0 explores with the whole action range and turns the vehicle at random)."""
    return {
        "n_steps": 256,
        "batch_size": 2048,
        "n_epochs": 5,
        "gamma": 0.995,
        "gae_lambda": 0.95,
        "learning_rate": 3e-4,
        "clip_range": 0.2,
        "policy_kwargs": {"log_std_init": -1.0},
    }


def policy_of(model: Any) -> Callable[[NDArray[np.float32]], NDArray[np.float32]]:
    """An SB3 model's deterministic policy as a function of a batch of observations."""

    def act(obs: NDArray[np.float32]) -> NDArray[np.float32]:
        a, _ = model.predict(obs, deterministic=True)
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    return act


class BudgetAndBest(BaseCallback):
    """Stop training at a wall-clock budget; every ``every`` rollouts (or ``every``
    calls of ``_on_step`` for off-policy learners with ``per_step=True``) validate the
    deterministic policy on :data:`VALIDATION_EPISODES` episodes from the Table II start
    and keep the best parameters (RL is not monotone). The validations count in the
    budget. :meth:`restore_best` loads the kept parameters into the model.

    Args:
        budget_s: wall-clock seconds from the callback's creation.
        every: rollouts (or steps) between validations.
        env_kwargs: the environment's options (``sigma``, ...), as trained.
        seed: the validation episodes' seed (a child of ``[seed, 1]``; episode i of a
            validation is the single env with that seed plus i).
    """

    def __init__(
        self,
        budget_s: float,
        every: int,
        env_kwargs: dict[str, Any],
        seed: int = 0,
        per_step: bool = False,
    ) -> None:
        super().__init__()
        self.budget_s, self.every, self.env_kwargs, self.seed = budget_s, every, env_kwargs, seed
        self.per_step = per_step
        self.t0 = time.perf_counter()
        self.calls = 0
        self.best = -1.0
        self._best_params: bytes | None = None
        #: (timesteps, validation success rate) of every validation
        self.history: list[tuple[int, float]] = []

    def _on_step(self) -> bool:
        if self.per_step:
            self.calls += 1
            if self.calls % self.every == 0:
                self.validate()
        return time.perf_counter() - self.t0 < self.budget_s

    def _on_rollout_end(self) -> None:
        if not self.per_step:
            self.calls += 1
            if self.calls % self.every == 0:
                self.validate()

    def validate(self) -> float:
        """Validate the current policy; keep it if it is the best so far."""
        rate = success_in_env(
            policy_of(self.model),
            VALIDATION_EPISODES,
            seed=seed_of(np.random.SeedSequence([self.seed, 1])),
            start=TABLE2_START,
            **self.env_kwargs,
        ).rate
        self.history.append((int(self.num_timesteps), rate))
        if rate > self.best:
            self.best = rate
            buf = io.BytesIO()
            torch.save(self.model.policy.state_dict(), buf)
            self._best_params = buf.getvalue()
        return rate

    def restore_best(self) -> None:
        """Load the best validated parameters into the model (if any validation ran)."""
        if self._best_params is not None:
            self.model.policy.load_state_dict(torch.load(io.BytesIO(self._best_params)))

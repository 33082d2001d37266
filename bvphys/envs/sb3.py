"""A Stable-Baselines3 ``VecEnv`` over the batched `BraitenbergVectorEnv`.

Needs the ``rl`` extra (``pip install 'bvphys[rl]'``; stable-baselines3 and torch);
importing `bvphys.envs` alone never imports it.

SB3 wants the reset in the step that ends an episode, with the last observation of the
ended episode in ``info["terminal_observation"]``: the adapter runs the vector env in
Gymnasium's ``SAME_STEP`` autoreset mode, which is exactly that, so no sample is a dummy
step. Each ended episode's info also has ``TimeLimit.truncated`` (truncated and not
terminated, for SB3's bootstrapping), ``is_success`` (SB3 logs ``rollout/success_rate``
from it), the true ``stimulus`` and ``lost``; `SB3VecEnv` is SB3's own
``VecMonitor`` over the adapter, which adds ``episode`` ``{"r", "l", "t"}``.

Seeds: ``VecEnv.seed(s)`` gives SB3's list ``[s, s+1, ...]``: at the next ``reset()``
sub-environment i is the single env seeded with ``s + i``
(`BraitenbergVectorEnv.reset`).
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from bvphys.envs.braitenberg import BraitenbergVectorEnv
from bvphys.envs.evaluation import TABLE2_START
from bvphys.errors import BvphysError
from bvphys.model.seeding import seed_of

#: episodes of each validation (Table II start, its own seed)
VALIDATION_EPISODES = 500


class _Adapter(VecEnv):
    """SB3's VecEnv interface over one batched vector environment (the arguments of
    `SB3VecEnv`, which wraps it in SB3's own ``VecMonitor``)."""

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
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)

    def reset(self) -> NDArray[np.float32]:
        seeds = self._seeds
        seed = None if all(s is None for s in seeds) else [int(s or 0) for s in seeds]
        options = self._options[0] if self._options and self._options[0] else None
        obs, _ = self.env.reset(seed=seed, options=options)
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: NDArray[Any]) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[NDArray[np.float32], NDArray[np.float32], Any, list[Any]]:
        if self._actions is None:
            raise BvphysError("step_wait() called before step_async()")
        obs, reward, term, trunc, info = self.env.step(self._actions)
        self._actions = None
        done = term | trunc
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        idx = np.flatnonzero(done)
        if len(idx):
            final, last = info["final_info"], info["final_obs"]
            for i in idx:  # SB3's API is a list of dicts; only ended episodes fill theirs
                infos[i] = {
                    "terminal_observation": last[i],
                    "TimeLimit.truncated": bool(trunc[i] and not term[i]),
                    "is_success": bool(final["is_success"][i]),
                    "stimulus": float(final["stimulus"][i]),
                    "lost": bool(final["lost"][i]),
                }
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
        (`bvphys.envs.BraitenbergVectorEnv.set_attr`: sigma and the other settable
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


class SB3VecEnv(VecMonitor):
    """SB3's VecEnv over one batched `BraitenbergVectorEnv`, already in SB3's own
    ``VecMonitor`` (the episode statistics SB3 computes): ``evaluate_policy`` reads the
    true episode returns without warning, and wrapping it in ``VecMonitor`` again (as
    SB3's examples do) changes nothing and warns nothing. ``env`` is the vector env.

    Args:
        env: a `BraitenbergVectorEnv` in ``same_step`` autoreset mode; or None to
            make one from ``num_envs`` and ``kwargs`` (any `EnvParams` option).
        num_envs: sub-environments when ``env`` is None.
    """

    def __init__(
        self, env: BraitenbergVectorEnv | None = None, num_envs: int = 64, **kwargs: Any
    ) -> None:
        super().__init__(_Adapter(env, num_envs, **kwargs))

    @property
    def env(self) -> BraitenbergVectorEnv:
        """The batched vector environment underneath."""
        adapter: _Adapter = self.venv  # type: ignore[assignment]
        return adapter.env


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


def without_log_folder(model: Any) -> Any:
    """``model`` with a logger of its own that writes no folder: SB3's default logger,
    made at each ``learn``, creates an empty ``SB3-<time>`` folder in the system's temp
    directory (outside any directory the user named) even when it logs nothing.
    Stdout logging where ``model.verbose >= 1``, as SB3's default; returns ``model``."""
    import sys

    from stable_baselines3.common.logger import HumanOutputFormat, Logger

    formats: list[Any] = [HumanOutputFormat(sys.stdout)] if model.verbose >= 1 else []
    model.set_logger(Logger(folder=None, output_formats=formats))
    return model


def policy_of(model: Any) -> Callable[[NDArray[np.float32]], NDArray[np.float32]]:
    """An SB3 model's deterministic policy as a function of a batch of observations."""

    def act(obs: NDArray[np.float32]) -> NDArray[np.float32]:
        a, _ = model.predict(obs, deterministic=True)
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    return act


def recurrent_policy_of(model: Any) -> Any:
    """A recurrent SB3 model's deterministic policy (sb3-contrib's ``RecurrentPPO``: its
    LSTM state carried from step to step) for the environment a caller makes: a function
    of the environment (marked ``needs_env``, as `bvphys.envs.evaluation.success_in_env`
    takes it) that makes the policy of a batch of observations, its memory restarted
    exactly where the environment starts an episode (``env.loop.started``), as SB3's
    ``evaluate_policy`` does with ``episode_start``."""

    def make(env: Any) -> Callable[[NDArray[np.float32]], NDArray[np.float32]]:
        loop = getattr(env, "unwrapped", env).loop
        state: Any = None

        def act(obs: NDArray[np.float32]) -> NDArray[np.float32]:
            nonlocal state
            a, state = model.predict(
                obs, state=state, episode_start=loop.started.copy(), deterministic=True
            )
            return np.clip(a, -1.0, 1.0).astype(np.float32)

        return act

    make.needs_env = True  # type: ignore[attr-defined]
    return make


class TimeLimit(BaseCallback):
    """Stop training once ``budget_s`` seconds of wall clock have passed since the
    callback was made (SB3 has step limits only); with a step count instead
    (``learn(total_timesteps=N)``) a run is reproducible on any machine."""

    def __init__(self, budget_s: float) -> None:
        super().__init__()
        self.budget_s = budget_s
        self.t0 = time.perf_counter()

    def _on_step(self) -> bool:
        return time.perf_counter() - self.t0 < self.budget_s


def table2_eval_callback(
    sigma: float,
    every: int,
    seed: int = 0,
    best_dir: str | None = None,
    episodes: int = VALIDATION_EPISODES,
    **env_kwargs: Any,
) -> EvalCallback:
    """SB3's ``EvalCallback`` on the Table II task: every ``every`` calls of the training
    env's step (vector steps), the deterministic policy runs ``episodes`` episodes from
    the Table II start (``start_pose``) at ``sigma`` in an evaluation env of its own
    seed (a child of ``[seed, 1]``); ``evaluations_successes`` holds each evaluation's
    successes (SB3 reads ``is_success`` from the infos) and the model with the best mean
    reward goes to ``best_dir/best_model.zip`` (RL is not monotone). The reach
    objective's return is ``10 (S_T - S_0) + 10 [success]``, so the best mean reward is
    close to the best success rate. Without ``best_dir`` nothing is saved and
    `success_curve` is empty."""
    eval_env = SB3VecEnv(
        num_envs=min(episodes, 100), sigma=sigma, start_pose=TABLE2_START, **env_kwargs
    )
    eval_env.seed(seed_of(np.random.SeedSequence([seed, 1])))
    return EvalCallback(
        eval_env,
        n_eval_episodes=episodes,
        eval_freq=every,
        deterministic=True,
        best_model_save_path=best_dir,
        log_path=best_dir,  # SB3 keeps the evaluations' successes only with a log path
        verbose=0,
    )


def learn_keeping_best(
    model: Any,
    sigma: float,
    every: int,
    seed: int = 0,
    timesteps: int | None = None,
    budget_s: float | None = None,
    **env_kwargs: Any,
) -> tuple[Any, int, list[tuple[int, float]]]:
    """Train ``model`` (an SB3 algorithm on an `SB3VecEnv`) for ``timesteps``
    env-steps (reproducible) or, without them, for ``budget_s`` seconds of wall clock,
    validating on the Table II task every ``every`` vector steps
    (`table2_eval_callback`, its environment made with ``env_kwargs``: those of the
    training env); returns the kept model (the best validation's, or the last if none
    ran), the env-steps trained and the validation curve."""
    if (timesteps is None) == (budget_s is None):
        raise BvphysError("train for either a number of timesteps or a wall-clock budget")
    without_log_folder(model)
    with tempfile.TemporaryDirectory() as best_dir:
        evals = table2_eval_callback(sigma, every, seed, best_dir, **env_kwargs)
        if timesteps is not None:
            model.learn(total_timesteps=timesteps, callback=evals)
        else:
            limit = TimeLimit(float(budget_s or 0.0))
            model.learn(total_timesteps=10**10, callback=CallbackList([limit, evals]))
        steps = int(model.num_timesteps)
        best = Path(best_dir) / "best_model.zip"
        if best.is_file():  # the kept policy (EvalCallback saved it)
            model = without_log_folder(type(model).load(best, env=model.get_env(), device="cpu"))
    return model, steps, success_curve(evals)


def success_curve(cb: EvalCallback) -> list[tuple[int, float]]:
    """``(timesteps, success rate)`` of every evaluation an ``EvalCallback`` ran."""
    return [
        (int(t), float(np.mean(s)))
        for t, s in zip(cb.evaluations_timesteps, cb.evaluations_successes)
    ]

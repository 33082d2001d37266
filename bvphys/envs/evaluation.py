"""Judge a policy in the environment itself: Table II success from one start.

Any policy (an SB3 model, a hand-written rule) maps a batch of observations
``(n, obs_dim)`` to actions ``(n, act_dim)``; :func:`success_in_env` runs ``n`` episodes
of the batched environment from one start pose to t_f and counts ``info["is_success"]``
(true S >= 3.3 at the end, Table II) with its Wilson 95% interval. Nothing is distilled
into an F: the policy steers with whatever it observes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.analysis.evaluate import TABLE2_START, wilson_interval
from bvphys.envs.braitenberg import BraitenbergVectorEnv
from bvphys.envs.params import DIFF_SCALE
from bvphys.model.params import NoiseParams
from bvphys.model.protocol import Controller
from bvphys.model.seeding import run_seed

__all__ = [
    "TABLE2_START",
    "EnvSuccess",
    "controller_policy",
    "line_policy",
    "readings_of",
    "success_in_env",
]

Policy = Callable[[NDArray[np.float32]], NDArray[Any]]


@dataclass(frozen=True)
class EnvSuccess:
    """Success over ``n`` episodes: the rate, its Wilson 95% interval, the count."""

    rate: float
    ci95: tuple[float, float]
    n: int
    successes: int


def success_in_env(
    policy: Policy,
    n: int = 2000,
    seed: int | np.random.SeedSequence = 0,
    start: tuple[float, float, float] = TABLE2_START,
    **env_kwargs: Any,
) -> EnvSuccess:
    """Run ``n`` episodes from ``start`` (default Table II's) in one batch.

    Args:
        policy: observations ``(n, obs_dim)`` float32 -> actions ``(n, act_dim)``.
        n: episodes (sub-environments), >= 1.
        seed: episode i is the single env seeded with ``seed + i`` (as
            :meth:`BraitenbergVectorEnv.reset` takes an int).
        start: the start pose ``(x, y, theta)``.
        env_kwargs: :class:`EnvParams` options (``sigma``, ``objective``, ...).
    """
    env = BraitenbergVectorEnv(n, **env_kwargs)
    obs, _ = env.reset(seed=run_seed(seed), options={"pose": start})
    done = np.zeros(n, dtype=bool)
    success = np.zeros(n, dtype=bool)
    for _ in range(env.params.max_steps):
        obs, _, term, trunc, info = env.step(policy(obs))
        ended = (term | trunc) & ~done
        success |= ended & info["is_success"]
        done |= ended
        if done.all():
            break
    env.close()
    k = int(success.sum())
    return EnvSuccess(k / n, wilson_interval(k, n), n, k)


def readings_of(obs: NDArray[np.float32], g0: float = 4.0) -> NDArray[np.float64]:
    """The (filtered) readings ``(n, 2)`` back from observations ``[m, d, ...]``:
    ``s_l = g0 m + d / (2 DIFF_SCALE)``, ``s_r = g0 m - d / (2 DIFF_SCALE)``."""
    m = obs[:, 0].astype(np.float64) * g0
    half = obs[:, 1].astype(np.float64) / (2.0 * DIFF_SCALE)
    return np.column_stack([m + half, m - half])


def line_policy(a: float = 1.0, s0: float = 4.0, v_max: float = 4.0) -> Policy:
    """The line ``v_i = a (s0 - s_i)`` as a policy of the ``wheels`` action mode (actions
    ``2 v / v_max - 1``, clipped to ``[-1, 1]``): the naive line for a = 1, s0 = 4."""

    def act(obs: NDArray[np.float32]) -> NDArray[np.float32]:
        v = a * (s0 - readings_of(obs))
        return np.clip(2.0 * v / v_max - 1.0, -1.0, 1.0).astype(np.float32)

    return act


def controller_policy(
    controller: Controller,
    start: tuple[float, float, float] = TABLE2_START,
    sigma: float = 0.0,
    h: float = 0.05,
    v_max: float = 4.0,
    noise: NoiseParams | None = None,
) -> Policy:
    """Any ladder class (an F(s), the steering classes, the Bayesian seeker) as a policy
    of the ``wheels`` action mode on *raw* readings: make the env with ``filter_tau=0``
    (its observations then carry this step's readings) and ``action_mode="wheels"``,
    with the same ``h`` and ``v_max``. The policy keeps the controller's memory between
    calls; it starts at the first call, every episode from ``start`` (as
    :func:`success_in_env` runs them): a filter from that first reading (a raw start:
    the policy never sees a true reading), the seeker from ``start`` (its dead
    reckoning) believing the noise ``sigma``. One call is one ``act``; the commands
    are clipped to ``[0, v_max]`` and sent as ``2 v / v_max - 1``. The seeker runs its
    compiled twin (:mod:`bvphys.kernels.seeker`)."""
    memory: Any = None
    started = False
    form = noise or NoiseParams()
    if controller.kind == "bayes":  # its compiled twin (the same numbers, to 1e-9)
        from bvphys.kernels.seeker import compiled_actor

        controller = compiled_actor(controller)

    def act(obs: NDArray[np.float32]) -> NDArray[np.float32]:
        nonlocal memory, started
        readings = readings_of(obs)
        b = readings.shape[0]
        if not started:
            poses = np.tile(np.asarray(start, dtype=np.float64), (b, 1))

            def draw() -> NDArray[np.float64]:
                return np.zeros((b, 2))  # the settled draw's place: start at the reading

            memory = controller.init_state(readings, np.full(b, sigma), form, h, draw, poses)
            started = True
        commands, memory = controller.act(memory, readings, h)
        wheels = np.clip(commands, 0.0, v_max)
        return (2.0 * wheels / v_max - 1.0).astype(np.float32)

    return act

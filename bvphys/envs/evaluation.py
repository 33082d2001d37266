"""Judge a policy in the environment itself: Table II success from one start.

Any policy (an SB3 model, a hand-written rule) maps a batch of observations
``(n, obs_dim)`` to actions ``(n, act_dim)``; `success_in_env` runs ``n`` episodes
of the batched environment from one start pose to t_f and counts ``info["is_success"]``
(true S >= 3.3 at the end, Table II) with its Wilson 95% interval. Nothing is distilled
into an F: the policy steers with whatever it observes. `controller_policy` is the
adapter that makes any controller of the protocol a policy of the environment's loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.analysis.evaluate import TABLE2_START
from bvphys.analysis.stats import wilson_interval
from bvphys.envs.braitenberg import BraitenbergVectorEnv
from bvphys.envs.params import DIFF_SCALE
from bvphys.errors import BvphysError
from bvphys.model import tree
from bvphys.model.protocol import Controller, checked_wheels, start_state
from bvphys.model.seeding import run_seed

__all__ = [
    "TABLE2_START",
    "EnvSuccess",
    "controller_adapter",
    "controller_policy",
    "line_policy",
    "readings_of",
    "success_in_env",
]

Policy = Callable[[NDArray[np.float32]], NDArray[Any]]
#: A policy that needs its environment (a controller's adapter): ``make(env) -> policy``.
PolicyFactory = Callable[[Any], Policy]


@dataclass(frozen=True)
class EnvSuccess:
    """Success over ``n`` episodes: the rate, its Wilson 95% interval, the count."""

    rate: float
    ci95: tuple[float, float]
    n: int
    successes: int


def success_in_env(
    policy: Policy | PolicyFactory,
    n: int = 2000,
    seed: int | np.random.SeedSequence = 0,
    start: tuple[float, float, float] = TABLE2_START,
    **env_kwargs: Any,
) -> EnvSuccess:
    """Run ``n`` episodes from ``start`` (default Table II's) in one batch.

    Args:
        policy: observations ``(n, obs_dim)`` float32 -> actions ``(n, act_dim)``; or,
            marked ``needs_env``, a function of the environment that makes one (a
            controller's adapter: `controller_adapter`).
        n: episodes (sub-environments), >= 1.
        seed: episode i is the single env seeded with ``seed + i`` (as
            `BraitenbergVectorEnv.reset` takes an int).
        start: the start pose ``(x, y, theta)``.
        env_kwargs: `EnvParams` options (``sigma``, ``objective``, ...).
    """
    env = BraitenbergVectorEnv(n, **env_kwargs)
    act: Any = policy(env) if getattr(policy, "needs_env", False) else policy  # type: ignore[arg-type]
    obs, _ = env.reset(seed=run_seed(seed), options={"pose": start})
    done = np.zeros(n, dtype=bool)
    success = np.zeros(n, dtype=bool)
    for _ in range(env.params.max_steps):
        obs, _, term, trunc, info = env.step(act(obs))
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


def controller_adapter(controller: Controller) -> PolicyFactory:
    """`controller_policy` of ``controller`` for the environment a caller makes
    (`success_in_env` makes its own): ``adapter(env) -> policy``."""

    def make(env: Any) -> Policy:
        return controller_policy(controller, env)

    make.needs_env = True  # type: ignore[attr-defined]
    return make


def line_policy(a: float = 1.0, s0: float = 4.0, v_max: float = 4.0) -> Policy:
    """The line ``v_i = a (s0 - s_i)`` as a policy of the ``wheels`` action mode (actions
    ``2 v / v_max - 1``, clipped to ``[-1, 1]``): the naive line for a = 1, s0 = 4."""

    def act(obs: NDArray[np.float32]) -> NDArray[np.float32]:
        v = a * (s0 - readings_of(obs))
        return np.clip(2.0 * v / v_max - 1.0, -1.0, 1.0).astype(np.float32)

    return act


def controller_policy(controller: Controller, env: Any) -> Policy:
    """Any controller of the protocol (`bvphys.model.protocol`: an F(s), the
    steering classes, the Bayesian seeker, a class of one's own) as a policy of ``env``
    (a `BraitenbergEnv` or `BraitenbergVectorEnv` made with
    ``action_mode="speeds"``): at each call it reads the environment's loop
    (``env.loop``: the float64 readings its sensors gave, which lanes start an episode),
    starts the controller where an episode starts (``init_start`` with what the vehicle
    knows there, the settling draw as ``simulate`` makes it, else ``init``), acts, clips
    the commands to ``[0, v_max]`` as the body does, and returns them as the actions.
    The observations are not used: the controller sees what it would see in
    ``simulate``, so an episode equals ``simulate``'s trajectory from the same seed and
    start, bit for bit, where the simulated world's body clips to the same ``v_max`` and
    ``simulate`` runs its numpy loop on the environment's ``engine``. Under ``engine =
    "auto"`` the seeker runs its compiled actor (`bvphys.kernels.twins`)."""
    from bvphys.kernels.twins import actor_twin

    unwrapped = getattr(env, "unwrapped", env)
    if unwrapped.params.action_mode != "speeds":
        raise BvphysError(
            "a controller drives the environment through its wheel speeds: make it with "
            "action_mode='speeds'"
        )
    loop = unwrapped.loop
    v_max = unwrapped.params.v_max
    numpy = unwrapped.params.engine == "numpy"
    actor = controller if numpy else actor_twin(controller) or controller
    state: Any = None
    single = not hasattr(unwrapped, "num_envs")

    def act(obs: NDArray[np.float32]) -> NDArray[np.float64]:
        nonlocal state
        lanes = np.flatnonzero(loop.started)
        if len(lanes):
            first = start_state(actor, loop.start_of(lanes))
            if state is None or len(lanes) == loop.n:
                state = first
            else:
                state = tree.put(state, lanes, first)
        commands, state = actor.act(state, loop.raw, loop.p.h)
        wheels = np.clip(checked_wheels(commands, loop.n, controller), 0.0, v_max)
        return wheels[0] if single else wheels

    return act

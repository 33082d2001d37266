"""``swarm_v0``: N Braitenberg vehicles in one physics world, as a PettingZoo environment.

PettingZoo's module shape: ``parallel_env(**settings)`` (the Parallel API), ``env()``
and ``raw_env()`` (the same through PettingZoo's AEC wrapper), and, beyond it,
``vector_env(num_worlds, **settings)`` for M worlds stepped together. The manual is
`bvphys.envs.swarm`; the settings are `bvphys.envs.swarm_core.SwarmParams`.

    from bvphys.envs import swarm_v0

    env = swarm_v0.parallel_env(n_vehicles=20)
    obs, infos = env.reset(seed=0)
    while env.agents:
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rewards, terminations, truncations, infos = env.step(actions)
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.conversions import parallel_to_aec

from bvphys.envs.swarm import SwarmParallelEnv, SwarmVectorEnv


def parallel_env(render_mode: str | None = None, **settings: Any) -> SwarmParallelEnv:
    """The Parallel API environment (`bvphys.envs.swarm.SwarmParallelEnv`)."""
    return SwarmParallelEnv(render_mode=render_mode, **settings)


def raw_env(render_mode: str | None = None, **settings: Any) -> Any:
    """The AEC form: ``parallel_env`` through PettingZoo's ``parallel_to_aec``."""
    return parallel_to_aec(parallel_env(render_mode=render_mode, **settings))


env = raw_env


def vector_env(num_worlds: int, **settings: Any) -> SwarmVectorEnv:
    """M worlds stepped together (`bvphys.envs.swarm.SwarmVectorEnv`)."""
    return SwarmVectorEnv(num_worlds, **settings)


__all__ = ["env", "parallel_env", "raw_env", "vector_env"]

"""The swarm as a PettingZoo environment: N vehicles in one physics world.

``bvphys.envs.swarm_v0.parallel_env(**settings)`` gives a `SwarmParallelEnv`
(PettingZoo's Parallel API), ``env()`` the same through PettingZoo's AEC wrapper,
``vector_env(num_worlds, ...)`` a `SwarmVectorEnv` of M worlds stepped together.

**Agents.** ``possible_agents`` is ``vehicle_0 .. vehicle_{N-1}``, fixed; ``agents``
holds those still in the episode and shrinks as vehicles end (a vehicle that loses the
fixed light, with ``terminate_lost``, stops where it is and stays a body among the
others; all are truncated at t_f).

**Spaces** (the same for every agent, float64 so that a controller plugs in exactly):

- observation ``Box(-100, 100, (2,))``: the noisy readings (left, right) the next
  action answers, eqs. (1)-(2), of the fixed light plus the other vehicles' light;
- action ``Box(0, v_max, (2,))``: the wheel speeds (left, right), speed units;
- ``state()``: ``(4 N,)`` every vehicle's ``x, y, theta`` and whether it is still in the
  episode (``state_space``).

**Reward** (per agent and step): ``10`` times the rise of the noise-free field it senses
(the mean of its two readings), plus ``10`` at t_f where the fixed light's S at its
centre is ``>= 3.3`` (Table II's success). ``infos[agent]``: ``pose`` its ``(x, y,
theta)``, ``stimulus`` the fixed light's S there, ``lost``, ``contacts`` (control steps it
touched another vehicle or an obstacle).

**Seeding.** ``reset(seed=s)`` keys every vehicle's own counter-based noise stream
(`bvphys.envs.swarm_core`): the first episode driven by a controller's wheels is
``bvphys.simulate``'s physics run of the same world from seed s and the same starts, bit
for bit. The chassis radius is ``env.radius`` (length units).
"""

from __future__ import annotations

import functools
from collections import deque
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import ParallelEnv

from bvphys.envs.params import OBS_LIMIT
from bvphys.envs.swarm_core import SwarmParams, SwarmWorlds
from bvphys.errors import BvphysError

FloatArray = NDArray[np.float64]

NAME = "swarm_v0"
RENDER_MODES = ["rgb_array", "human"]
#: poses kept for the rendered trails
TRAIL = 100


def _spaces(p: SwarmParams) -> tuple[spaces.Box, spaces.Box]:
    obs = spaces.Box(-OBS_LIMIT, OBS_LIMIT, shape=(2,), dtype=np.float64)
    act = spaces.Box(0.0, p.v_max, shape=(2,), dtype=np.float64)
    return obs, act


class SwarmParallelEnv(ParallelEnv):
    """N Braitenberg vehicles in one pymunk world (module docstring).

    Args:
        render_mode: ``rgb_array`` (frames from ``render()``), ``human`` (a window) or
            None.
        **settings: the fields of `bvphys.envs.swarm_core.SwarmParams`
            (``n_vehicles``, ``sigma``, ``light``, ``fixed_light``, ``start``, ...).
    """

    metadata = {"name": NAME, "render_modes": RENDER_MODES, "render_fps": 30}

    def __init__(self, render_mode: str | None = None, **settings: Any) -> None:
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise BvphysError(f"render_mode must be one of {RENDER_MODES} or None")
        self.params = SwarmParams(**settings)
        self.render_mode = render_mode
        self._core = SwarmWorlds(self.params, 1)
        self.possible_agents = [f"vehicle_{i}" for i in range(self.params.n_vehicles)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._obs_space, self._act_space = _spaces(self.params)
        n = self.params.n_vehicles
        self.state_space = spaces.Box(-np.inf, np.inf, shape=(4 * n,), dtype=np.float64)
        #: the chassis disc radius (length units)
        self.radius = self.params.world.physics.radius
        self._trail: deque[FloatArray] = deque(maxlen=TRAIL)
        self._renderer: Any = None

    @functools.cache  # noqa: B019 - one space object per agent, as asked
    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Box:
        return self._act_space

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, FloatArray], dict[str, dict[str, Any]]]:
        if seed is not None or self._core.episode < 0:
            self._core.seed([seed])
        self._core.reset()
        self.agents = self.possible_agents[:]
        self._trail.clear()
        self._trail.append(self._core.poses[:, :2].copy())
        return self._obs(self.agents), self._infos(self.agents)

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, FloatArray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict[str, Any]],
    ]:
        if not self.agents:
            raise BvphysError("the episode is over: call reset()")
        unknown = set(actions) - set(self.possible_agents)
        missing = set(self.agents) - set(actions)
        if unknown or missing:
            raise BvphysError(
                f"actions must name every live agent; unknown {sorted(unknown)}, "
                f"missing {sorted(missing)}"
            )
        core = self._core
        wheels = np.zeros((core.b, 2))
        for a in self.agents:  # the dict of actions, not the physics
            act = np.asarray(actions[a], dtype=np.float64)
            if act.shape != (2,) or not np.all(np.isfinite(act)):
                raise BvphysError(f"the action of {a} must be two finite wheel speeds")
            wheels[self._index[a]] = act
        live = self.agents
        reward, term, trunc = core.step(wheels)
        self._trail.append(core.poses[:, :2].copy())
        rows = [self._index[a] for a in live]
        obs = self._obs(live)
        rewards = {a: float(reward[i]) for a, i in zip(live, rows)}
        terminations = {a: bool(term[i]) for a, i in zip(live, rows)}
        truncations = {a: bool(trunc[i]) for a, i in zip(live, rows)}
        infos = self._infos(live)
        self.agents = [a for a in live if core.alive[self._index[a]]]
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terminations, truncations, infos

    def _obs(self, agents: list[str]) -> dict[str, FloatArray]:
        o = self._core.observations()
        return {a: o[self._index[a]].copy() for a in agents}

    def _infos(self, agents: list[str]) -> dict[str, dict[str, Any]]:
        c = self._core
        s, k = c.fixed_stimulus(), c.contacts()
        out = {}
        for a in agents:
            i = self._index[a]
            out[a] = {
                "pose": tuple(float(v) for v in c.poses[i]),
                "stimulus": float(s[i]),
                "lost": bool(c.lost[i]),
                "contacts": int(k[i]),
            }
        return out

    def state(self) -> FloatArray:
        """``(4 N,)`` float64: every vehicle's x, y, theta and 1.0 while in the episode."""
        out: FloatArray = self._core.global_state()[0]
        return out

    def render(self) -> NDArray[np.uint8] | None:
        """The world now with each vehicle's trail (`bvphys.viz.render`); a frame
        ``(H, W, 3)`` in ``rgb_array`` mode. Vehicles in contact are ringed."""
        if self.render_mode is None:
            return None
        if self._renderer is None:
            from bvphys.viz.render import Renderer  # pygame only when asked for

            self._renderer = Renderer(self._core.world, render_mode=self.render_mode)
        trails = np.stack(self._trail) if len(self._trail) > 1 else None
        c = self._core
        self._renderer.draw(c.poses, None, trails, c.steps * self.params.h, self.params.sigma)
        return self._renderer.rgb_array() if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class SwarmVectorEnv:
    """M swarm worlds stepped together (VMAS-style), arrays ``(M, N, ...)``.

    World m after ``reset(seed=s)`` is a `SwarmParallelEnv` reset with seed ``s + m``
    (or ``seed[m]`` for a list), episode for episode: the same observations, rewards,
    ends and poses for the same actions. Every world is truncated at t_f together; a
    vehicle that ended earlier stands still, its reward 0, until the next ``reset``.

    Args:
        num_worlds: M.
        **settings: the fields of `bvphys.envs.swarm_core.SwarmParams`.
    """

    def __init__(self, num_worlds: int, **settings: Any) -> None:
        if not (isinstance(num_worlds, int) and num_worlds >= 1):
            raise BvphysError(f"num_worlds must be an integer >= 1, got {num_worlds!r}")
        self.params = SwarmParams(**settings)
        self.num_worlds = num_worlds
        self.n_vehicles = self.params.n_vehicles
        self._core = SwarmWorlds(self.params, num_worlds)
        one_obs, one_act = _spaces(self.params)
        shape = (num_worlds, self.n_vehicles, 2)
        self.single_observation_space, self.single_action_space = one_obs, one_act
        self.observation_space = spaces.Box(-OBS_LIMIT, OBS_LIMIT, shape, np.float64)
        self.action_space = spaces.Box(0.0, self.params.v_max, shape, np.float64)
        self.radius = self.params.world.physics.radius
        #: no window: the batched form does not render (a `SwarmParallelEnv` does)
        self.render_mode: str | None = None

    def _shape(self, a: NDArray[Any]) -> NDArray[Any]:
        return a.reshape(self.num_worlds, self.n_vehicles, *a.shape[1:])

    def reset(
        self, seed: int | list[int] | None = None
    ) -> tuple[FloatArray, dict[str, FloatArray]]:
        """Start every world; ``seed`` an int (world m gets ``seed + m``), a list of M
        ints, or None (fresh entropy on the first call, else the counters go on)."""
        if isinstance(seed, list):
            if len(seed) != self.num_worlds:
                raise BvphysError(f"give {self.num_worlds} seeds, got {len(seed)}")
            self._core.seed(list(seed))
        elif seed is not None:
            self._core.seed([seed + m for m in range(self.num_worlds)])
        elif self._core.episode < 0:
            self._core.seed([None] * self.num_worlds)
        self._core.reset()
        return self._shape(self._core.observations()), self._infos()

    def step(
        self, actions: FloatArray
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """Actions ``(M, N, 2)`` wheel speeds -> observations ``(M, N, 2)``, rewards,
        terminations, truncations ``(M, N)``, infos (arrays ``(M, N, ...)``)."""
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != self.action_space.shape or not np.all(np.isfinite(a)):
            raise BvphysError(f"actions must be finite, shape {self.action_space.shape}")
        if not self._core.alive.any():
            raise BvphysError("every episode is over: call reset()")
        reward, term, trunc = self._core.step(a.reshape(-1, 2))
        obs = self._shape(self._core.observations())
        return obs, self._shape(reward), self._shape(term), self._shape(trunc), self._infos()

    def _infos(self) -> dict[str, Any]:
        c = self._core
        return {
            "pose": self._shape(c.poses.copy()),
            "stimulus": self._shape(c.fixed_stimulus()),
            "lost": self._shape(c.lost.copy()),
            "alive": self._shape(c.alive.copy()),
            "contacts": self._shape(c.contacts()),
        }

    def state(self) -> FloatArray:
        """``(M, 4 N)``: each world's `SwarmParallelEnv.state`."""
        return self._core.global_state()

    def close(self) -> None:
        """Nothing to release (no window)."""

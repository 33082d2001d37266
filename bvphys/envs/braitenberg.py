"""Gymnasium environments: :class:`BraitenbergEnv` and the batched
:class:`BraitenbergVectorEnv`, registered as ``bvphys/Braitenberg3a-v0``.

=================  ==============================================================
observation        the two noisy readings ``(s_l, s_r)`` (eqs. 1-2), float64; with
                   ``include_pose=True`` also the true pose ``(x, y, theta)``
action             ``action_mode="wheels"``: wheel speeds ``(v_l, v_r)`` in
                   ``[0, v_max]^2``; ``action_mode="rbf"``: the N weights of an RBF
                   (eq. 6) in ``[-w_max, w_max]^N``, applied to the readings, so a
                   policy that learns a constant action learns F itself
reward             eq. (11): ``(s_l + s_r) h`` of the observed readings, while the
                   vehicle moves forward (``v_l + v_r > 0``)
terminated         the heading is more than 90 degrees off the source (MODEL.md)
truncated          after ``t_f / h`` steps (registered as ``max_episode_steps = 160``
                   for the default 8 s; pass another to ``gym.make`` with another t_f)
info               ``pose``, ``stimulus`` (true S), ``lost``; at an episode's end
                   also ``is_success`` (true S >= 3.3, Table II); the vector env
                   gives arrays and the ``_is_success`` mask
reset              start pose uniform in ``centre + [-3, 3]^2``, heading within +-90
                   degrees of the source (Section II-A), or ``options={"pose": (x, y, th)}``
=================  ==============================================================

The observation at step k is the reading at pose k with the k-th draw of noise; the
action moves the vehicle one step ``h`` (kinematic Euler step, or the pymunk vehicle
with ``backend="physics"``). The same seed gives the same episode; with the naive line
as the policy the return equals the trainer's episode return (same start and noise).

The vector environment steps all sub-environments as one batch (no Python loop over
them) and autoresets in Gymnasium 1.x's ``NEXT_STEP`` mode: the step after an episode
ends resets that sub-environment (its action is ignored, reward 0). A list of seeds
seeds the batch as a whole (``SeedSequence(seeds)``: every entry counts, the same list
gives the same episodes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.controllers import RBFBatch, RBFController
from bvphys.model.drive import unicycle_step
from bvphys.model.params import SUCCESS_THRESHOLD, steps_for
from bvphys.model.sensors import noisy_readings
from bvphys.model.world import World
from bvphys.sim.backends import UNBOUNDED_HORIZON
from bvphys.sim.episodes import heading_ok, start_poses, step_reward

FloatArray = NDArray[np.float64]
ENV_ID = "bvphys/Braitenberg3a-v0"


@dataclass(frozen=True)
class EnvParams:
    """Settings of the environments (defaults: the paper's training episodes)."""

    sigma: float = 0.08
    h: float = 0.05
    t_f: float = 8.0
    v_max: float = 4.0
    w_max: float = 10.0
    action_mode: str = "wheels"
    include_pose: bool = False
    backend: str = "kinematic"
    start_half_width: float = 3.0
    heading_spread: float = math.pi / 2
    world: World = field(default_factory=World)

    def __post_init__(self) -> None:
        if self.action_mode not in ("wheels", "rbf"):
            raise BvphysError(f"action_mode must be wheels or rbf, got {self.action_mode!r}")
        if self.backend not in ("kinematic", "physics"):
            raise BvphysError(
                "the environments run the kinematic or physics backend (the sde "
                "model has no wheel commands)"
            )
        if self.sigma < 0 or not self.h > 0 or not self.t_f > 0:
            raise BvphysError("sigma must be >= 0 and h, t_f > 0")

    @property
    def max_steps(self) -> int:
        """Steps per episode, ``round(t_f / h)``."""
        return steps_for(self.t_f, self.h)


class _Batch:
    """n vehicles stepped together: the shared core of both environments."""

    def __init__(self, n: int, p: EnvParams, limit: int | None = None) -> None:
        self.n, self.p = n, p
        #: steps per episode: ``t_f / h``, or the time limit ``gym.make_vec`` hands over
        self.limit = limit or p.max_steps
        self.rbf = RBFController.fit_line()
        self.poses = np.zeros((n, 3))
        self.steps = np.zeros(n, dtype=np.int64)
        self.readings = np.zeros((n, 2))
        self.lost = np.zeros(n, dtype=bool)
        self.physics: Any = None

    def observation_space(self) -> spaces.Box:
        k = 5 if self.p.include_pose else 2
        return spaces.Box(-np.inf, np.inf, shape=(k,), dtype=np.float64)

    def action_space(self) -> spaces.Box:
        if self.p.action_mode == "wheels":
            return spaces.Box(0.0, self.p.v_max, shape=(2,), dtype=np.float64)
        n = self.rbf.n
        return spaces.Box(-self.p.w_max, self.p.w_max, shape=(n,), dtype=np.float64)

    def starts(self, rng: np.random.Generator, k: int) -> FloatArray:
        return start_poses(
            rng,
            k,
            self.p.world,
            half_width=self.p.start_half_width,
            heading_spread=self.p.heading_spread,
        )

    def reset(self, idx: NDArray[np.intp], poses: FloatArray, rng: np.random.Generator) -> None:
        self.poses[idx] = poses
        self.steps[idx] = 0
        self.lost[idx] = False
        if self.p.backend == "physics":
            if self.physics is None:
                from bvphys.sim.physics import PhysicsBatch

                self.physics = PhysicsBatch(
                    self.p.world,
                    self.rbf,
                    np.full(self.n, self.p.sigma),
                    self.p.h,
                    self.poses,
                    horizon=UNBOUNDED_HORIZON,
                )
            self.physics.place(idx, poses)
        eps = rng.standard_normal((len(idx), 2))
        self.readings[idx] = noisy_readings(
            self.p.world.stimulus,
            self.p.world.vehicle,
            self.p.world.noise,
            self.p.sigma,
            poses,
            eps,
            self.p.h,
        )

    def obs(self) -> FloatArray:
        if self.p.include_pose:
            return np.concatenate([self.readings, self.poses], axis=1)
        return self.readings.copy()

    def wheels(self, actions: FloatArray) -> FloatArray:
        if self.p.action_mode == "wheels":
            return actions
        ctrl = RBFBatch.stack(self.rbf, actions)
        return ctrl.speed(self.readings)

    def step(
        self, actions: FloatArray, rng: np.random.Generator
    ) -> tuple[FloatArray, NDArray[np.bool_], NDArray[np.bool_]]:
        """Advance all vehicles; returns reward, terminated, truncated ``(n,)``."""
        wheels = self.wheels(actions)
        reward = step_reward(self.readings, wheels, self.p.h)
        if self.physics is not None:
            self.poses = self.physics.drive(wheels)
        else:
            self.poses = unicycle_step(self.poses, wheels, self.p.world.vehicle.wheelbase, self.p.h)
        self.steps += 1
        eps = rng.standard_normal((self.n, 2))
        self.readings = noisy_readings(
            self.p.world.stimulus,
            self.p.world.vehicle,
            self.p.world.noise,
            self.p.sigma,
            self.poses,
            eps,
            self.p.h,
        )
        terminated = ~heading_ok(self.p.world.stimulus, self.poses)
        self.lost |= terminated
        truncated = (self.steps >= self.limit) & ~terminated
        return reward, terminated, truncated

    def info(self, done: NDArray[np.bool_] | None = None) -> dict[str, Any]:
        """Per vehicle: the pose, the true stimulus, the lost flag; where ``done``,
        ``is_success`` (the true stimulus >= the success threshold, Table II)."""
        s = self.p.world.stimulus.value(self.poses[:, 0], self.poses[:, 1])
        out: dict[str, Any] = {"pose": self.poses.copy(), "stimulus": s, "lost": self.lost.copy()}
        if done is not None:
            out["is_success"] = (s >= SUCCESS_THRESHOLD) & done
            out["_is_success"] = done.copy()
        return out


def _check_action(space: Any, action: Any, shape: Any) -> FloatArray:
    """The action as float64 ``shape``; raises ValueError if its shape is wrong or any
    entry is outside ``space`` (no silent clipping)."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"action has shape {a.shape}, expected {shape}")
    lo, hi = np.broadcast_to(space.low, shape), np.broadcast_to(space.high, shape)
    if not np.all(np.isfinite(a)) or np.any(a < lo) or np.any(a > hi):
        raise ValueError(f"action {a.tolist()} is outside the action space {space}")
    return a


class BraitenbergEnv(gym.Env[FloatArray, FloatArray]):
    """One stochastic Braitenberg vehicle 3a (see the module docstring for the tables)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self.params = EnvParams(**kwargs)
        self._b = _Batch(1, self.params)
        self.observation_space = self._b.observation_space()  # type: ignore[assignment]
        self.action_space = self._b.action_space()  # type: ignore[assignment]
        if render_mode not in (None, "rgb_array"):
            raise BvphysError(f"render_mode must be None or rgb_array, got {render_mode!r}")
        self.render_mode = render_mode
        self._renderer: Any = None
        self._trail: list[FloatArray] = []

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        super().reset(seed=seed)
        if options and "pose" in options:
            pose = np.asarray(options["pose"], dtype=float).reshape(1, 3)
        else:
            pose = self._b.starts(self.np_random, 1)
        self._b.reset(np.array([0]), pose, self.np_random)
        self._trail = [self._b.poses[0, :2].copy()]
        return self._b.obs()[0], self._info(None)

    def _info(self, done: bool | None) -> dict[str, Any]:
        info = self._b.info(None if done is None else np.array([done]))
        out = {"pose": info["pose"][0], "stimulus": float(info["stimulus"][0])}
        out["lost"] = bool(info["lost"][0])
        if done:
            out["is_success"] = bool(info["is_success"][0])
        return out

    def step(self, action: Any) -> tuple[FloatArray, float, bool, bool, dict[str, Any]]:
        a = _check_action(self.action_space, action, self.action_space.shape)
        r, term, trunc = self._b.step(a[None, :], self.np_random)
        self._trail.append(self._b.poses[0, :2].copy())
        done = bool(term[0] or trunc[0])
        return self._b.obs()[0], float(r[0]), bool(term[0]), bool(trunc[0]), self._info(done)

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode != "rgb_array":
            return None
        from bvphys.viz.render import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.params.world, (400, 400))
        self._renderer.draw(
            self._b.poses,
            None,
            np.array(self._trail)[-200:, None, :],
            float(self._b.steps[0]) * self.params.h,
            self.params.sigma,
        )
        return self._renderer.rgb_array()


class BraitenbergVectorEnv(VectorEnv[FloatArray, FloatArray, Any]):
    """``num_envs`` vehicles stepped as one batch; autoreset ``NEXT_STEP``."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self, num_envs: int = 16, max_episode_steps: int | None = None, **kwargs: Any
    ) -> None:
        if num_envs < 1:
            raise BvphysError(f"num_envs must be >= 1, got {num_envs}")
        if max_episode_steps is not None and max_episode_steps < 1:
            raise BvphysError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
        self.params = EnvParams(**kwargs)
        self.num_envs = num_envs
        self._b = _Batch(num_envs, self.params, max_episode_steps)
        self.single_observation_space = self._b.observation_space()
        self.single_action_space = self._b.action_space()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._autoreset = np.zeros(num_envs, dtype=bool)

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        if seed is not None:
            # a list of seeds seeds the batch as a whole: every entry counts, and the same
            # list gives the same episodes (one stream keeps the batch vectorised)
            entropy = list(seed) if isinstance(seed, list) else seed
            self._np_random = np.random.Generator(np.random.PCG64(np.random.SeedSequence(entropy)))
        idx = np.arange(self.num_envs)
        if options and "pose" in options:
            poses = np.broadcast_to(np.asarray(options["pose"], float), (self.num_envs, 3))
        else:
            poses = self._b.starts(self.np_random, self.num_envs)
        self._b.reset(idx, np.array(poses), self.np_random)
        self._autoreset[:] = False
        return self._b.obs(), self._b.info()

    def step(
        self, actions: Any
    ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        a = _check_action(self.single_action_space, actions, self.action_space.shape)
        done_before = self._autoreset.copy()
        reward, term, trunc = self._b.step(a, self.np_random)
        if np.any(done_before):
            idx = np.flatnonzero(done_before)
            self._b.reset(idx, self._b.starts(self.np_random, len(idx)), self.np_random)
            reward[idx] = 0.0
            term[idx] = False
            trunc[idx] = False
        self._autoreset = term | trunc
        info = self._b.info(self._autoreset)
        if np.any(done_before):  # their step was the reset: nothing ended there
            info["is_success"][idx] = False
            info["_is_success"][idx] = False
        return self._b.obs(), reward, term, trunc, info


def register() -> None:
    """Register ``bvphys/Braitenberg3a-v0`` (single and vector entry points)."""
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="bvphys.envs:BraitenbergEnv",
        vector_entry_point="bvphys.envs:BraitenbergVectorEnv",
        # the default episode, t_f / h = 8 / 0.05; pass max_episode_steps to gym.make
        # with another t_f or h
        max_episode_steps=EnvParams().max_steps,
    )

"""The batched core of both environments: n vehicles, their readings, filter, reward.

No Python loop over vehicles: every method works on ``(n, ...)`` arrays. The two
Gymnasium classes in :mod:`bvphys.envs.braitenberg` are thin shells around it.

The agent acts between sensing and moving, so the environment orders the pieces of the
simulators' step itself, and calls each of them rather than a copy: the readings
(:func:`bvphys.model.sensors.add_noise` at :func:`~bvphys.model.sensors.true_readings`),
the filter (:func:`bvphys.model.filters.filter_update`), the vehicle update
(:func:`bvphys.model.drive.unicycle_step`, or the physics backend's
:meth:`~bvphys.sim.physics.PhysicsBatch.drive`), the loss criterion and eq. (11)'s reward
(:mod:`bvphys.sim.episodes`). The action gives the wheels directly (``wheels`` and
``unicycle`` modes: not clipped at 0, so a unicycle command may turn a wheel backwards)
or through the RBF of eq. (6) (``rbf`` mode).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from bvphys.envs.params import DIFF_SCALE, OBS_LIMIT, REACH_BONUS, REACH_SCALE, RING, EnvParams
from bvphys.model.controllers import RBFBatch, RBFController
from bvphys.model.drive import unicycle_step
from bvphys.model.filters import filter_update, settled_memory
from bvphys.model.params import SUCCESS_THRESHOLD
from bvphys.model.philox import Streams
from bvphys.model.sensors import add_noise, true_readings
from bvphys.sim.backends import UNBOUNDED_HORIZON
from bvphys.sim.episodes import heading_ok, step_reward

#: The purposes of a vehicle's streams: the readings' noise, the start poses, the
#: settled filter's start (separate counters: one never shifts another).
NOISE, START, SETTLE = 0, 1, 2
PURPOSES = 3

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class Batch:
    """n vehicles stepped together.

    State (batch-first): ``poses (n, 3)``, ``raw (n, 2)`` the noisy readings at the
    current pose, ``filtered (n, 2)`` what the observation and the rbf mode see (the
    raw readings without a filter), ``steps (n,)``, ``lost (n,)`` (heading ever more
    than 90 degrees off).
    """

    def __init__(self, n: int, p: EnvParams, limit: int | None = None) -> None:
        self.n, self.p = n, p
        #: steps per episode: ``t_f / h``, or the time limit ``gym.make_vec`` hands over
        self.limit = limit or p.max_steps
        self.filter = p.sensor_filter
        self.rbf = RBFController.fit_line()
        self.poses = np.zeros((n, 3))
        self.steps = np.zeros(n, dtype=np.int64)
        self.raw = np.zeros((n, 2))
        self.filtered = np.zeros((n, 2))
        self.value = np.zeros(n)  # true S at the pose
        self.lost = np.zeros(n, dtype=bool)
        self.physics: Any = None
        #: each vehicle's counter-based streams (:meth:`seed` keys them)
        self.streams: Streams | None = None
        world = p.world
        self._g0 = world.stimulus.peak
        self._cx, self._cy = world.centre
        self._obs_dim = 2 + int(p.time_left) + 3 * int(p.include_pose)

    # ---------------------------------------------------------------- spaces
    def observation_space(self) -> spaces.Box:
        """float32, finite bounds: ``[m, d, (time left), (x, y, theta / pi))]``."""
        low = np.full(self._obs_dim, -OBS_LIMIT, dtype=np.float32)
        high = np.full(self._obs_dim, OBS_LIMIT, dtype=np.float32)
        if self.p.time_left:
            low[2], high[2] = 0.0, 1.0
        if self.p.include_pose:
            low[-1], high[-1] = -1.0, 1.0
        return spaces.Box(low, high, dtype=np.float32)

    def action_space(self) -> spaces.Box:
        """float32 ``[-1, 1]^2`` (wheels, unicycle) or ``[-1, 1]^N`` (rbf)."""
        k = self.rbf.n if self.p.action_mode == "rbf" else 2
        return spaces.Box(-1.0, 1.0, shape=(k,), dtype=np.float32)

    # ---------------------------------------------------------------- randomness
    def seed(self, lanes: NDArray[np.intp], seeds: list[int]) -> None:
        """Key the vehicles ``lanes`` with ``seeds`` (one int >= 0 each): each vehicle's
        numbers are its own counter-based stream (:mod:`bvphys.model.philox`), so a
        vehicle of a batch draws exactly what a batch of one with its seed draws."""
        if self.streams is None:
            from bvphys.kernels.noise import philox_words  # the compiled twin, same bits

            keys = np.zeros((self.n, 2), dtype=np.uint32)
            self.streams = Streams(keys, PURPOSES, philox_words)
        self.streams.rekey(lanes, seeds)

    def _streams(self) -> Streams:
        if self.streams is None:
            raise ValueError("the environment's vehicles have no seeds yet")
        return self.streams

    # ---------------------------------------------------------------- episodes
    def starts(self, lanes: NDArray[np.intp]) -> FloatArray:
        """``(k, 3)`` start poses of the vehicles ``lanes`` from their own start streams:
        uniform in the square ``centre + [-w, w]^2`` or, for ``ring``, uniform in area on
        the ring ``RING`` around the centre; headings uniform in ``theta_t +- spread``."""
        p = self.p
        if p.start_pose is not None:
            return np.tile(np.asarray(p.start_pose), (len(lanes), 1))
        u = self._streams().uniforms(START, lanes, 2)  # (k, 4) in (0, 1]
        cx, cy = p.world.centre
        if p.start_kind == "ring":
            r0, r1 = RING
            r = np.sqrt(r0**2 + (r1**2 - r0**2) * u[:, 0])
            phi = np.pi * (2.0 * u[:, 1] - 1.0)
            dx, dy = r * np.cos(phi), r * np.sin(phi)
        else:
            w = p.start_half_width
            dx, dy = w * (2.0 * u[:, 0] - 1.0), w * (2.0 * u[:, 1] - 1.0)
        theta_t = np.arctan2(-dy, -dx)
        theta = theta_t + p.heading_spread * (2.0 * u[:, 2] - 1.0)
        return np.column_stack([cx + dx, cy + dy, theta])

    def _sense(self, poses: FloatArray, eps: FloatArray) -> tuple[FloatArray, FloatArray]:
        w = self.p.world
        s_true = true_readings(w.stimulus, poses, w.vehicle.delta)
        return s_true, add_noise(s_true, self.p.sigma, w.noise, eps, self.p.h)

    def reset(self, idx: NDArray[np.intp], poses: FloatArray) -> None:
        """Start the vehicles ``idx`` at ``poses (len(idx), 3)``. Draws, from each
        vehicle's own streams: the readings' normals ``(2,)`` (noise), and for a settled
        filter its start's ``(2,)`` (settling)."""
        self.poses[idx] = poses
        self.steps[idx] = 0
        self.lost[idx] = False
        if self.p.backend == "physics":
            if self.physics is None:
                from bvphys.sim.physics import PhysicsBatch

                sig = np.full(self.n, self.p.sigma)
                self.physics = PhysicsBatch(
                    self.p.world, self.rbf, sig, self.p.h, self.poses, horizon=UNBOUNDED_HORIZON
                )
            self.physics.place(idx, poses)
        s_true, raw = self._sense(poses, self._streams().normals(NOISE, idx))
        self.raw[idx] = raw
        f = self.filter
        if f is None or f.start == "raw":
            self.filtered[idx] = raw
        else:  # settled (bvphys.model.filters): stationary noise from the env's stream
            eps = self._streams().normals(SETTLE, idx)
            sig = np.full(len(idx), self.p.sigma)
            gains = np.full(len(idx), f.gain(self.p.h))
            noise = self.p.world.noise
            self.filtered[idx] = settled_memory(s_true, sig, noise, eps, gains, self.p.h)
        self.value[idx] = self.p.world.stimulus.value(poses[:, 0], poses[:, 1])

    def obs(self) -> NDArray[np.float32]:
        """``(n, obs_dim)`` float32: ``m = (s~_l + s~_r) / (2 g0)``, ``d = DIFF_SCALE
        (s~_l - s~_r)``, then the time left ``1 - k / limit``, then the pose relative to
        the source with ``theta / pi`` wrapped to ``[-1, 1]``; clipped to the bounds."""
        out = np.empty((self.n, self._obs_dim), dtype=np.float32)
        f = self.filtered
        out[:, 0] = (f[:, 0] + f[:, 1]) * (0.5 / self._g0)
        out[:, 1] = (f[:, 0] - f[:, 1]) * DIFF_SCALE
        j = 2
        if self.p.time_left:
            out[:, 2] = 1.0 - self.steps / self.limit
            j = 3
        if self.p.include_pose:
            out[:, j] = self.poses[:, 0] - self._cx
            out[:, j + 1] = self.poses[:, 1] - self._cy
            out[:, j + 2] = np.angle(np.exp(1j * self.poses[:, 2])) / np.pi
        np.clip(out, -OBS_LIMIT, OBS_LIMIT, out=out)
        return out

    def wheels(self, actions: NDArray[Any]) -> FloatArray:
        """Wheel speeds ``(n, 2)`` (speed units) for actions in ``[-1, 1]``."""
        p = self.p
        a = actions.astype(np.float64)
        if p.action_mode == "wheels":
            return (a + 1.0) * (0.5 * p.v_max)
        if p.action_mode == "unicycle":
            u = (a[:, 0] + 1.0) * (0.5 * p.v_max)
            half = a[:, 1] * (p.turn_max * 0.5 * p.world.vehicle.wheelbase)
            return np.column_stack([u - half, u + half])
        ctrl = RBFBatch.stack(self.rbf, a * p.w_max)
        return ctrl.speed(self.filtered)

    def step(
        self, actions: NDArray[Any], moving: NDArray[np.intp] | None = None
    ) -> tuple[FloatArray, BoolArray, BoolArray]:
        """Advance all vehicles one step ``h``; returns reward, terminated, truncated
        ``(n,)``. Draws the readings' normals ``(2,)`` of each vehicle in ``moving``
        (default all; the others, about to be reset, draw nothing and their numbers
        here are thrown away)."""
        p = self.p
        wheels = self.wheels(actions)
        # eq. (11) is paid on the readings the step starts from
        paper_reward = step_reward(self.raw, wheels, p.h) if p.objective == "paper" else None
        if self.physics is not None:
            self.poses = self.physics.drive(wheels)
        else:
            self.poses = unicycle_step(self.poses, wheels, p.world.vehicle.wheelbase, p.h)
        self.steps += 1
        lanes = np.arange(self.n) if moving is None else moving
        eps = np.zeros((self.n, 2))
        eps[lanes] = self._streams().normals(NOISE, lanes)
        _, self.raw = self._sense(self.poses, eps)
        if self.filter is None:
            self.filtered = self.raw
        else:  # the one filter recursion (bvphys.model.filters.filter_update)
            gains = np.full(self.n, self.filter.gain(p.h))
            self.filtered = filter_update(self.filtered, self.raw, gains)
        value = p.world.stimulus.value(self.poses[:, 0], self.poses[:, 1])
        off = ~heading_ok(p.world.stimulus, self.poses)
        self.lost |= off
        end = self.steps >= self.limit
        if paper_reward is not None:
            reward, terminated = paper_reward, off
        else:
            reward = REACH_SCALE * (value - self.value)
            reward += np.where(end & (value >= SUCCESS_THRESHOLD), REACH_BONUS, 0.0)
            terminated = np.zeros(self.n, dtype=bool)
        self.value = value
        return reward, terminated, end & ~terminated

    def info(self, done: BoolArray | None = None) -> dict[str, Any]:
        """Per vehicle: ``pose``, ``stimulus`` (true S), ``lost``; where ``done``,
        ``is_success`` (true S >= the success threshold, Table II) and its mask."""
        every = np.ones(self.n, dtype=bool)
        out: dict[str, Any] = {
            "pose": self.poses.copy(),
            "_pose": every,
            "stimulus": self.value.copy(),
            "_stimulus": every.copy(),
            "lost": self.lost.copy(),
            "_lost": every.copy(),
        }
        if done is not None:
            out["is_success"] = (self.value >= SUCCESS_THRESHOLD) & done
            out["_is_success"] = done.copy()
        return out

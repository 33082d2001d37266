"""The batched core of both environments: the closed loop with the agent at the action seam.

No Python loop over vehicles: every method works on ``(n, ...)`` arrays. The two
Gymnasium classes in `bvphys.envs.braitenberg` are thin shells around it.

The environment runs the simulators' own loop (`bvphys.sim.loop`): the body of the
backend (`bvphys.sim.backends.make_body`: the kinematic unicycle or the physics
backend's rigid bodies) senses and moves, `bvphys.sim.loop.account` does eq. (11)'s
reward and the loss criterion, and the agent's action stands where a controller's
``act`` would: an episode ends its step where the next one's readings are sensed, so an
observation carries the readings the next action answers.

**Streams, as simulate has them.** Sub-environment i seeded with ``s_i`` draws its step
noise as ``simulate(..., rng=s_i, engine=engine)`` draws vehicle 0's in its numpy loop
(``engine`` the environment's: ``numpy`` the reference, else the compiled twin): the key of
`bvphys.model.philox.run_key` of ``default_rng(s_i)`` at the counter (step, column
0), the step counting on through its episodes. A controller's settled start in episode
e draws what ``default_rng(s_i).spawn(1)`` gives for e = 0 (the child ``SeedSequence(s_i,
spawn_key=(e,))``). So the first episode after ``reset(seed=s)`` of a policy that acts as
a controller does (`bvphys.envs.evaluation.controller_policy`, the ``speeds``
action mode) is ``simulate``'s trajectory from the same seed, start and engine, bit for
bit, wherever ``simulate`` runs its numpy loop (``engine = "numpy"`` always; the block
kernels, where they run, agree with it to 1e-9).
Start poses (`bvphys.sim.episodes.start_poses_from`) and the observation filter's
settled start come from counter-based streams of their own, keyed by the seed.

The action gives the wheels directly (``wheels``, ``unicycle`` modes: not clipped at 0,
so a unicycle command may turn a wheel backwards; ``speeds``: the wheel speeds
themselves, float64) or through the RBF of eq. (6) (``rbf`` mode).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from bvphys.envs.params import DIFF_SCALE, OBS_LIMIT, REACH_BONUS, REACH_SCALE, RING, EnvParams
from bvphys.model.controllers import RBFBatch, RBFController
from bvphys.model.filters import filter_update, settled_memory
from bvphys.model.params import SUCCESS_THRESHOLD
from bvphys.model.philox import Streams, normals, philox4x32, run_key
from bvphys.model.protocol import Start
from bvphys.model.sensors import true_readings
from bvphys.sim import loop
from bvphys.sim.backends import RunSpec, make_body
from bvphys.sim.episodes import start_poses_from
from bvphys.sim.spec import UNBOUNDED_HORIZON
from bvphys.sim.state import SimState

#: The purposes of a vehicle's own streams: the start poses, the observation filter's
#: settled start (separate counters: one never shifts another).
START, SETTLE = 0, 1
PURPOSES = 2

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class AgentSpeeds:
    """What the loop knows of an agent's commands: at most ``top`` (speed units; the
    physics backend sizes its sub-steps and lanes by it, capability ``top_speed``). The
    agent acts through the environment's action, never through this object."""

    def __init__(self, top: float) -> None:
        self.top = top

    def init(self, readings: FloatArray, h: float) -> None:  # pragma: no cover - not driven
        return None

    def act(self, state: Any, readings: FloatArray, h: float) -> Any:  # pragma: no cover
        raise RuntimeError("an environment's agent acts through its actions")

    def top_speed(self, lo: float, hi: float) -> float:
        return self.top


class Batch:
    """n vehicles stepped together.

    State (batch-first): ``state`` the loop's `SimState` of the n
    vehicles (poses, loss flags, eq. 11's returns, the physics bodies), ``raw (n, 2)``
    the noisy readings at the current pose, ``filtered (n, 2)`` what the observation
    and the rbf mode see (the raw readings without a filter), ``steps (n,)`` steps in
    the episode, ``started (n,)`` whether the current observation is an episode's first.
    """

    def __init__(self, n: int, p: EnvParams, limit: int | None = None) -> None:
        self.n, self.p = n, p
        #: steps per episode: ``t_f / h``, or the time limit ``gym.make_vec`` hands over
        self.limit = limit or p.max_steps
        self.filter = p.sensor_filter
        self.rbf = RBFController.fit_line()
        bound = p.v_max + p.turn_max * 0.5 * p.world.vehicle.wheelbase
        if p.action_mode == "rbf":
            bound = self.rbf.top_speed(-OBS_LIMIT, OBS_LIMIT) * p.w_max
        sigma = np.full(n, p.sigma)
        self.spec = RunSpec(p.world, AgentSpeeds(bound), sigma, p.h, horizon=UNBOUNDED_HORIZON)
        self.body = make_body(p.backend, self.spec)
        self.state = SimState.start(np.zeros((n, 3)))
        self.steps = np.zeros(n, dtype=np.int64)
        self.raw = np.zeros((n, 2))
        self.filtered = np.zeros((n, 2))
        self.value = np.zeros(n)  # true S at the pose
        self.started = np.zeros(n, dtype=bool)
        #: each vehicle's seed, its step noise's key and next counter, its episode count
        self.seeds = np.zeros(n, dtype=np.int64)
        self.noise_keys = np.zeros((n, 2), dtype=np.uint32)
        self.draws = np.zeros(n, dtype=np.uint64)
        self.episodes = np.full(n, -1, dtype=np.int64)
        #: each vehicle's counter-based streams of starts and settling (`seed`)
        self.streams: Streams | None = None
        world = p.world
        self._g0 = world.stimulus.peak
        self._cx, self._cy = world.centre
        self._obs_dim = 2 + int(p.time_left) + 3 * int(p.include_pose)

    def retune(self, p: EnvParams) -> None:
        """Take the running settings ``p`` (a noise curriculum: the spaces stay)."""
        self.p = p
        self.spec = replace(self.spec, sigma=np.full(self.n, p.sigma))
        self.body = make_body(p.backend, self.spec)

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
        """float32 ``[-1, 1]^2`` (wheels, unicycle) or ``[-1, 1]^N`` (rbf); float64
        ``[0, v_max]^2`` (speeds)."""
        if self.p.action_mode == "speeds":
            return spaces.Box(0.0, self.p.v_max, shape=(2,), dtype=np.float64)
        k = self.rbf.n if self.p.action_mode == "rbf" else 2
        return spaces.Box(-1.0, 1.0, shape=(k,), dtype=np.float32)

    # ---------------------------------------------------------------- randomness
    def seed(self, lanes: NDArray[np.intp], seeds: list[int]) -> None:
        """Key the vehicles ``lanes`` with ``seeds`` (one int >= 0 each): the step noise
        as ``simulate(..., rng=seed)`` keys it, the starts and the observation filter's
        settling from streams of their own (`bvphys.model.philox`); a vehicle of a
        batch draws exactly what a batch of one with its seed draws."""
        if self.streams is None:
            from bvphys.kernels.noise import philox_words  # the compiled twin, same bits

            self.streams = Streams(np.zeros((self.n, 2), dtype=np.uint32), PURPOSES, philox_words)
        self.streams.rekey(lanes, seeds)
        self.seeds[lanes] = seeds
        self.noise_keys[lanes] = [run_key(np.random.default_rng(int(s))) for s in seeds]
        self.draws[lanes] = 0
        self.episodes[lanes] = -1

    def _streams(self) -> Streams:
        if self.streams is None:
            raise ValueError("the environment's vehicles have no seeds yet")
        return self.streams

    def _noise(self, lanes: NDArray[np.intp]) -> FloatArray:
        """``(k, 2)`` the lanes' next step noise (their counters advance by one): the
        numpy reference (`bvphys.model.philox.step_normals`) with ``engine =
        "numpy"``, else its compiled twin (`bvphys.kernels.noise.lane_normals`), as
        ``simulate``'s numpy loop draws it on either engine."""
        t = self.draws[lanes].copy()
        self.draws[lanes] += np.uint64(1)
        keys = self.noise_keys[lanes]
        if self.p.engine != "numpy":
            from bvphys.kernels.noise import lane_normals

            out: FloatArray = lane_normals(np.ascontiguousarray(keys), t)
            return out
        ctr = np.zeros((len(lanes), 4), dtype=np.uint32)
        ctr[:, 0] = (t & np.uint64(0xFFFFFFFF)).astype(np.uint32)
        ctr[:, 1] = (t >> np.uint64(32)).astype(np.uint32)
        return normals(philox4x32(ctr, keys))

    # ---------------------------------------------------------------- episodes
    def starts(self, lanes: NDArray[np.intp]) -> FloatArray:
        """``(k, 3)`` start poses of the vehicles ``lanes`` from their own start streams
        (`bvphys.sim.episodes.start_poses_from`): uniform in the square ``centre +
        [-w, w]^2`` or, for ``ring``, uniform in area on the ring ``RING`` around the
        centre; headings uniform in ``theta_t +- spread``."""
        p = self.p
        if p.start_pose is not None:
            return np.tile(np.asarray(p.start_pose), (len(lanes), 1))
        u = self._streams().uniforms(START, lanes, 2)[:, :3]  # (k, 3) in (0, 1]
        ring = RING if p.start_kind == "ring" else None
        return start_poses_from(
            u, p.world, half_width=p.start_half_width, ring=ring, heading_spread=p.heading_spread
        )

    def reset(self, idx: NDArray[np.intp], poses: FloatArray) -> None:
        """Start the vehicles ``idx`` at ``poses (len(idx), 3)``: a new episode, its first
        readings drawn from each vehicle's step noise (and, for a settled observation
        filter, its start's ``(2,)`` from the settling stream)."""
        st = self.state
        new_poses = st.poses.copy()
        new_poses[idx] = poses
        alive, lost = st.alive.copy(), st.lost.copy()
        alive[idx], lost[idx] = True, False
        returns = st.returns.copy()
        returns[idx] = 0.0
        space = st.space
        if space is None and hasattr(self.body, "space"):
            space = self.body.space(new_poses)
        elif space is not None:
            space.place(idx, poses)
        self.state = replace(
            st, poses=new_poses, alive=alive, lost=lost, returns=returns, space=space
        )
        self.steps[idx] = 0
        self.episodes[idx] += 1
        self.started[:] = False
        self.started[idx] = True
        raw = self.raw.copy()
        raw[idx] = self._sense(idx)
        self.raw = raw
        f = self.filter
        filtered = self.filtered.copy()
        if f is None or f.start == "raw":
            filtered[idx] = raw[idx]
        else:  # settled (bvphys.model.filters): stationary noise from the env's stream
            w = self.p.world
            s_true = true_readings(w.stimulus, poses, w.vehicle.delta)
            eps = self._streams().normals(SETTLE, idx)
            sig = np.full(len(idx), self.p.sigma)
            gains = np.full(len(idx), f.gain(self.p.h))
            filtered[idx] = settled_memory(s_true, sig, w.noise, eps, gains, self.p.h)
        self.filtered = filtered
        self.value[idx] = self.p.world.stimulus.value(poses[:, 0], poses[:, 1])

    def _sense(self, lanes: NDArray[np.intp]) -> FloatArray:
        """The noisy readings ``(k, 2)`` of the vehicles ``lanes`` at their poses now."""
        eps = np.zeros((self.n, 2))
        eps[lanes] = self._noise(lanes)
        return self.body.sense(self.state.poses, self.state.space, eps)[lanes]

    def start_of(self, lanes: NDArray[np.intp]) -> Start:
        """What the vehicles ``lanes`` know at their episode's start (a controller's
        ``init_start``), their settling draw as ``simulate`` makes it
        (module docstring)."""
        w, p = self.p.world, self.p
        poses = self.state.poses[lanes]

        def settle() -> FloatArray:
            rows = [
                np.random.default_rng(
                    np.random.SeedSequence(int(self.seeds[i]), spawn_key=(int(self.episodes[i]),))
                ).standard_normal((1, 2))
                for i in lanes  # the few vehicles that start, not the batch
            ]
            return np.concatenate(rows, axis=0)

        s_true = true_readings(w.stimulus, poses, w.vehicle.delta)
        return Start(
            self.raw[lanes], s_true, poses, np.full(len(lanes), p.sigma), w.noise, p.h, settle
        )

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
            poses = self.state.poses
            out[:, j] = poses[:, 0] - self._cx
            out[:, j + 1] = poses[:, 1] - self._cy
            out[:, j + 2] = np.angle(np.exp(1j * poses[:, 2])) / np.pi
        np.clip(out, -OBS_LIMIT, OBS_LIMIT, out=out)
        return out

    def wheels(self, actions: NDArray[Any]) -> FloatArray:
        """Wheel speeds ``(n, 2)`` (speed units) for actions in the action space."""
        p = self.p
        a = actions.astype(np.float64)
        if p.action_mode == "speeds":
            return a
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
        """Advance all vehicles one step ``h``: the body moves, the loop accounts (eq. 11
        on the readings the step started from, the loss criterion), the next readings
        are sensed. Returns reward, terminated, truncated ``(n,)``. The vehicles in
        ``moving`` (default all) draw their next readings; the others, about to be
        reset, draw nothing and their numbers here are thrown away."""
        p, st = self.p, self.state
        wheels = self.wheels(actions)
        new = self.body.move(st.poses, st.space, wheels)
        self.state = loop.account(p.world, p.h, False, True, st, new, self.raw, wheels, None)
        paper_reward = self.state.returns - st.returns
        self.steps += 1
        self.started[:] = False
        lanes = np.arange(self.n) if moving is None else moving
        raw = self.raw.copy()
        raw[lanes] = self._sense(lanes)
        self.raw = raw
        if self.filter is None:
            self.filtered = self.raw
        else:  # the one filter recursion (bvphys.model.filters.filter_update)
            gains = np.full(self.n, self.filter.gain(p.h))
            self.filtered = filter_update(self.filtered, self.raw, gains)
        poses = self.state.poses
        value = p.world.stimulus.value(poses[:, 0], poses[:, 1])
        off = st.alive & ~self.state.alive  # the heading turned more than 90 degrees off
        end = self.steps >= self.limit
        if p.objective == "paper":
            reward, terminated = paper_reward, off
        else:
            reward = REACH_SCALE * (value - self.value)
            reward += np.where(end & (value >= SUCCESS_THRESHOLD), REACH_BONUS, 0.0)
            terminated = np.zeros(self.n, dtype=bool)
        self.value = value
        return reward, terminated, end & ~terminated

    def info(self, done: BoolArray | None = None) -> dict[str, Any]:
        """Per vehicle: ``pose``, ``stimulus`` (true S), ``lost``, ``readings`` (the raw
        noisy readings, float64); where ``done``, ``is_success`` (true S >= the success
        threshold, Table II) and its mask."""
        every = np.ones(self.n, dtype=bool)
        out: dict[str, Any] = {
            "pose": self.state.poses.copy(),
            "_pose": every,
            "stimulus": self.value.copy(),
            "_stimulus": every.copy(),
            "lost": self.state.lost.copy(),
            "_lost": every.copy(),
            "readings": self.raw.copy(),
            "_readings": every.copy(),
        }
        if done is not None:
            out["is_success"] = (self.value >= SUCCESS_THRESHOLD) & done
            out["_is_success"] = done.copy()
        return out

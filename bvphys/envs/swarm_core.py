"""The swarm environments' settings and their batched core: M worlds of N vehicles.

`SwarmParams` are the settings (validated at construction); `SwarmWorlds` steps M
swarm worlds of N physics vehicles together (`bvphys.sim.crowd`), batch-first over
worlds x vehicles, with the closed loop's own pieces: the physics body senses (the fixed
light and the other vehicles' light, `bvphys.model.world.sensed_noisy`) and moves,
the agents' wheel speeds standing where a controller's ``act`` would.

**Streams.** World m reset with seed ``s_m`` keys its step noise as ``simulate(...,
rng=s_m)`` keys a run (`bvphys.model.philox.run_key` of ``default_rng(s_m)``), vehicle
i drawing column i: each vehicle its own counter-based stream, and a world's first
episode driven by a controller's wheels is ``simulate``'s physics run of that world from
the same seed and starts, bit for bit. Later episodes (a reset without a seed) continue
the counter. The ``scatter`` starts come from a stream of their own, keyed by the seed
and the episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.analysis.evaluate import TABLE2_START
from bvphys.envs.core import AgentSpeeds
from bvphys.envs.params import OBS_LIMIT, REACH_BONUS, REACH_SCALE
from bvphys.errors import BvphysError
from bvphys.model.params import MAX_SIGMA, SUCCESS_THRESHOLD, VehicleParams, choice, steps_for
from bvphys.model.philox import run_key
from bvphys.model.swarm import Swarm, VehicleLight, crowd_start, nearest
from bvphys.model.world import World, sensed, still_on
from bvphys.sim.backends import ENGINES, draw_normals, make_body
from bvphys.sim.spec import UNBOUNDED_HORIZON, RunSpec

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

STARTS = ("crowd", "scatter")
#: spawn key of the scatter starts' stream (beside the step noise's key)
START_STREAM = 1


@dataclass(frozen=True)
class SwarmParams:
    """Settings of the swarm environments.

    Attributes:
        n_vehicles: vehicles per world N (agents ``vehicle_0 .. vehicle_{N-1}``).
        sigma: sensor noise intensity (eqs. 1-2), 0 <= sigma <= MAX_SIGMA.
        h: control step (time units); t_f: episode length (time units).
        v_max: top wheel speed (speed units): the action bound and the body's clip.
        collide: the chassis discs collide with each other.
        light: the light each vehicle emits (`bvphys.model.swarm.VehicleLight`), or
            None for dark vehicles.
        fixed_light: whether the world's own source shines.
        start: ``crowd`` (MODEL.md's ring through ``ring_start``; N = 1 is that start)
            or ``scatter`` (uniform in ``centre + [-w, w]^2``, headings uniform,
            no two chassis overlapping; a stream of its own per episode).
        ring_start: the pose ``(x, y, theta)`` whose rotations about the source make the
            crowd ring (default the Table II start, MODEL.md's crowd start).
        scatter_half_width: w of the scatter starts (length units).
        terminate_lost: end a vehicle's episode when it loses the fixed light (heading
            more than 90 degrees off, Section II-A): it stops where it is and stays, a
            body among the others.
        engine: ``auto`` (the compiled wheel forces and step noise) or ``numpy``.
        world: stimulus, body, noise form, obstacles and physics constants (its
            ``swarm`` is made from the fields above; its ``vehicle.v_max`` is ``v_max``).
    """

    n_vehicles: int = 10
    sigma: float = 0.1
    h: float = 0.01
    t_f: float = 8.0
    v_max: float = 4.0
    collide: bool = True
    light: VehicleLight | None = None
    fixed_light: bool = True
    start: str = "crowd"
    ring_start: tuple[float, float, float] = TABLE2_START
    scatter_half_width: float = 2.5
    terminate_lost: bool = True
    engine: str = "auto"
    world: World = field(default_factory=World)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sigma) and 0 <= self.sigma <= MAX_SIGMA):
            raise BvphysError(f"sigma must be in [0, {MAX_SIGMA:g}], got {self.sigma}")
        if not (math.isfinite(self.h) and 0 < self.h <= self.t_f and math.isfinite(self.t_f)):
            raise BvphysError(f"need 0 < h <= t_f, got h = {self.h}, t_f = {self.t_f}")
        if not (math.isfinite(self.v_max) and self.v_max > 0):
            raise BvphysError(f"v_max must be > 0, got {self.v_max}")
        choice("start", self.start, STARTS)
        if len(self.ring_start) != 3 or not all(math.isfinite(v) for v in self.ring_start):
            raise BvphysError(f"ring_start must be a pose (x, y, theta), got {self.ring_start}")
        choice("engine", self.engine, ENGINES[:2])
        if not (math.isfinite(self.scatter_half_width) and self.scatter_half_width > 0):
            raise BvphysError("scatter_half_width must be > 0")
        if self.world.swarm is not None:
            raise BvphysError("give the swarm by the settings (n_vehicles, light, ...), not world")
        _ = self.swarm  # validates n_vehicles and the lights

    @property
    def swarm(self) -> Swarm:
        return Swarm(self.n_vehicles, self.collide, self.light, self.fixed_light)

    @property
    def sim_world(self) -> World:
        """The world the vehicles drive in: ``world`` with the swarm and the top speed."""
        veh: VehicleParams = replace(self.world.vehicle, v_max=self.v_max)
        return replace(self.world, vehicle=veh, swarm=self.swarm)

    @property
    def max_steps(self) -> int:
        return steps_for(self.t_f, self.h)


class SwarmWorlds:
    """M worlds of N vehicles stepped together (module docstring). Arrays are ``(M N,
    ...)``, world m the rows ``m N .. (m + 1) N - 1``.

    State: ``poses`` ``(M N, 3)``, ``alive`` (still in the episode), ``lost``,
    ``steps`` (in the episode), ``raw`` the noisy readings the next action answers,
    ``value`` the noise-free field at each vehicle (the mean of its two readings).
    """

    def __init__(self, p: SwarmParams, worlds: int) -> None:
        self.p, self.m, self.n = p, worlds, p.n_vehicles
        self.b = b = worlds * p.n_vehicles
        self.world = p.sim_world
        self.spec = RunSpec(
            self.world,
            AgentSpeeds(p.v_max),
            np.full(b, p.sigma),
            p.h,
            horizon=UNBOUNDED_HORIZON,
            engine=p.engine,
        )
        self.body = make_body("physics", self.spec)
        self.space: Any = None
        self.poses = np.zeros((b, 3))
        self.alive = np.zeros(b, dtype=bool)
        self.lost = np.zeros(b, dtype=bool)
        self.raw = np.zeros((b, 2))
        self.value = np.zeros(b)
        self.steps = 0
        self.keys = np.zeros((worlds, 2), dtype=np.uint32)
        self.entropy: list[int | tuple[int, ...]] = [0] * worlds
        self.episode = -1
        self.draws = 0  # the step noise's counter (all worlds step together)
        self._cols = np.arange(self.n)

    # ---------------------------------------------------------------- randomness
    def seed(self, seeds: list[int | None]) -> None:
        """Key world m with ``seeds[m]`` (None: fresh entropy) as ``simulate(...,
        rng=seed)`` keys a run; the counters start again."""
        for m, s in enumerate(seeds):
            seq = np.random.SeedSequence(s)
            self.entropy[m] = seq.entropy  # type: ignore[assignment]
            self.keys[m] = run_key(np.random.default_rng(seq))
        self.draws = 0
        self.episode = -1

    def _noise(self) -> FloatArray:
        """``(M N, 2)`` the next step's normals, world by world (each its own key)."""
        eps = np.concatenate(
            [draw_normals(self.p.engine, k, self._cols, self.draws, 1)[0] for k in self.keys]
        )
        self.draws += 1
        return eps

    def starts(self) -> FloatArray:
        """``(M N, 3)`` the start poses of this episode."""
        p, w = self.p, self.world
        if p.start == "crowd":
            one = crowd_start(self.n, p.ring_start, w.centre)
            return np.tile(one, (self.m, 1))
        out = []
        r = w.physics.radius
        for m in range(self.m):
            seq = np.random.SeedSequence(self.entropy[m], spawn_key=(START_STREAM, self.episode))
            out.append(scatter(np.random.default_rng(seq), self.n, p.scatter_half_width, w, r))
        return np.concatenate(out)

    # ---------------------------------------------------------------- episodes
    def reset(self) -> None:
        """A new episode in every world: the starts, the bodies, the first readings."""
        self.episode += 1
        self.poses = self.starts()
        self.space = self.body.space(self.poses)  # type: ignore[attr-defined]
        self.alive[:] = True
        self.lost[:] = False
        self.steps = 0
        self.raw = self.body.sense(self.poses, self.space, self._noise())
        self.value = self._value(self.poses)

    def _value(self, poses: FloatArray) -> FloatArray:
        return np.asarray(sensed(self.world, poses).mean(axis=1))

    def step(self, wheels: FloatArray) -> tuple[FloatArray, BoolArray, BoolArray]:
        """One control step with wheel speeds ``(M N, 2)`` (those of vehicles no longer
        in the episode ignored: they stand still). Returns reward, terminated, truncated
        ``(M N,)``: the reach reward, ``REACH_SCALE`` times the rise of the sensed
        field (noise-free, the mean of the two readings), plus ``REACH_BONUS`` at t_f
        where the fixed light's S is ``>= 3.3`` (Table II's success)."""
        p = self.p
        was = self.alive.copy()
        cmd = self.world.vehicle.clip(np.where(was[:, None], wheels, 0.0))
        self.poses = self.body.move(self.poses, self.space, cmd)
        self.steps += 1
        value = self._value(self.poses)
        ok = still_on(self.world, self.poses)
        self.lost |= was & ~ok
        terminated = was & ~ok if p.terminate_lost and self.world.fixed_light else was & False
        end = self.steps >= p.max_steps
        truncated = was & ~terminated & end
        reward = np.where(was, REACH_SCALE * (value - self.value), 0.0)
        if self.world.fixed_light:
            s = self.world.stimulus.value(self.poses[:, 0], self.poses[:, 1])
            reward += np.where(truncated & (s >= SUCCESS_THRESHOLD), REACH_BONUS, 0.0)
        self.value = value
        self.alive = was & ~terminated & ~truncated
        self.raw = self.body.sense(self.poses, self.space, self._noise())
        return reward, terminated, truncated

    def observations(self) -> FloatArray:
        """``(M N, 2)`` float64: the noisy readings (left, right), clipped to the bounds."""
        return np.clip(self.raw, -OBS_LIMIT, OBS_LIMIT)

    def fixed_stimulus(self) -> FloatArray:
        """``(M N,)`` the fixed light's true S at each vehicle (0 where it is dark)."""
        if not self.world.fixed_light:
            return np.zeros(self.b)
        return np.asarray(self.world.stimulus.value(self.poses[:, 0], self.poses[:, 1]))

    def contacts(self) -> NDArray[np.int64]:
        """``(M N,)`` control steps each vehicle spent touching another or an obstacle."""
        return np.asarray(self.space.contact_counts())

    def global_state(self) -> FloatArray:
        """``(M, 4 N)``: each world's x, y, theta, alive of every vehicle, vehicle-major."""
        st = np.column_stack([self.poses, self.alive.astype(np.float64)])
        return st.reshape(self.m, 4 * self.n)


def scatter(
    rng: np.random.Generator, n: int, half_width: float, world: World, radius: float
) -> FloatArray:
    """``(n, 3)`` poses uniform in ``centre + [-w, w]^2``, headings uniform in ``(-pi,
    pi]``; a draw that puts two chassis (or a chassis and an obstacle) closer than
    allowed is drawn again, the whole set, up to 1000 times."""
    from bvphys.model.obstacles import start_inside_obstacle

    cx, cy = world.centre
    for _ in range(1000):
        xy = rng.uniform(-half_width, half_width, size=(n, 2)) + (cx, cy)
        th = rng.uniform(-math.pi, math.pi, size=n)
        poses = np.column_stack([xy, th])
        if nearest(xy, n).min() > 2.5 * radius and (
            start_inside_obstacle(world.obstacles, poses, radius) is None
        ):
            return poses
    raise BvphysError(
        f"cannot scatter {n} vehicles in a square of half width {half_width:g} without "
        "overlaps: widen it or use fewer vehicles"
    )

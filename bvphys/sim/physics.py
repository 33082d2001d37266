"""The physics backend's body: B two-wheeled rigid-body vehicles in one pymunk space.

Each vehicle is a chassis body of mass ``m`` and moment of inertia ``I = m (d/2)^2``
(mass at the wheels) with two wheels at ``+-d/2`` along its left normal ``e_p``. Per
control step ``h`` the noisy readings give wheel commands ``v_i = max(F(s_i), 0)``; then,
in each of ``substeps`` fixed physics sub-steps of ``dt = h / substeps`` (with obstacles,
more sub-steps where the controller's top speed would otherwise carry the chassis its
own radius or further in one: see `Space.substeps`):

* **drive** — each wheel gets a force along the heading ``e_h`` that servoes its ground
  speed ``u_i . e_h`` to the command: ``f_i = k (v_i - u_i . e_h)``, clipped to
  ``max_drive_force``. ``k = servo_gain * m / (2 dt)``; at ``servo_gain = 1`` the servo is
  dead-beat for both the forward mode (rate ``2k/m``) and, thanks to ``I = m (d/2)^2``,
  the turning mode (rate ``k d^2 / (2I)``): the wheel reaches its command in one sub-step.
* **lateral friction** — each wheel gets a force along ``e_p`` cancelling its sideways
  velocity, ``g_i = -k_lat (u_i . e_p)``, ``k_lat = lateral_gain * m / (2 dt)``, bounded by
  ``friction_limit``: pushed hard enough (into a wall), the vehicle slides; at 0 it has no
  grip at all.

The wheel forces become one force and torque per body (``tau = (d/2)(f_r - f_l)``),
written for all bodies with one `pymunk.batch.set_space_bodies` call per sub-step;
the state is read back with one `pymunk.batch.get_space_bodies` call. There is no
Python loop over vehicles in the step.

`PhysicsBody` is the body of the closed loop (`bvphys.sim.loop`): ``sense``
reads the noisy readings at the bodies' own poses, ``move`` drives them one control step.
Its state, the bodies, is a `Space` that belongs to one run (the run's
`SimState` holds it; a state's copy copies it).

Outside a swarm, vehicles never collide with each other: without obstacles they have no
shapes at all; with obstacles each vehicle lives in its own *lane*, a copy of the world shifted by a
multiple of a pitch far larger than any path, holding its own copy of the (static)
obstacles, so the broad phase never pairs two vehicles (cost O(B), not O(B^2)); their
chassis discs also share a shape-filter group. Sensors are not occluded: the light passes
through obstacles, which only stop the body.

In a swarm whose vehicles collide (`bvphys.model.swarm`), a `Space` is one world: its
N chassis discs collide with each other and the obstacles (no lanes, a smaller collision
slop, sub-steps short enough that two vehicles closing at twice the top speed cannot pass
through each other in one); `bvphys.sim.crowd.Crowd` steps M such worlds together.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pymunk
import pymunk.batch as pb
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.kernels import wheel_forces
from bvphys.model.obstacles import start_inside_obstacle
from bvphys.model.world import World
from bvphys.sim.contact import (
    COLLISION_SLOP,
    CROWD_BIAS,
    ITERATIONS,
    SKIN,
    VEHICLE_GROUP,
    Lanes,
    check_apart,
    colliding,
    lane_offsets,
    obstacle_shapes,
    servo_gains,
)

FloatArray = NDArray[np.float64]

_STATE = (
    pb.BodyFields.POSITION
    | pb.BodyFields.ANGLE
    | pb.BodyFields.VELOCITY
    | pb.BodyFields.ANGULAR_VELOCITY
)
_FORCES = pb.BodyFields.FORCE | pb.BodyFields.TORQUE
_ARBITER_BODIES = pb.ArbiterFields.BODY_A_ID | pb.ArbiterFields.BODY_B_ID


def _state_columns() -> NDArray[np.intp] | None:
    """Columns that put a ``_STATE`` record in the order x, y, theta, vx, vy, omega, or
    None where it already is. pymunk 7.4 packs ANGLE before POSITION and says so in
    ``get_body_layout``; earlier releases pack POSITION first and have no layout call."""
    if not hasattr(pb, "get_body_layout"):
        return None
    f = pb.get_body_layout(_STATE).fields
    pos, ang = f[pb.BodyFields.POSITION][0], f[pb.BodyFields.ANGLE][0]
    vel, om = f[pb.BodyFields.VELOCITY][0], f[pb.BodyFields.ANGULAR_VELOCITY][0]
    cols = np.array([pos, pos + 1, ang, vel, vel + 1, om], dtype=np.intp)
    return None if np.array_equal(cols, np.arange(6)) else cols


_COLS = _state_columns()


class Space:
    """B vehicles in one pymunk space; `drive` advances one control step of length
    ``h`` with commanded wheel speeds.

    Args:
        world: stimulus, vehicle geometry, noise form, obstacles, physics constants.
        top: the largest wheel speed the vehicles will be commanded (speed units; with
            obstacles it sets the sub-steps and the lanes' pitch, `top_speed`).
        h: control step (time units).
        poses0: start poses ``(B, 3)``.
        horizon: the longest time the vehicles will drive (time units; default 60); it
            only sets the pitch of the collision lanes, so that no vehicle can reach
            another lane's obstacles within it (`check_horizon`).
        lanes: the lanes' columns and extent (`Lanes`; default the batch's own).
        kernels: compute the wheel forces in the compiled kernel of
            `bvphys.kernels` (default; else the numpy reference).
    """

    def __init__(
        self,
        world: World,
        top: float,
        h: float,
        poses0: FloatArray,
        horizon: float = 60.0,
        kernels: bool = True,
        lanes: Lanes | None = None,
    ) -> None:
        self._lanes = lanes or Lanes()
        p = world.physics
        self.world, self.h, self.top_speed, self.horizon = world, h, top, horizon
        self.b = b = poses0.shape[0]
        #: sub-steps per control step: ``physics.substeps``, or more where obstacles need
        #: them (one sub-step's travel at the top speed stays under the chassis radius, so
        #: a contact found at the end of a sub-step cannot leave the centre inside a wall)
        self.substeps = p.substeps
        #: one world of vehicles colliding with each other (a `bvphys.sim.crowd` member)
        self.collide = collide = colliding(world)
        if collide:
            # two vehicles close at up to twice the top speed
            self.substeps = max(p.substeps, math.floor(2 * top * h / p.radius) + 1)
        elif world.obstacles:
            self.substeps = max(p.substeps, math.floor(top * h / p.radius) + 1)
        self.dt = h / self.substeps
        #: the chassis shapes' contact skin (length): where vehicles collide, each disc's
        #: shape is ``radius + skin`` with ``skin`` one sub-step's travel at the top speed,
        #: so that two vehicles closing at twice the top speed are found touching before
        #: their discs overlap (pymunk finds contacts at the end of a sub-step and has no
        #: speculative contacts); the collision slop is ``skin`` too, so the contact
        #: stops the approach at once and pushes apart only what overlaps beyond it
        self.skin = SKIN * top * self.dt if collide else 0.0
        self.half_d = 0.5 * world.vehicle.wheelbase
        self.k, self.k_lat = servo_gains(p, self.dt)
        bad = start_inside_obstacle(world.obstacles, poses0, p.radius)
        if bad is not None:
            raise BvphysError(
                f"start position {bad} is inside an obstacle (chassis radius {p.radius}); "
                "move the start or the obstacle"
            )
        if collide:
            check_apart(poses0, p.radius)
        self.space = space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.damping = 1.0
        space.collision_slop = self.skin if collide else COLLISION_SLOP
        if collide:  # a pile pushed by the servos: correct overlap faster than the default
            space.collision_bias = (1.0 - CROWD_BIAS) ** (1.0 / self.dt)
        space.iterations = ITERATIONS
        shaped = bool(world.obstacles) or collide
        self._shaped = shaped
        #: each vehicle in a lane of its own (obstacles; one colliding world needs none)
        self.lanes_on = lanes_on = bool(world.obstacles) and not collide
        self.offsets = (
            lane_offsets(world, self._lanes, top, poses0, horizon) if lanes_on else np.zeros((b, 2))
        )
        moment = p.mass * self.half_d**2
        bodies = []
        shapes: list[pymunk.Shape] = []
        filt = pymunk.ShapeFilter(group=0 if collide else VEHICLE_GROUP)
        for i in range(b):  # construction only; the step has no per-vehicle loop
            body = pymunk.Body(p.mass, moment)
            body.position = (poses0[i, 0] + self.offsets[i, 0], poses0[i, 1] + self.offsets[i, 1])
            body.angle = float(poses0[i, 2])
            bodies.append(body)
            if shaped:
                shape = pymunk.Circle(body, p.radius + self.skin)
                shape.filter = filt
                shape.elasticity = p.elasticity
                shape.friction = p.contact_friction
                shapes.append(shape)
        space.add(*bodies, *shapes)
        self._bodies = bodies
        if world.obstacles:
            for lane in np.unique(self.offsets, axis=0):
                for ob in world.obstacles:
                    for s in obstacle_shapes(
                        ob, space.static_body, (float(lane[0]), float(lane[1]))
                    ):
                        s.elasticity = p.elasticity
                        s.friction = p.contact_friction
                        space.add(s)
        self._contacts = np.zeros(b, dtype=np.int64)
        self.max_drive = p.max_drive_force
        self.friction_limit = p.friction_limit
        self._kernels = kernels
        self._poses: FloatArray | None = None
        self._index()

    def _index(self) -> None:
        """The batch calls' buffers and our bodies' rows among the space's (the batch
        calls visit every body of the space, the static one too when obstacles hang on
        it, in the space's order)."""
        b, space = self.b, self.space
        self._buf = pb.Buffer()
        pb.get_space_bodies(space, pb.BodyFields.BODY_ID, self._buf)
        ids = np.frombuffer(self._buf.int_buf(), dtype=np.uintp).copy()
        mine = np.array([bd.id for bd in self._bodies], dtype=np.uintp)
        row_of = {int(i): r for r, i in enumerate(ids)}
        self._rows = np.array([row_of[int(i)] for i in mine], dtype=np.intp)
        self._n_rows = ids.size
        self._prefix = bool(np.array_equal(self._rows, np.arange(b)))
        self._ids_sorted = np.sort(mine)
        self._index_of_sorted = np.argsort(mine)
        self._forces_all = np.zeros((self._n_rows, 3))
        self._forces = self._forces_all[:b] if self._prefix else np.zeros((b, 3))
        self._set = pb.Buffer()
        self._arb = pb.Buffer()

    def copy(self) -> Space:
        """A space of its own with the same bodies, velocities and contact counts (a
        `SimState` copy shares nothing). pymunk copies its space
        without the contact solver's cached impulses: continued from a copy, a run with
        obstacles differs from the uninterrupted one within the solver's tolerance."""
        new = copy.copy(self)
        new.space, new._bodies = copy.deepcopy((self.space, self._bodies))
        new._contacts = self._contacts.copy()
        new._poses = None if self._poses is None else self._poses.copy()
        new._index()
        return new

    def check_horizon(self, t: float) -> None:
        """Refuse driving past the time the lanes were laid out for (with obstacles)."""
        if self.lanes_on and t > self.horizon * (1 + 1e-9):
            raise BvphysError(
                f"this physics run's collision lanes were laid out for {self.horizon:g} time "
                f"units; continuing to {t:g} could let a vehicle reach another lane's "
                "obstacles: run it in one piece of the full duration"
            )

    def state(self) -> FloatArray:
        """``(B, 6)``: x, y, theta, vx, vy, omega (lane offsets removed)."""
        st = self._raw_state().copy()
        st[:, :2] -= self.offsets
        return st

    def poses(self) -> FloatArray:
        return self.state()[:, :3]

    def _raw_state(self) -> FloatArray:
        """``(B, 6)`` state of the vehicles (lane offsets included): a view of the batch
        buffer where the vehicles come first in the space, valid until the next read."""
        self._buf.clear()
        pb.get_space_bodies(self.space, _STATE, self._buf)
        st = np.frombuffer(self._buf.float_buf(), dtype=np.float64).reshape(self._n_rows, 6)
        if _COLS is not None:
            st = st[:, _COLS]
        return st[: self.b] if self._prefix else st[self._rows]

    def _substep(self, v_cmd: FloatArray) -> None:
        st = self._raw_state()
        if self._kernels:
            wheel_forces(
                st,
                v_cmd,
                self.half_d,
                self.k,
                self.k_lat,
                self.max_drive,
                self.friction_limit,
                self._forces,
            )
        else:
            self._forces[:] = self._forces_numpy(st, v_cmd)
        if not self._prefix:
            self._forces_all[self._rows] = self._forces
        # handed over every sub-step rather than relying on pymunk aliasing our array
        self._set.set_float_buf(self._forces_all.ravel())
        pb.set_space_bodies(self.space, _FORCES, self._set)
        self.space.step(self.dt)

    def _forces_numpy(self, st: FloatArray, v_cmd: FloatArray) -> FloatArray:
        """The reference force computation (see the module docstring); returns ``(B, 3)``."""
        th, vx, vy, om = st[:, 2], st[:, 3], st[:, 4], st[:, 5]
        c, s = np.cos(th), np.sin(th)
        v_long = vx * c + vy * s  # chassis velocity along e_h
        v_lat = -vx * s + vy * c  # and along e_p (sideways slip: the same at both wheels)
        u = np.stack([v_long - om * self.half_d, v_long + om * self.half_d], axis=1)
        f = np.clip(self.k * (v_cmd - u), -self.max_drive, self.max_drive)  # (B, 2) drive
        g = np.clip(-self.k_lat * v_lat, -self.friction_limit, self.friction_limit)  # per wheel
        f_long = f[:, 0] + f[:, 1]
        f_lat = 2.0 * g
        return np.column_stack(
            [f_long * c - f_lat * s, f_long * s + f_lat * c, self.half_d * (f[:, 1] - f[:, 0])]
        )

    def _touching(self, hit: NDArray[np.bool_]) -> None:
        """Mark in ``hit (B,)`` the vehicles in a contact now (one batch call; the buffer
        is kept: this runs every sub-step)."""
        buf = self._arb
        buf.clear()
        pb.get_space_arbiters(self.space, _ARBITER_BODIES, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp)
        if ids.size:
            pos = np.minimum(np.searchsorted(self._ids_sorted, ids), self.b - 1)
            found = self._ids_sorted[pos] == ids
            hit[self._index_of_sorted[pos[found]]] = True

    def drive(self, wheels: FloatArray) -> FloatArray:
        """One control step with commanded wheel speeds ``(B, 2)``; returns poses ``(B, 3)``."""
        if self._poses is None and not self.world.physics.start_at_rest:
            self._set_velocities(self.poses(), wheels)
        touched = np.zeros(self.b, dtype=bool)
        for _ in range(self.substeps):
            self._substep(wheels)
            if self._shaped:
                self._touching(touched)
        self._contacts += touched
        self._poses = self.poses()
        return self._poses.copy()

    def current_poses(self) -> FloatArray:
        """``(B, 3)`` poses now (cached after each step)."""
        return (self._poses if self._poses is not None else self.poses()).copy()

    def place(self, index: NDArray[np.intp], poses: FloatArray) -> None:
        """Move vehicles ``index`` to ``poses (k, 3)`` at rest (resets of a few vehicles;
        a loop over those only)."""
        for i, p in zip(index, poses):
            body = self._bodies[int(i)]
            body.position = (p[0] + self.offsets[i, 0], p[1] + self.offsets[i, 1])
            body.angle = float(p[2])
            body.velocity = (0.0, 0.0)
            body.angular_velocity = 0.0
        self._poses = self.poses()

    def _set_velocities(self, poses: FloatArray, wheels: FloatArray) -> None:
        """Start each body rolling at its commanded speeds (as the kinematic model does)."""
        v = 0.5 * (wheels[:, 0] + wheels[:, 1])
        om = (wheels[:, 1] - wheels[:, 0]) / (2 * self.half_d)
        vel = np.zeros((self._n_rows, 3))
        vel[self._rows] = np.column_stack([v * np.cos(poses[:, 2]), v * np.sin(poses[:, 2]), om])
        buf = pb.Buffer()
        buf.set_float_buf(vel.ravel())
        pb.set_space_bodies(
            self.space, pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY, buf
        )

    def contact_counts(self) -> NDArray[np.int64]:
        """``(B,)`` control steps in which each vehicle touched an obstacle."""
        return self._contacts.copy()

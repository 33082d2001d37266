"""The closed loop, written once in numpy: sense -> act -> move -> account.

One control step of B vehicles (MODEL.md, Section II-A):

1. **sense** — the body's noisy readings ``(B, 2)`` at its poses with this step's
   standard normals (eqs. 1-2);
2. **act** — the controller's ``act(state, readings, h) -> (commands, state)``
   (`bvphys.model.protocol`; a compiled twin where the kernels have one);
3. **move** — the body turns the commands, clipped to ``[0, v_max]``, into new poses
   (the unicycle's Euler step, or the physics backend's rigid bodies);
4. **account** (`tally`) — eq. (11)'s reward while alive (and moving), the loss criterion
   (heading more than 90 degrees off the source), stopped vehicles (``terminate``) kept
   where they are with their state, the step written to the record if one is kept.

A `Body` does steps 1 and 3 (`KinematicBody` here; the physics body in
`bvphys.sim.physics`); `closed_move` joins them around a controller into a
`Move`, the fused form the sde backend's eqs. (3)-(5) have too; `block` runs
steps with `account`. The Gymnasium environments run the same pieces with their
agent at the action seam (`bvphys.envs.core`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from bvphys.model import tree
from bvphys.model.drive import unicycle_step
from bvphys.model.protocol import checked_wheels
from bvphys.model.sensors import noisy_readings
from bvphys.model.world import World, still_on
from bvphys.sim.episodes import step_reward
from bvphys.sim.state import SimState

if TYPE_CHECKING:
    from bvphys.kernels import Record

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: ``move(poses (B, 3), eps (B, 2), ctrl_state, space) -> (new poses, readings (B, 2),
#: wheels (B, 2), new ctrl_state)``: one control step of a model, before the accounting.
Move = Callable[
    [FloatArray, FloatArray, Any, Any],
    tuple[FloatArray, FloatArray, FloatArray, Any],
]


class Body(Protocol):
    """What a body does in the loop: its readings and its motion."""

    def sense(self, poses: FloatArray, space: Any, eps: FloatArray) -> FloatArray:
        """The noisy readings ``(B, 2)`` at poses ``(B, 3)`` with normals ``eps (B, 2)``."""
        ...

    def move(self, poses: FloatArray, space: Any, wheels: FloatArray) -> FloatArray:
        """The poses ``(B, 3)`` one step ``h`` after turning ``wheels (B, 2)``."""
        ...


class KinematicBody:
    """Noisy sensors on a unicycle (MODEL.md): readings ``S(x_i) + sigma(S) eps_i /
    sqrt(h)``, the explicit Euler step of ``v = (v_l + v_r) / 2``, ``omega = (v_r - v_l)
    / d``."""

    def __init__(self, world: World, sigma: FloatArray | float, h: float) -> None:
        self.world, self.sigma, self.h = world, sigma, h

    def sense(self, poses: FloatArray, space: Any, eps: FloatArray) -> FloatArray:
        w = self.world
        return noisy_readings(w.stimulus, w.vehicle, w.noise, self.sigma, poses, eps, self.h)

    def move(self, poses: FloatArray, space: Any, wheels: FloatArray) -> FloatArray:
        return unicycle_step(poses, wheels, self.world.vehicle.wheelbase, self.h)


def closed_move(body: Body, actor: Any, world: World, h: float) -> Move:
    """The loop's step of ``actor`` on ``body``: sense, act, clip, move."""
    clip = world.vehicle.clip

    def move(
        poses: FloatArray, eps: FloatArray, ctrl_state: Any, space: Any
    ) -> tuple[FloatArray, FloatArray, FloatArray, Any]:
        readings = body.sense(poses, space, eps)
        commands, ctrl_state = actor.act(ctrl_state, readings, h)
        wheels = clip(checked_wheels(commands, poses.shape[0], actor))
        return body.move(poses, space, wheels), readings, wheels, ctrl_state

    return move


def tally(
    world: World,
    h: float,
    terminate: bool,
    moving_only: bool,
    poses: FloatArray,
    alive: BoolArray,
    lost: BoolArray,
    returns: FloatArray,
    ctrl_state: Any,
    new: FloatArray,
    readings: FloatArray,
    wheels: FloatArray,
    new_ctrl_state: Any,
) -> tuple[FloatArray, BoolArray, BoolArray, FloatArray, Any]:
    """The accounting of one step from ``poses (B, 3)`` to ``new`` with ``readings`` and
    ``wheels (B, 2)``: eq. (11)'s reward while alive, stopped vehicles (``terminate``)
    kept where they were with their state, the loss criterion. Returns the new ``(poses,
    alive, lost, returns, controller state)``."""
    earned = step_reward(readings, wheels, h, moving_only)
    returns = returns + np.where(alive, earned, 0)
    if terminate:
        new = tree.where(alive, new, poses)
        if new_ctrl_state is not None and ctrl_state is not None:
            new_ctrl_state = tree.where(alive, new_ctrl_state, ctrl_state)
    ok = still_on(world, new)
    return new, alive & ok, lost | ~ok, returns, new_ctrl_state


def account(
    world: World,
    h: float,
    terminate: bool,
    moving_only: bool,
    state: SimState,
    new: FloatArray,
    readings: FloatArray,
    wheels: FloatArray,
    ctrl_state: Any,
) -> SimState:
    """``state`` after one step (`tally`) to poses ``new (B, 3)`` with ``readings``
    and ``wheels`` ``(B, 2)`` and the controller's new state; ``steps`` advanced by one."""
    st = state
    poses, alive, lost, returns, cs = tally(
        world, h, terminate, moving_only, st.poses, st.alive, st.lost, st.returns,
        st.ctrl_state, new, readings, wheels, ctrl_state,
    )  # fmt: skip
    return replace(
        st, poses=poses, alive=alive, lost=lost, returns=returns, ctrl_state=cs, steps=st.steps + 1
    )


def block(
    world: World,
    h: float,
    terminate: bool,
    moving_only: bool,
    state: SimState,
    eps: FloatArray,
    move: Move,
    record: Record | None = None,
) -> SimState:
    """``eps.shape[0]`` steps of ``move`` with `tally`, each written to ``record``
    if given; ``eps (nb, B, 2)`` the block's step noise. A stopped vehicle keeps its
    state: with ``terminate`` the step is handed a copy of the controller's state (a
    compiled twin updates its own in place, `bvphys.kernels.seeker`)."""
    poses, alive, lost, returns = state.poses, state.alive, state.lost, state.returns
    cs, space = state.ctrl_state, state.space
    for j in range(eps.shape[0]):
        given = tree.copy(cs) if terminate and cs is not None else cs
        new, readings, wheels, after = move(poses, eps[j], given, space)
        poses, alive, lost, returns, cs = tally(
            world, h, terminate, moving_only, poses, alive, lost, returns, cs,
            new, readings, wheels, after,
        )  # fmt: skip
        if record is not None:
            record.poses[j] = poses
            record.readings[j] = readings
            record.wheels[j] = wheels
            record.alive[j] = alive
    return replace(
        state,
        poses=poses,
        alive=alive,
        lost=lost,
        returns=returns,
        ctrl_state=cs,
        steps=state.steps + eps.shape[0],
    )

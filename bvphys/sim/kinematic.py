"""The kinematic backend: noisy sensors driving a unicycle (the plain reference).

One explicit Euler step of length ``h`` (MODEL.md):

- `readings` (formula ``s_i = S(x_i) + sigma(S(x_i)) eps_i / sqrt(h)``): stimulus
- `wheels` (formula ``v_i = max(F(s_i), 0)``): speed
- `forward` (formula ``v = (v_l + v_r) / 2``): speed
- `turn rate` (formula ``omega = (v_r - v_l) / d``): rad/time
- `update` (formula ``x += v cos(theta) h``, ``y += v sin(theta) h``, ``theta += omega h``):

With the source on the left, ``s_l > s_r`` so ``v_l < v_r`` and ``omega > 0``: the
vehicle turns left, towards it (vehicle 3a, positive taxis).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.model.protocol import Controller, checked_wheels
from bvphys.model.sensors import noisy_readings
from bvphys.model.world import World

FloatArray = NDArray[np.float64]


def sense_and_act(
    world: World,
    controller: Controller,
    sigma: FloatArray | float,
    poses: FloatArray,
    eps: FloatArray,
    h: float,
    ctrl_state: Any,
) -> tuple[FloatArray, FloatArray, Any]:
    """The first half of every model's step: the noisy readings ``(B, 2)`` at poses ``(B,
    3)`` with standard normals ``eps (B, 2)`` (eqs. 1-2), and the controller's commands
    ``(B, 2)`` (before the body clips them) and new state (its ``act``)."""
    readings = noisy_readings(world.stimulus, world.vehicle, world.noise, sigma, poses, eps, h)
    commands, ctrl_state = controller.act(ctrl_state, readings, h)
    return readings, checked_wheels(commands, poses.shape[0], controller), ctrl_state


def kinematic_step(
    world: World,
    controller: Controller,
    sigma: FloatArray | float,
    poses: FloatArray,
    eps: FloatArray,
    h: float,
    ctrl_state: Any = None,
) -> tuple[FloatArray, FloatArray, FloatArray, Any]:
    """Advance poses ``(B, 3)`` by one step with standard normals ``eps (B, 2)``: the
    loop's step on the kinematic body (`bvphys.sim.loop.closed_move`).

    Returns ``(new_poses (B, 3), readings (B, 2), wheel_speeds (B, 2), ctrl_state)``;
    column 0 is the left sensor / wheel, column 1 the right one. The controller acts on
    this step's readings with its state (a filtered controller's wheels are ``max(F(s~_i),
    0)`` of the filtered readings ``s~ = s~ + K (s - s~)``); the raw readings are
    returned.
    """
    from bvphys.sim.loop import KinematicBody, closed_move

    move = closed_move(KinematicBody(world, sigma, h), controller, world, h)
    return move(poses, eps, ctrl_state, None)

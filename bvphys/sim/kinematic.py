"""The kinematic backend: noisy sensors driving a unicycle (the plain reference).

One explicit Euler step of length ``h`` (MODEL.md):

==========  ===============================================  =========
quantity    formula                                          units
==========  ===============================================  =========
readings    ``s_i = S(x_i) + sigma(S(x_i)) eps_i / sqrt(h)``  stimulus
wheels      ``v_i = max(F(s_i), 0)``                          speed
forward     ``v = (v_l + v_r) / 2``                          speed
turn rate   ``omega = (v_r - v_l) / d``                      rad/time
update      ``x += v cos(theta) h``, ``y += v sin(theta) h``,
            ``theta += omega h``
==========  ===============================================  =========

With the source on the left, ``s_l > s_r`` so ``v_l < v_r`` and ``omega > 0``: the
vehicle turns left, towards it (vehicle 3a, positive taxis).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from bvphys.model.classes import AnyController
from bvphys.model.drive import unicycle_step
from bvphys.model.sensors import noisy_readings
from bvphys.model.world import World

FloatArray = NDArray[np.float64]


def sense_and_act(
    world: World,
    controller: AnyController,
    sigma: FloatArray | float,
    poses: FloatArray,
    eps: FloatArray,
    h: float,
    memory: FloatArray | None,
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """The first half of every model's step: the noisy readings ``(B, 2)`` at poses ``(B,
    3)`` with standard normals ``eps (B, 2)`` (eqs. 1-2), and the controller's commands
    ``(B, 2)`` (before the body clips them) and new memory
    (:meth:`~bvphys.model.controllers.Connection.act`)."""
    readings = noisy_readings(world.stimulus, world.vehicle, world.noise, sigma, poses, eps, h)
    commands, memory = controller.act(memory, readings, h)
    return readings, commands, memory


def kinematic_step(
    world: World,
    controller: AnyController,
    sigma: FloatArray | float,
    poses: FloatArray,
    eps: FloatArray,
    h: float,
    memory: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
    """Advance poses ``(B, 3)`` by one step with standard normals ``eps (B, 2)``.

    Returns ``(new_poses (B, 3), readings (B, 2), wheel_speeds (B, 2), memory)``; column
    0 is the left sensor / wheel, column 1 the right one. The controller acts on this
    step's readings with its ``memory`` (:meth:`~bvphys.model.controllers.Connection.act`:
    a filtered controller's wheels are ``max(F(s~_i), 0)`` of the filtered readings
    ``s~ = s~ + K (s - s~)``); the raw readings are returned.
    """
    veh = world.vehicle
    readings, commands, memory = sense_and_act(world, controller, sigma, poses, eps, h, memory)
    wheels = veh.clip(commands)
    return unicycle_step(poses, wheels, veh.wheelbase, h), readings, wheels, memory

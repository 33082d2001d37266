"""The ``sde`` backend: Euler–Maruyama for the closed-loop SDE of eqs. (3)-(5).

`em_step` / `euler_maruyama` integrate any ``dy = f dt + G dW`` given as
batch-first coefficients ``f (B, D)``, ``G (B, D, M)`` (torchsde's convention);
`sde_step` is one step of the vehicle's SDE with the coefficients of
`bvphys.model.sde.vehicle_coefficients` and ``dW = sqrt(h) eps``.

With a sensor filter (beyond the paper) the closed loop is the 5-D SDE of the pose and
the two filtered readings ``q_i``:

    dx = v cos(theta) dt,  dy = v sin(theta) dt,  dtheta = omega dt,
    dq_i = (S(x_i) - q_i) / tau dt + sigma g(S(x_i)) / tau dW_i,

with ``v, omega`` from ``F(q_l), F(q_r)``: the pose is noise-free, the readings are
Ornstein-Uhlenbeck processes driven by the field. `sde_vehicle_step` integrates it
by Lie splitting: the Euler-Maruyama step of the q-equations (which is exactly the
filter's recursion with ``K = h / tau`` and the step's readings, ``dW = sqrt(h) eps``),
then the Euler step of the pose with the new ``q``. The split is first order, like
Euler-Maruyama, and shares every draw with the kinematic backend.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.model.drive import unicycle_step
from bvphys.model.filters import FilterState
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.protocol import ConnectionFunction
from bvphys.model.sde import no_backward, vehicle_coefficients
from bvphys.model.stimulus import Stimulus
from bvphys.model.world import World
from bvphys.sim.kinematic import sense_and_act

FloatArray = NDArray[np.float64]

#: ``coefficients(t, y) -> (f (B, D), G (B, D, M))``.
Coefficients = Callable[[float, FloatArray], tuple[FloatArray, FloatArray]]
#: ``constrain(y, dy) -> dy``: an optional projection of the increment.
Constrain = Callable[[FloatArray, FloatArray], FloatArray]


def em_step(
    y: FloatArray,
    f: FloatArray,
    G: FloatArray,
    dW: FloatArray,
    h: float,
    constrain: Constrain | None = None,
) -> FloatArray:
    """One Euler–Maruyama step: ``y + f h + G dW`` (then ``constrain``)."""
    dy = f * h + np.einsum("bdm,bm->bd", G, dW)
    if constrain is not None:
        dy = constrain(y, dy)
    return y + dy


def euler_maruyama(
    coefficients: Coefficients,
    y0: FloatArray,
    h: float,
    n_steps: int,
    rng: np.random.Generator,
    constrain: Constrain | None = None,
) -> FloatArray:
    """Integrate ``dy = f(t, y) dt + G(t, y) dW`` from ``y0 (B, D)``.

    ``dW = sqrt(h) * eps`` with ``eps`` drawn from ``rng`` as ``(B, M)`` per step.
    Returns the batch-first path ``(T+1, B, D)``, ``T = n_steps``.
    """
    y = np.array(y0, dtype=float)
    out = np.empty((n_steps + 1,) + y.shape)
    out[0] = y
    sqrt_h = np.sqrt(h)
    for k in range(n_steps):
        f, G = coefficients(k * h, y)
        y = em_step(y, f, G, sqrt_h * rng.standard_normal((y.shape[0], G.shape[-1])), h, constrain)
        out[k + 1] = y
    return out


def sde_step(
    stimulus: Stimulus,
    controller: ConnectionFunction,
    vehicle: VehicleParams,
    noise: NoiseParams,
    sigma: FloatArray | float,
    poses: FloatArray,
    eps: FloatArray,
    h: float,
) -> FloatArray:
    """One Euler–Maruyama step of eq. (5) with ``dW = sqrt(h) eps``; returns ``(B, 3)``."""
    f, G = vehicle_coefficients(stimulus, controller, vehicle, noise, sigma, poses)
    return em_step(poses, f, G, np.sqrt(h) * eps, h, no_backward if vehicle.clip_wheels else None)


def sde_vehicle_step(
    world: World,
    controller: Any,
    sigma: FloatArray | float,
    poses: FloatArray,
    eps: FloatArray,
    h: float,
    ctrl_state: FilterState | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, FilterState | None]:
    """One step of the sde backend from poses ``(B, 3)`` with standard normals ``eps (B,
    2)``: ``(new poses (B, 3), readings (B, 2), wheels (B, 2), ctrl_state)``.

    Without a filter's state it is `sde_step` (eq. 5; the wheels returned are the
    clipped ``F`` of the step's readings, for the reward). With one it is the split step
    of the 5-D SDE (module docstring): the q-equations' Euler-Maruyama step is the
    filter's recursion on the step's readings ``S + sigma g eps / sqrt(h)`` (the
    controller's ``act``), then the Euler step of the pose with the commands ``F(q)``;
    without backward motion (``clip_wheels``) the forward displacement is clipped at 0,
    as in eq. (5)'s backend, not each wheel."""
    veh = world.vehicle
    readings, commands, new_state = sense_and_act(
        world, controller, sigma, poses, eps, h, ctrl_state
    )
    if ctrl_state is None:
        new = sde_step(world.stimulus, controller, veh, world.noise, sigma, poses, eps, h)
        return new, readings, veh.clip(commands), None
    new = unicycle_step(poses, commands, veh.wheelbase, h)
    if veh.clip_wheels:
        new = poses + no_backward(poses, new - poses)
    return new, readings, commands, new_state

"""The physics backend's free bodies, compiled: our wheel forces and pymunk's integrator.

A vehicle with no shape (a world without obstacles, outside a colliding swarm) touches
nothing: in pymunk its sub-step is the drive servo and lateral friction of
`bvphys.sim.physics` (`bvphys.kernels.scalar.servo_forces`, the one source of the
forces `wheel_forces` computes for pymunk) and then Chipmunk's semi-implicit Euler step, which
`cpSpaceStep` runs as positions first, with the velocities the step starts with
(``p + (v + v_bias) dt``, ``a + (w + w_bias) dt``, the biases zero for a body without
contacts), then velocities (``v damping + (g + f m_inv) dt``, ``w damping + t i_inv
dt``, here ``damping = 1`` and ``g = 0``). `free_substeps` writes exactly those
expressions (no fused multiply-add: numba does not contract without fastmath), so a
run on it is pymunk's, bit for bit (tested against the pymunk backend); it runs a whole
control step's sub-steps for every vehicle in one call instead of four pymunk calls per
sub-step.
"""

from __future__ import annotations

import math
from typing import Any

from numba import njit

from bvphys.kernels.scalar import servo_forces


def free_substeps(
    st: Any,
    v_cmd: Any,
    half_d: float,
    k: float,
    k_lat: float,
    max_drive: float,
    friction_limit: float,
    m_inv: float,
    i_inv: float,
    dt: float,
    substeps: int,
) -> None:
    """Advance the state ``st (B, 6)`` = x, y, theta, vx, vy, omega in place by
    ``substeps`` sub-steps of ``dt`` with commanded wheel speeds ``v_cmd (B, 2)``."""
    damping = 1.0
    gx = 0.0
    bias = 0.0
    for b in range(st.shape[0]):
        x, y, th = st[b, 0], st[b, 1], st[b, 2]
        vx, vy, om = st[b, 3], st[b, 4], st[b, 5]
        for _ in range(substeps):
            c = math.cos(th)
            s = math.sin(th)
            fx, fy, tq = servo_forces(
                c, s, vx, vy, om, v_cmd[b, 0], v_cmd[b, 1], half_d, k, k_lat, max_drive,
                friction_limit,
            )  # fmt: skip
            x = x + (vx + bias) * dt
            y = y + (vy + bias) * dt
            th = th + (om + bias) * dt
            vx = vx * damping + (gx + fx * m_inv) * dt
            vy = vy * damping + (gx + fy * m_inv) * dt
            om = om * damping + tq * i_inv * dt
        st[b, 0], st[b, 1], st[b, 2] = x, y, th
        st[b, 3], st[b, 4], st[b, 5] = vx, vy, om


free_substeps = njit(cache=True)(free_substeps)

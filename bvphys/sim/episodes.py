"""Episodes: where they start, what a step earns, when a vehicle is lost.

One source for the trainer, the simulator and the Gymnasium environments:

* `start_poses` — the training starts of Section II-A: positions uniform in a
  square (or on a ring) *around the stimulus' primary centre*, headings uniform within
  ``theta_t +- spread`` of the direction ``theta_t`` from the vehicle to that centre.
* `step_reward` — eq. (11) for one step: ``(s_l + s_r) h`` of the noisy readings,
  counted only while the vehicle moves forward (``v_l + v_r > 0``) unless told otherwise.
* `heading_ok` (re-exported from `bvphys.model.world`) — the loss criterion.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from bvphys.model.seeding import RNGLike, as_generator
from bvphys.model.world import World, heading_ok

FloatArray = NDArray[np.float64]

__all__ = ["heading_ok", "start_poses", "start_poses_from", "step_reward"]


def start_poses(
    rng: RNGLike,
    n: int,
    world: World,
    *,
    half_width: float = 3.0,
    ring: tuple[float, float] | None = None,
    heading_spread: float = math.pi / 2,
) -> FloatArray:
    """``(n, 3)`` random start poses ``(x, y, theta)`` around ``world.centre``.

    Positions are uniform in the square ``centre + [-half_width, half_width]^2``, or,
    with ``ring = (r_min, r_max)``, uniform in area on the ring ``r_min <= |x - centre|
    <= r_max`` (length units). Headings are uniform in ``theta_t +- heading_spread``
    (radians), ``theta_t`` pointing from the start to the centre. Draws: ``(n, 2)``
    uniforms for the positions (the square's x, y; the ring's radius, then its angle,
    ``(n,)`` each), then ``(n,)`` for the headings, from ``rng`` (a Generator, or
    anything ``np.random.default_rng`` takes), mapped by `start_poses_from`.
    """
    rng = as_generator(rng)
    if ring is None:
        u = rng.random((n, 2))
    else:
        u = np.column_stack([rng.random(n), rng.random(n)])
    u = np.column_stack([u, rng.random(n)])
    return start_poses_from(
        u, world, half_width=half_width, ring=ring, heading_spread=heading_spread
    )


def start_poses_from(
    u: FloatArray,
    world: World,
    *,
    half_width: float = 3.0,
    ring: tuple[float, float] | None = None,
    heading_spread: float = math.pi / 2,
) -> FloatArray:
    """`start_poses` from uniforms ``u (n, 3)`` in ``[0, 1)`` (the position's two,
    the heading's one): each coordinate is ``low + (high - low) u``, as numpy's
    ``Generator.uniform`` maps its draws (so the two agree bit for bit); the
    environments map their counter-based uniforms through it too."""
    cx, cy = world.centre
    if ring is None:
        lo, span = -half_width, half_width - -half_width
        dx, dy = lo + span * u[:, 0], lo + span * u[:, 1]
    else:
        r2_lo, r2_span = ring[0] ** 2, ring[1] ** 2 - ring[0] ** 2
        r = np.sqrt(r2_lo + r2_span * u[:, 0])
        phi = -np.pi + (np.pi - -np.pi) * u[:, 1]
        dx, dy = r * np.cos(phi), r * np.sin(phi)
    x, y = dx + cx, dy + cy
    theta_t = np.arctan2(-(y - cy), -(x - cx))
    theta = theta_t + (-heading_spread + (heading_spread - -heading_spread) * u[:, 2])
    return np.column_stack([x, y, theta])


def step_reward(
    readings: FloatArray, wheels: FloatArray, h: float, moving_only: bool = True
) -> FloatArray:
    """Eq. (11) for one step of B vehicles: ``(s_l + s_r) h`` from the noisy readings
    ``(B, 2)``, zero where the wheel speeds ``(B, 2)`` do not move the vehicle forward
    (``v_l + v_r <= 0``) when ``moving_only``. Returns ``(B,)`` (stimulus x time)."""
    earned = (readings[:, 0] + readings[:, 1]) * h
    if not moving_only:
        return earned
    return np.where(wheels[:, 0] + wheels[:, 1] > 0.0, earned, 0.0)

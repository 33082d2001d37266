"""Episodes: where they start, what a step earns, when a vehicle is lost.

One source for the trainer, the simulator and the Gymnasium environments:

* :func:`start_poses` — the training starts of Section II-A: positions uniform in a
  square (or on a ring) *around the stimulus' primary centre*, headings uniform within
  ``theta_t +- spread`` of the direction ``theta_t`` from the vehicle to that centre.
* :func:`step_reward` — eq. (11) for one step: ``(s_l + s_r) h`` of the noisy readings,
  counted only while the vehicle moves forward (``v_l + v_r > 0``) unless told otherwise.
* :func:`heading_ok` (re-exported from :mod:`bvphys.model.world`) — the loss criterion.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from bvphys.model.seeding import RNGLike, as_generator
from bvphys.model.world import World, heading_ok

FloatArray = NDArray[np.float64]

__all__ = ["heading_ok", "start_poses", "step_reward"]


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
    (radians), ``theta_t`` pointing from the start to the centre. Draws: the positions
    ``(n, 2)`` (or radius then angle), then the heading offsets ``(n,)``, from ``rng``
    (a Generator, or anything ``np.random.default_rng`` takes).
    """
    rng = as_generator(rng)
    cx, cy = world.centre
    if ring is None:
        xy = rng.uniform(-half_width, half_width, size=(n, 2))
    else:
        r = np.sqrt(rng.uniform(ring[0] ** 2, ring[1] ** 2, size=n))
        phi = rng.uniform(-np.pi, np.pi, size=n)
        xy = np.column_stack([r * np.cos(phi), r * np.sin(phi)])
    x, y = xy[:, 0] + cx, xy[:, 1] + cy
    theta_t = np.arctan2(-(y - cy), -(x - cx))
    theta = theta_t + rng.uniform(-heading_spread, heading_spread, size=n)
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

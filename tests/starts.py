"""A :class:`~bvphys.model.protocol.Start` for tests that start a controller by hand."""

from __future__ import annotations

import numpy as np

from bvphys.model.params import NoiseParams
from bvphys.model.protocol import Start
from bvphys.model.sensors import true_readings
from bvphys.model.world import World


def start_at(
    poses: np.ndarray,
    sigma: float | np.ndarray = 0.0,
    h: float = 0.05,
    world: World | None = None,
    readings: np.ndarray | None = None,
    settle: np.ndarray | None = None,
    noise: NoiseParams | None = None,
) -> Start:
    """What B vehicles at ``poses (B, 3)`` know at their start: the true readings there
    (also the first readings unless ``readings`` is given), ``sigma``, the world's noise
    form, and ``settle`` (default zeros) as the settling draw."""
    w = world or World()
    p = np.atleast_2d(np.asarray(poses, dtype=np.float64))
    b = p.shape[0]
    true = true_readings(w.stimulus, p, w.vehicle.delta)
    first = true if readings is None else readings
    eps = np.zeros((b, 2)) if settle is None else settle
    return Start(
        first,
        true,
        p,
        np.broadcast_to(np.asarray(sigma, float), (b,)).copy(),
        noise or w.noise,
        h,
        lambda: eps,
    )

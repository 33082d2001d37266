"""Codes the compiled kernels use to tell controller forms apart (one definition): the
kernels' dispatch on the controller class, and the condition an RBF must meet to run
compiled."""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from bvphys.model.controllers import LinearController, RBFBatch, RBFController

#: ``F(s) = a (s0 - s)``.
LINE = 0
#: The RBF network of eq. (6) with equally spaced centres.
RBF = 1

#: The classes whose whole closed loop the block kernels compile, by their exact class (a
#: subclass may change F, so it runs on the numpy engine).
FORMS: dict[type, int] = {LinearController: LINE, RBFController: RBF, RBFBatch: RBF}


def form_of(controller: Any) -> int | None:
    """LINE or RBF for a controller the block kernels can run (ipsilateral, an RBF with
    uniform centres), else None."""
    form = FORMS.get(type(controller))
    if form is None or controller.wiring != "ipsilateral":
        return None
    if form == RBF and uniform_spacing(controller.centres) is None:
        return None
    return form


@functools.lru_cache(maxsize=256)
def uniform_spacing(centres: tuple[float, ...]) -> float | None:
    """The spacing of ``centres`` if they are at least two, increasing and evenly spaced
    (to 1e-12), else None: the kernels' condition on an RBF (cached: a trainer asks
    it for the same centres every iteration)."""
    c = np.asarray(centres, dtype=np.float64)
    if c.size < 2:
        return None
    d = np.diff(c)
    if not np.allclose(d, d[0], rtol=1e-12, atol=1e-12) or d[0] <= 0:
        return None
    return float(d[0])

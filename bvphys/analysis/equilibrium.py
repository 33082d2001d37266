"""Equilibrium analysis of a learnt connection function (Fig. 2).

The vehicle comes to rest where its wheels stop: at the first stimulus value, going up
from far away (low s), where ``F(s) = 0``. `equilibrium` scans ``[s_lo, s_hi]`` for
the first sign change from positive to non-positive, refines the zero by
Newton–Raphson from the bracket's midpoint (the paper's method), and falls back to
Brent's method (`scipy.optimize.brentq`) if a Newton step leaves the bracket or
stalls. When F has no zero in range the result says so (``method = "none"``) and
``s`` is None.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bvphys.model.protocol import ConnectionFunction


@dataclass(frozen=True)
class Equilibrium:
    """The zero of F: ``s`` (stimulus units, or None), how it was found, Newton iterations."""

    s: float | None
    method: str
    iterations: int = 0


def equilibrium(
    controller: ConnectionFunction,
    s_lo: float = 0.0,
    s_hi: float = 6.0,
    grid: int = 601,
    tol: float = 1e-12,
    max_iter: int = 50,
) -> Equilibrium:
    """The first zero crossing of ``F`` in ``[s_lo, s_hi]`` (see the module docstring)."""
    s = np.linspace(s_lo, s_hi, grid)
    f = controller.F(s)
    idx = np.flatnonzero(f <= 0.0)
    if idx.size == 0:
        return Equilibrium(None, "none")
    i = int(idx[0])
    if i == 0:
        return Equilibrium(float(s[0]), "boundary")
    a, b = float(s[i - 1]), float(s[i])
    if f[i] == 0.0:
        return Equilibrium(b, "exact")
    x = 0.5 * (a + b)
    for it in range(1, max_iter + 1):
        fx = float(controller.F(np.array(x)))
        dfx = float(controller.dF(np.array(x)))
        if dfx == 0.0 or not np.isfinite(dfx):
            break
        step = fx / dfx
        x_new = x - step
        if not a <= x_new <= b:
            break
        if abs(x_new - x) < tol * max(1.0, abs(x)):
            return Equilibrium(x_new, "newton", it)
        x = x_new
    from scipy.optimize import brentq  # lazily: scipy.optimize costs ~0.25 s at import

    return Equilibrium(
        float(brentq(lambda v: float(controller.F(np.array(v))), a, b, xtol=tol)), "bracket"
    )

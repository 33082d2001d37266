"""The Bayesian seeker's step, compiled: the posterior update is the ladder's hot loop.

`CompiledSeeker` wraps a `bvphys.model.seeker.BayesSeeker` and has its
``init_start`` / ``act``; ``act`` runs `_step` over the batch (numba, one vehicle
after another, the G hypotheses of each vectorised). It computes what the numpy
reference computes, in the same order per hypothesis (held to it at 1e-9 in
``tests/kernels/test_seeker_kernel.py``); the sums over hypotheses are in another order
(numpy sums pairwise), which moves the result by rounding only.

Per vehicle, four passes over the G hypotheses: the log-likelihood update (the field of
each hypothesis by `bvphys.kernels.scalar.stim1`, a division per sensor; the
reading variance's log only where the noise is not constant), the
maximum, the shift and ``e^L`` (`bvphys.kernels.vecmath.vexp`; 0 below e^-700, so
that no subnormal number slows the sums), the five weighted sums. The maximum and the
sums are reductions, compiled with reassociation allowed (so that LLVM vectorises
them); the passes with ``vexp`` keep IEEE order (its rounding trick needs it).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from bvphys.kernels.scalar import stim1
from bvphys.kernels.vecmath import NO_NRT, vexp
from bvphys.model.seeker import BayesSeeker, SeekerState

FloatArray = NDArray[np.float64]
#: log weight below which a hypothesis' weight is 0 (e^-700 ~ 1e-304, still normal)
CUTOFF = -700.0

_FAST = {**NO_NRT, "fastmath": {"contract", "reassoc", "nsz", "arcp"}}


def _update(
    row: Any, gx: Any, gy: Any, par: Any, pts: Any, sl: float, sr: float, h: float
) -> None:  # pragma: no cover - compiled
    """``row += log likelihood`` of readings ``sl, sr`` at sensors ``pts``, in place
    (one array: two that alias would fail LLVM's overlap check and run scalar), with
    each reading's variance that of the hypothesis' own prediction (and its log)."""
    g0, eta, a11, a12, a22, nc0, nc1 = par[0], par[1], par[2], par[3], par[4], par[5], par[6]
    s2h, msd2 = par[7] * par[7] / h, par[8]
    xl, yl, xr, yr = pts[0], pts[1], pts[2], pts[3]
    for g in range(gx.shape[0]):
        pl = stim1(xl, yl, gx[g], gy[g], g0, eta, a11, a12, a22)
        pr = stim1(xr, yr, gx[g], gy[g], g0, eta, a11, a12, a22)
        ul = nc0 + nc1 * pl
        ur = nc0 + nc1 * pr
        vl = ul * ul * s2h + msd2
        vr = ur * ur * s2h + msd2
        el = sl - pl
        er = sr - pr
        row[g] -= 0.5 * (el * el / vl + math.log(vl)) + 0.5 * (er * er / vr + math.log(vr))


_update = njit(**NO_NRT)(_update)


def _max(v: Any) -> float:  # pragma: no cover - compiled
    """``max(v)``, four running maxima (so that the loop vectorises)."""
    m0 = m1 = m2 = m3 = -np.inf
    n = v.shape[0] // 4
    for j in range(n):
        a, b, c, d = v[4 * j], v[4 * j + 1], v[4 * j + 2], v[4 * j + 3]
        m0 = a if a > m0 else m0
        m1 = b if b > m1 else m1
        m2 = c if c > m2 else m2
        m3 = d if d > m3 else m3
    m = max(max(m0, m1), max(m2, m3))
    for g in range(4 * n, v.shape[0]):
        m = v[g] if v[g] > m else m
    return m


_max = njit(**_FAST)(_max)


def _update_constant(
    row: Any, gx: Any, gy: Any, par: Any, pts: Any, sl: float, sr: float, h: float
) -> None:  # pragma: no cover - compiled
    """`_update` where the noise is constant (one variance for every hypothesis,
    so its log is a constant the shift to a maximum of 0 removes)."""
    g0, eta, a11, a12, a22 = par[0], par[1], par[2], par[3], par[4]
    u = par[5] * par[7]
    inv = 0.5 / (u * u / h + par[8])
    xl, yl, xr, yr = pts[0], pts[1], pts[2], pts[3]
    for g in range(gx.shape[0]):
        el = sl - stim1(xl, yl, gx[g], gy[g], g0, eta, a11, a12, a22)
        er = sr - stim1(xr, yr, gx[g], gy[g], g0, eta, a11, a12, a22)
        row[g] = row[g] - inv * (el * el + er * er)


_update_constant = njit(**NO_NRT)(_update_constant)


def _shift_exp(v: Any, top: float, w: Any) -> None:  # pragma: no cover - compiled
    """``v -= top``, ``w = e^v``, and 0 below `CUTOFF` (a weight under 1e-304:
    ``e^v`` times a coordinate would be subnormal, which the CPU computes some 100
    times slower; numpy's weight there differs from 0 by less than 1e-304 of a sum
    that is at least 1)."""
    for g in range(v.shape[0]):
        x = v[g] - top
        v[g] = x
        w[g] = vexp(x) if x > CUTOFF else 0.0


_shift_exp = njit(**NO_NRT)(_shift_exp)


def _sums(w: Any, gx: Any, gy: Any, out: Any) -> None:  # pragma: no cover - compiled
    s0 = 0.0
    sx = 0.0
    sy = 0.0
    sxx = 0.0
    syy = 0.0
    for g in range(w.shape[0]):
        a = w[g]
        s0 += a
        sx += a * gx[g]
        sy += a * gy[g]
        sxx += a * gx[g] * gx[g]
        syy += a * gy[g] * gy[g]
    out[0] = s0
    out[1] = sx
    out[2] = sy
    out[3] = sxx
    out[4] = syy


_sums = njit(**_FAST)(_sums)


def _step(
    pose: Any,
    sigma: Any,
    logpost: Any,
    readings: Any,
    h: float,
    gx: Any,
    gy: Any,
    par: Any,
    commands: Any,
    scratch: Any,
    lpar: Any,
    pts: Any,
    sums: Any,
) -> None:  # pragma: no cover - compiled
    """One step of every vehicle, the state's ``pose (B, 3)`` and ``logpost (B, G)``
    in place (see `BayesSeeker.act`; ``sigma (B,)`` read); ``par`` = (g0, eta,
    a11, a12, a22, nc0, nc1, delta, d, v_max, turn_gain, speed_gain, explore_sd,
    model_sd^2)."""
    half_delta = 0.5 * par[7]
    d, v_max, turn, speed_gain, explore = par[8], par[9], par[10], par[11], par[12]
    for i in range(9):
        lpar[i] = par[i]
    lpar[8] = par[13]
    for b in range(pose.shape[0]):
        x, y, th = pose[b, 0], pose[b, 1], pose[b, 2]
        lpar[7] = sigma[b]
        c, s = math.cos(th), math.sin(th)
        pts[0] = x - half_delta * s
        pts[1] = y + half_delta * c
        pts[2] = x + half_delta * s
        pts[3] = y - half_delta * c
        row = logpost[b]
        if lpar[6] == 0.0:
            _update_constant(row, gx, gy, lpar, pts, readings[b, 0], readings[b, 1], h)
        else:
            _update(row, gx, gy, lpar, pts, readings[b, 0], readings[b, 1], h)
        _shift_exp(row, _max(row), scratch)
        _sums(scratch, gx, gy, sums)
        mx = sums[1] / sums[0]
        my = sums[2] / sums[0]
        var = (sums[3] / sums[0] - mx * mx + sums[4] / sums[0] - my * my) / 2.0
        spread = math.sqrt(max(var, 0.0))
        dx, dy = mx - x, my - y
        err = math.atan2(dy, dx) - th
        err = math.atan2(math.sin(err), math.cos(err))
        v = v_max if spread > explore else min(v_max, speed_gain * math.hypot(dx, dy))
        v = v * max(math.cos(err), 0.0)
        half = 0.5 * turn * err * d
        vl = min(max(v - half, 0.0), v_max)
        vr = min(max(v + half, 0.0), v_max)
        commands[b, 0] = vl
        commands[b, 1] = vr
        fwd = 0.5 * (vl + vr)
        pose[b, 0] = x + fwd * c * h
        pose[b, 1] = y + fwd * s * h
        pose[b, 2] = th + (vr - vl) / d * h


_step = njit(**NO_NRT)(_step)


class CompiledSeeker:
    """The compiled twin of a `BayesSeeker`: the same ``init_start`` and an ``act``
    that runs `_step` (module docstring) on the state's own arrays, in place (a
    4000-vehicle posterior is 300 MB: a fresh array each step spends more time on memory
    traffic than on the arithmetic, and a copy doubles the run's memory). So the state
    it is handed is the one it returns, changed: the twin belongs to one run, whose loop
    passes each step's state on and never reads an older one (the loop copies the state
    of stopped vehicles first, `bvphys.sim.loop.block`). Anything else is the
    seeker's."""

    def __init__(self, seeker: BayesSeeker) -> None:
        self.seeker = seeker
        (a11, a12), (_, a22) = seeker.A
        nc0, nc1 = seeker.noise.coefficients
        self._par = np.array(
            [
                seeker.g0,
                seeker.eta,
                a11,
                a12,
                a22,
                nc0,
                nc1,
                seeker.delta,
                seeker.wheelbase,
                seeker.v_max,
                seeker.turn_gain,
                seeker.speed_gain,
                seeker.explore_sd,
                seeker.model_sd**2,
            ]
        )
        gx, gy = seeker.cells()
        self._gx, self._gy = np.ascontiguousarray(gx), np.ascontiguousarray(gy)
        self._scratch = np.empty(seeker.size)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.seeker, name)

    def init_start(self, start: Any) -> SeekerState:
        return self.seeker.init_start(start)

    def act(
        self, state: SeekerState, readings: FloatArray, h: float
    ) -> tuple[FloatArray, SeekerState]:
        """As `BayesSeeker.act`, compiled, the state's arrays updated in place."""
        own = _own(state)
        commands = np.empty((own.pose.shape[0], 2))
        _step(
            own.pose,
            own.sigma,
            own.log_posterior,
            np.ascontiguousarray(readings, dtype=np.float64),
            float(h),
            self._gx,
            self._gy,
            self._par,
            commands,
            self._scratch,
            np.empty(9),
            np.empty(4),
            np.empty(5),
        )
        return commands, own


def _own(state: SeekerState) -> SeekerState:
    """``state`` itself where its arrays are C-contiguous float64 (the kernel's layout),
    else a copy that is."""
    arrays = (state.pose, state.sigma, state.log_posterior)
    if all(a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable for a in arrays):
        return state
    return SeekerState(*(np.array(a, dtype=np.float64, order="C") for a in arrays))


def compiled_seeker(seeker: BayesSeeker) -> CompiledSeeker:
    """The compiled twin of ``seeker`` (the kernels' actor registry,
    `bvphys.kernels.twins`)."""
    return CompiledSeeker(seeker)

"""The recurrent vehicle's step, compiled (issue 36): the network of
`bvphys.model.recurrent`, vectorised over vehicles.

`CompiledRecurrent` wraps a `bvphys.model.recurrent.RecurrentController` (one set of
weights for every vehicle) or a `bvphys.model.recurrent.RecurrentBatch` (a row of
weights each: a CMA-ES generation as one run) and has its ``init`` / ``act``; ``act``
runs the compiled step (`STEPS`), which computes what `bvphys.model.recurrent.step`
computes on numpy arrays, term for term (the features, the GRU's gates, the gated
integrators with the feedback's carry, the speed and the turn), with its sums over units
in another order (numpy's matrix products block and pair them) and its tanh by
`bvphys.kernels.vecmath.vtanh` (2.5 eps absolute), which moves the result by rounding
only: held to the numpy reference at 1e-12 a step and 1e-9 a closed loop in
``tests/kernels/test_recurrent_kernel.py`` (and ``test_differential.py``).

The vehicles are the innermost loop everywhere (structure of arrays: the memory is
``(H, B)`` inside, seen as the reference's ``(B, H)`` from outside, `CHUNK` vehicles at
a time), so that LLVM turns each loop into AVX code: one weight (a network for all) or a
row of weights (one each, the weights ``(P, B)``) against a vector of vehicles. Every
step writes a fresh memory (``e``, ``q``, ``c``: a few numbers a vehicle), never the
state it was handed, so the loop may keep any earlier state. The flat parameter vector
is read through the block offsets of `bvphys.model.recurrent.layout` (the one source
of its order), passed in as an array. Speed: ``benchmarks/bench_recurrent.py``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.kernels.vecmath import FLAGS, NO_NRT, vtanh
from bvphys.model.recurrent import RecurrentBatch, RecurrentController, RecurrentState, layout

FloatArray = NDArray[np.float64]

#: The blocks of the flat parameter vector in `layout`'s order (the feedback's two last).
BLOCKS: tuple[str, ...] = ("wz", "uz", "bz", "wr", "ur", "br", "wn", "un", "bn")
BLOCKS += ("ga", "ca", "wv", "uv", "bv", "gk", "kk", "gr", "cr")


def offsets(hidden: int, odd: int, feedback: bool) -> NDArray[np.int64]:
    """``(18,)`` the start of each block of `BLOCKS` in the flat vector (`layout`); the
    feedback's blocks at the vector's end (never read) where there is no feedback."""
    at, start = 0, {}
    for name, shape in layout(hidden, odd, feedback):
        start[name] = at
        at += int(np.prod(shape))
    return np.array([start.get(name, at) for name in BLOCKS], dtype=np.int64)


#: Vehicles per chunk: the chunk's scratch rows and memory (``(12 + 2 H + 2 K) x
#: CHUNK`` doubles, 40 KiB at H = 8) stay in the L1/L2 caches while every unit's loop
#: passes over them.
CHUNK = 128
# Scratch rows (CHUNK slots each): the even features, the gradient, the last turn, the
# GRU's three gate sums and its candidate's recurrent sum (then the integrators' gate,
# turn-gain and carry sums), the turn rate and the speed's sum.
X0, X1, X2, X3, G, TURN, AZ, AR, AN, UN, OMEGA, PV = range(12)
ROWS = 12


def _sig(x: float) -> float:  # pragma: no cover - compiled
    """The logistic function as the reference writes it (overflow-free)."""
    return 0.5 * (1.0 + vtanh(0.5 * x))


_sig = njit(inline="always", **FLAGS)(_sig)


def _chunk(
    per_row: bool,
    fb: bool,
    w: Any,
    at: Any,
    dims: Any,
    par: Any,
    s: Any,
    e0: Any,
    q0: Any,
    c0: Any,
    h: float,
    b0: int,
    b1: int,
    sc: Any,
    commands: Any,
    e1: Any,
    q1: Any,
    c1: Any,
) -> None:  # pragma: no cover - compiled
    """Vehicles ``b0 <= b < b1`` (the arguments as `_variant`'s step's); ``per_row`` and ``fb``
    are constants of each compiled variant (`_variant`), so that the loops over
    vehicles, the innermost everywhere, are branch-free and vectorise: a weight is
    ``w[o, b]`` with a row of weights per vehicle, else ``w[o, 0]`` (hoisted)."""
    hh, kk = dims[0], dims[1]
    ni = 4 if fb else 2
    delta, wheelbase, v_top, v_max = par[0], par[1], par[2], par[3]
    o_wz, o_uz, o_bz, o_wr, o_ur, o_br = at[0], at[1], at[2], at[3], at[4], at[5]
    o_wn, o_un, o_bn, o_ga, o_ca, o_wv = at[6], at[7], at[8], at[9], at[10], at[11]
    o_uv, o_bv, o_gk, o_kk, o_gr, o_cr = at[12], at[13], at[14], at[15], at[16], at[17]
    for b in range(b0, b1):  # the features
        i = b - b0
        c = b if per_row else 0
        sl, sr = s[b, 0], s[b, 1]
        m = 0.5 * (sl + sr)
        g = (sl - sr) / delta
        tg = vtanh(0.25 * g)
        x0 = vtanh(0.5 * (m - 2.0))
        x1 = tg * tg
        sc[X0 * CHUNK + i] = x0
        sc[X1 * CHUNK + i] = x1
        sc[G * CHUNK + i] = g
        pv = w[o_bv, c] + w[o_uv, c] * x0 + w[o_uv + 1, c] * x1
        if fb:
            turned = (c0[1, b] - c0[0, b]) * (h / wheelbase)
            x2 = 0.5 * (c0[0, b] + c0[1, b]) / v_top
            x3 = tg * vtanh(turned)
            sc[X2 * CHUNK + i] = x2
            sc[X3 * CHUNK + i] = x3
            sc[TURN * CHUNK + i] = turned
            pv += w[o_uv + 2, c] * x2 + w[o_uv + 3, c] * x3
        sc[PV * CHUNK + i] = pv
        sc[OMEGA * CHUNK + i] = 0.0
    for j in range(hh):  # the GRU, unit j, from the old memory e0 alone
        oz, orr, on = o_wz + j * ni, o_wr + j * ni, o_wn + j * ni
        for b in range(b0, b1):
            i = b - b0
            c = b if per_row else 0
            x0, x1 = sc[X0 * CHUNK + i], sc[X1 * CHUNK + i]
            az = w[o_bz + j, c] + w[oz, c] * x0 + w[oz + 1, c] * x1
            ar = w[o_br + j, c] + w[orr, c] * x0 + w[orr + 1, c] * x1
            an = w[o_bn + j, c] + w[on, c] * x0 + w[on + 1, c] * x1
            if fb:
                x2, x3 = sc[X2 * CHUNK + i], sc[X3 * CHUNK + i]
                az += w[oz + 2, c] * x2 + w[oz + 3, c] * x3
                ar += w[orr + 2, c] * x2 + w[orr + 3, c] * x3
                an += w[on + 2, c] * x2 + w[on + 3, c] * x3
            sc[AZ * CHUNK + i] = az
            sc[AR * CHUNK + i] = ar
            sc[AN * CHUNK + i] = an
            sc[UN * CHUNK + i] = 0.0
        k4 = hh - hh % 4
        for k in range(0, k4, 4):  # four units of e0 a pass: a quarter of the scratch traffic
            uz, ur, un = o_uz + j * hh + k, o_ur + j * hh + k, o_un + j * hh + k
            for b in range(b0, b1):
                i = b - b0
                c = b if per_row else 0
                ea, eb, ec, ed = e0[k, b], e0[k + 1, b], e0[k + 2, b], e0[k + 3, b]
                sc[AZ * CHUNK + i] += (
                    w[uz, c] * ea + w[uz + 1, c] * eb + w[uz + 2, c] * ec + w[uz + 3, c] * ed
                )
                sc[AR * CHUNK + i] += (
                    w[ur, c] * ea + w[ur + 1, c] * eb + w[ur + 2, c] * ec + w[ur + 3, c] * ed
                )
                sc[UN * CHUNK + i] += (
                    w[un, c] * ea + w[un + 1, c] * eb + w[un + 2, c] * ec + w[un + 3, c] * ed
                )
        for k in range(k4, hh):
            uz, ur, un = o_uz + j * hh + k, o_ur + j * hh + k, o_un + j * hh + k
            for b in range(b0, b1):
                i = b - b0
                c = b if per_row else 0
                ek = e0[k, b]
                sc[AZ * CHUNK + i] += w[uz, c] * ek
                sc[AR * CHUNK + i] += w[ur, c] * ek
                sc[UN * CHUNK + i] += w[un, c] * ek
        for b in range(b0, b1):
            i = b - b0
            z = _sig(sc[AZ * CHUNK + i])
            r = _sig(sc[AR * CHUNK + i])
            n = vtanh(sc[AN * CHUNK + i] + r * sc[UN * CHUNK + i])
            e1[j, b] = (1.0 - z) * n + z * e0[j, b]
    for j in range(hh):  # the speed's sum over the new memory
        for b in range(b0, b1):
            sc[PV * CHUNK + b - b0] += w[o_wv + j, b if per_row else 0] * e1[j, b]
    for k in range(kk):  # integrator k: its gate, the turn gain and the carry on e1
        for b in range(b0, b1):
            i = b - b0
            c = b if per_row else 0
            sc[AZ * CHUNK + i] = w[o_ca + k, c]
            sc[AR * CHUNK + i] = w[o_kk + k, c]
            if fb:
                sc[AN * CHUNK + i] = w[o_cr + k, c]
        for j in range(hh):
            oa, ok, og = o_ga + k * hh + j, o_gk + k * hh + j, o_gr + k * hh + j
            for b in range(b0, b1):
                i = b - b0
                c = b if per_row else 0
                ej = e1[j, b]
                sc[AZ * CHUNK + i] += w[oa, c] * ej
                sc[AR * CHUNK + i] += w[ok, c] * ej
                if fb:
                    sc[AN * CHUNK + i] += w[og, c] * ej
        for b in range(b0, b1):
            i = b - b0
            a = _sig(sc[AZ * CHUNK + i])
            q = a * q0[k, b] + (1.0 - a) * sc[G * CHUNK + i]
            if fb:
                q = q + sc[AN * CHUNK + i] * sc[TURN * CHUNK + i]
            q1[k, b] = q
            sc[OMEGA * CHUNK + i] += sc[AR * CHUNK + i] * q
    for b in range(b0, b1):  # the wheels
        i = b - b0
        v = v_top * _sig(sc[PV * CHUNK + i])
        half = 0.5 * wheelbase * sc[OMEGA * CHUNK + i]
        vl = v - half
        vr = v + half
        commands[b, 0] = vl
        commands[b, 1] = vr
        if fb:
            c1[0, b] = min(max(vl, 0.0), v_max)
            c1[1, b] = min(max(vr, 0.0), v_max)


_chunk = njit(inline="always", **FLAGS)(_chunk)


def _chunks(
    per_row: bool, fb: bool, w: Any, at: Any, dims: Any, par: Any, s: Any, e0: Any,
    q0: Any, c0: Any, h: float, sc: Any, commands: Any, e1: Any, q1: Any, c1: Any,
) -> None:  # pragma: no cover - compiled  # fmt: skip
    """Every vehicle, `CHUNK` at a time."""
    n = s.shape[0]
    for b0 in range(0, n, CHUNK):
        b1 = min(b0 + CHUNK, n)
        _chunk(per_row, fb, w, at, dims, par, s, e0, q0, c0, h, b0, b1, sc,
               commands, e1, q1, c1)  # fmt: skip


_chunks = njit(inline="always", **FLAGS)(_chunks)


# One step of every vehicle, a compiled variant per (a row of weights each or one for
# all, feedback or not): readings ``s (B, 2)``; the memory, vehicles last (structure of
# arrays), ``e0 (H, B)``, ``q0 (K, B)``, ``c0 (2, B)`` (the last wheels; read with
# feedback only) to ``commands (B, 2)`` and the new memory ``e1``, ``q1``, ``c1``
# (written; ``c1`` with feedback only). ``w (P, R)``: column ``b`` vehicle ``b``'s
# weights (``R = B``), or column 0 every vehicle's; ``at`` the block offsets
# (`offsets`), ``dims`` = (H, K), ``par`` = (delta, wheelbase, v_top, v_max; inf for
# none), ``sc (ROWS * CHUNK,)`` scratch (row ``r`` from ``r * CHUNK``: rows a constant
# distance apart, which LLVM needs to vectorise the loops without a check per row).
def _variant(per_row: bool, fb: bool) -> Any:
    """The compiled step of one (a row of weights each, feedback) pair: the two flags
    closed over, constants to numba (cached apart: the closure's values are in numba's
    cache key), so that each variant's loops are branch-free."""

    def step(
        w: Any, at: Any, dims: Any, par: Any, s: Any, e0: Any, q0: Any, c0: Any,
        h: float, sc: Any, commands: Any, e1: Any, q1: Any, c1: Any,
    ) -> None:  # pragma: no cover - compiled  # fmt: skip
        _chunks(per_row, fb, w, at, dims, par, s, e0, q0, c0, h, sc, commands, e1, q1, c1)

    return njit(**NO_NRT)(step)


#: (a row of weights each, feedback) -> its compiled step.
STEPS = {(rows, fb): _variant(rows, fb) for rows in (False, True) for fb in (False, True)}


class CompiledRecurrent:
    """The compiled twin of a `RecurrentController` or `RecurrentBatch`: the same
    ``init`` and an ``act`` that runs the compiled step (module docstring) and returns
    a fresh memory, whose arrays are the kernel's (vehicles last) seen transposed: ``e
    (B, H)`` as the reference has it, in Fortran order, so that the next step reads it
    without a copy. Anything else is the wrapped controller's."""

    def __init__(self, controller: RecurrentController | RecurrentBatch) -> None:
        self.controller = controller
        if isinstance(controller, RecurrentBatch):
            base, rows, batch = controller.base, controller.thetas, True
        else:
            base, rows, batch = controller, controller.theta[None], False
        self._base = base
        self._w = np.ascontiguousarray(np.asarray(rows, dtype=np.float64).T)  # (P, R)
        self._per_row = batch
        self._kernel = STEPS[(batch, base.feedback)]
        self._at = offsets(base.hidden, base.odd, base.feedback)
        self._dims = np.array([base.hidden, base.odd], np.int64)
        top = np.inf if base.v_max is None else base.v_max
        self._par = np.array([base.delta, base.wheelbase, base.v_top, top], dtype=np.float64)
        self._scratch = np.empty(ROWS * CHUNK)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.controller, name)

    def init(self, readings: FloatArray, h: float) -> RecurrentState:
        return self.controller.init(readings, h)

    def act(
        self, state: RecurrentState, readings: FloatArray, h: float
    ) -> tuple[FloatArray, RecurrentState]:
        """As the controller's ``act``, compiled: commands ``(B, 2)`` and a fresh memory."""
        s = np.ascontiguousarray(readings, dtype=np.float64)
        b = s.shape[0]
        if self._per_row and b != self._w.shape[1]:
            raise BvphysError(f"a recurrent batch of {self._w.shape[1]} rows got {b} vehicles")
        base = self._base
        fb = base.feedback
        e0 = np.ascontiguousarray(np.asarray(state.e, dtype=np.float64).T)
        q0 = np.ascontiguousarray(np.asarray(state.q, dtype=np.float64).T)
        c0 = np.ascontiguousarray(np.asarray(state.c, dtype=np.float64).T) if fb else _NONE
        commands = np.empty((b, 2))
        e1, q1 = np.empty((base.hidden, b)), np.empty((base.odd, b))
        c1 = np.empty((2, b)) if fb else _NONE
        self._kernel(self._w, self._at, self._dims, self._par, s, e0, q0, c0, float(h),
                     self._scratch, commands, e1, q1, c1)  # fmt: skip
        return commands, RecurrentState(e1.T, q1.T, c1.T if fb else None)


#: The last wheels' placeholder without feedback (never read).
_NONE = np.zeros((2, 1))


def compiled_recurrent(controller: RecurrentController | RecurrentBatch) -> CompiledRecurrent:
    """The compiled twin of ``controller`` (the kernels' actor registry,
    `bvphys.kernels.twins`)."""
    return CompiledRecurrent(controller)

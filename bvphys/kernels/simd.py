"""Vectorised (SIMD) kernels for the common case: one light source, a line or a
uniform-centre RBF controller (recorded or not).

The scalar kernels in `bvphys.kernels.scalar` handle every case; these compute the same
steps with the vehicles in structure-of-arrays form, so that LLVM turns the loop over
vehicles into AVX/AVX-512 code: no branches (masks become selects), no libm calls
(`bvphys.kernels.vecmath`), no loop inside the loop body. The step noise is computed
in the loop too, counter-based (`bvphys.kernels.noise`: Philox4x32-10 and
Box-Muller on the lanes, the draws of the numpy reference), so no noise array exists; the
kernels agree with the reference to rounding (tested to 1e-9 in every pose).

The RBF is evaluated in the polynomial form of `bvphys.kernels.rbfpoly`.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from llvmlite import binding as llvm
from numba import njit, prange
from numpy.typing import NDArray

from bvphys.kernels.codes import RBF
from bvphys.kernels.noise import step_pair
from bvphys.kernels.rbfpoly import NMAX, SHORT, poly_F2, poly_F2_012
from bvphys.kernels.scalar import sde_move
from bvphys.kernels.vecmath import FLAGS, NO_NRT, vsincos

FloatArray = NDArray[np.float64]

# Unsigned indices: numba adds no negative-index wraparound, so addresses stay affine.
_U0 = np.uint64(0)
_U1 = np.uint64(1)
#: Doubles per vectorised loop iteration. LLVM's cost model for AVX-512 CPUs prefers
#: 256-bit vectors (4 doubles); forced to 16 it works on two 512-bit vectors at once,
#: whose independent chains (Horner, the exponentials, Philox) hide each other's
#: latency: measured on this VM (B = 10,000) against 8, kinematic 1.35x, sde 1.35x and
#: one controller per vehicle 1.4x; 32 is faster still with a shared controller
#: (kinematic ~100 M vehicle-steps/s) but spills registers with a vehicle's own
#: coefficients (per-candidate sde 1.5x slower than kinematic instead of 1.3x). On a
#: CPU with narrower vectors LLVM splits each operation.
VECTOR_WIDTH = 16
#: Vehicles per chunk: the chunk's state (``ROWS x CHUNK`` doubles, 43 KiB; the rows
#: the 12-term loop touches, 31 KiB) stays in the L1/L2 caches over a block of steps
#: (256 measured 10-25% slower with own coefficients).
CHUNK = 128


# Rows of the chunk state, CHUNK slots each (see _chunk); QL, QR, GN: the sensor
# filter's state and gain K (filtered controllers only); COL: the vehicle's noise
# column (an integer, exact as a double below 2^53).
X, Y, TH, COS, SIN, RET, ALIVE, LOST, SIG, EL, ER, RDL, RDR, VL, VR, QL, QR, GN, COL = range(19)
#: First row of a vehicle's own polynomial coefficients (an RBFBatch): NMAX rows (those
#: of P_0; P_1 and P_2 follow from them, `bvphys.kernels.rbfpoly`).
COEF = 19
ROWS = COEF + NMAX


def _step(
    i: Any,
    sde: bool,
    rbf: bool,
    st: Any,
    ca: Any,
    base: Any,
    stride: Any,
    src: Any,
    sc: Any,
    par: Any,
    terminate: bool,
    moving_only: bool,
    n: int,
) -> None:
    """One step of the vehicle in slot ``i`` of the chunk state ``st`` (its noise
    already in rows EL, ER). The same arithmetic as the numpy backends.

    The readings always pass the low-pass filter ``q = (1 - K) q + K s`` (rows QL, QR,
    gain GN): an unfiltered vehicle has K = 1 and q = 0, which gives ``q = s`` exactly,
    so no branch is needed. The wheels are ``max(F(q), floor)`` with ``floor = par[7]``:
    0 (no backward wheel), or -inf for the filtered sde backend, whose 5-D split step
    (`bvphys.sim.sde.filtered_sde_step`) commands F(q) itself and clips the
    forward displacement instead; that clip, ``max(v, 0)``, never binds when both wheels
    are >= 0, so one kinematic update serves both."""
    cx, cy, g0, eta, a11, a12, a22 = src[0], src[1], src[2], src[3], src[4], src[5], src[6]
    nc0, nc1, delta, d, h, sqrt_h, inv_sqrt_h = (
        par[0],
        par[1],
        par[2],
        par[3],
        par[4],
        par[5],
        par[6],
    )
    half = 0.5 * delta
    x = st[X * CHUNK + i]
    y = st[Y * CHUNK + i]
    th = st[TH * CHUNK + i]
    c = st[COS * CHUNK + i]
    s = st[SIN * CHUNK + i]
    al = st[ALIVE * CHUNK + i] != 0.0
    sig = st[SIG * CHUNK + i]
    el = st[EL * CHUNK + i]
    er = st[ER * CHUNK + i]
    scale = sig * inv_sqrt_h
    dx = x - half * s - cx
    dy = y + half * c - cy
    qa = 1.0 + eta * (a11 * dx * dx + 2.0 * a12 * dx * dy + a22 * dy * dy)
    dx = x + half * s - cx
    dy = y - half * c - cy
    qb = 1.0 + eta * (a11 * dx * dx + 2.0 * a12 * dx * dy + a22 * dy * dy)
    if sde:  # the centre reading's denominator joins the one division below
        dx = x - cx
        dy = y - cy
        ax = a11 * dx + a12 * dy
        ay = a12 * dx + a22 * dy
        den = 1.0 + eta * (dx * ax + dy * ay)
        inv = 1.0 / (qa * qb * den)
        sl = g0 * (qb * den) * inv
        sr = g0 * (qa * den) * inv
        iden = (qa * qb) * inv
    else:  # one division for both readings (1-2 ulp from two: the divider is slow)
        inv = 1.0 / (qa * qb)
        sl = g0 * qb * inv
        sr = g0 * qa * inv
    rl = sl + scale * (nc0 + nc1 * sl) * el
    rr = sr + scale * (nc0 + nc1 * sr) * er
    g = st[GN * CHUNK + i]
    ql = (1.0 - g) * st[QL * CHUNK + i] + g * rl
    qr = (1.0 - g) * st[QR * CHUNK + i] + g * rr
    keep = al or not terminate  # a stopped vehicle's filter stops with it
    st[QL * CHUNK + i] = ql if keep else st[QL * CHUNK + i]
    st[QR * CHUNK + i] = qr if keep else st[QR * CHUNK + i]
    floor = par[7]
    if sde:
        sm = g0 * iden
        kk = (-2.0 * g0 * eta) * (iden * iden)
        gp = -s * (kk * ax) + c * (kk * ay)
        fl, fr, f0, f1, f2 = poly_F2_012(rbf, sc, ca, base, stride, n, ql, qr, sm)
        vl = max(fl, floor)
        vr = max(fr, floor)
        disp, dth = sde_move(f0, f1, f2, sm, gp, sig, nc0, nc1, delta, d, h, sqrt_h, el, er)
        nx = x + disp * c
        ny = y + disp * s
        nth = th + dth
    else:
        fl, fr = poly_F2(rbf, sc, ca, base, stride, n, ql, qr)
        vl = max(fl, floor)
        vr = max(fr, floor)
        v = 0.5 * (vl + vr)
        om = (vr - vl) * (1.0 / d)  # the reciprocal is hoisted out of the loop
        fwd = max(v, 0.0)
        nx = x + fwd * c * h
        ny = y + fwd * s * h
        nth = th + om * h
    st[RDL * CHUNK + i] = rl
    st[RDR * CHUNK + i] = rr
    st[VL * CHUNK + i] = vl
    st[VR * CHUNK + i] = vr
    gain = al and (vl + vr > 0.0 or not moving_only)
    st[RET * CHUNK + i] += (rl + rr) * h if gain else 0.0
    if al or not terminate:
        ns, nc = vsincos(nth)
        x = nx
        y = ny
        th = nth
        c = nc
        s = ns
    st[X * CHUNK + i] = x
    st[Y * CHUNK + i] = y
    st[TH * CHUNK + i] = th
    st[COS * CHUNK + i] = c
    st[SIN * CHUNK + i] = s
    # grad S = -(positive) A (x - c): the heading is off when it points along A r
    dx = x - cx
    dy = y - cy
    off = c * (a11 * dx + a12 * dy) + s * (a12 * dx + a22 * dy) > 0.0
    st[ALIVE * CHUNK + i] = 0.0 if off else st[ALIVE * CHUNK + i]
    st[LOST * CHUNK + i] = 1.0 if off else st[LOST * CHUNK + i]


_step = njit(inline="always", **FLAGS)(_step)


def _steps(
    m: int,
    sde: bool,
    rbf: bool,
    own: bool,
    st: Any,
    cf: Any,
    src: Any,
    sc: Any,
    par: Any,
    terminate: bool,
    moving_only: bool,
    n: int,
) -> None:
    """Slots ``0 .. m-1`` one step on, Horner over ``n`` terms (a compile-time constant
    at each call site); ``own``: coefficients in the state rows (RBFBatch), else the
    shared ``cf (NMAX,)``. Every array access is affine in the slot, so the
    loop vectorises."""
    if own:
        for k in range(m):
            i = np.uint64(k)
            _step(
                i,
                sde,
                rbf,
                st,
                st,
                COEF * CHUNK + i,
                CHUNK,
                src,
                sc,
                par,
                terminate,
                moving_only,
                n,
            )
    else:
        for k in range(m):
            i = np.uint64(k)
            _step(i, sde, rbf, st, cf, _U0, _U1, src, sc, par, terminate, moving_only, n)


_steps = njit(inline="always", **FLAGS)(_steps)


def _load(
    st: Any,
    ix: Any,
    k: int,
    b: int,
    own: bool,
    poses: Any,
    alive: Any,
    lost: Any,
    returns: Any,
    sigma: Any,
    cf: Any,
    filt: bool,
    filtered: Any,
    gains: Any,
) -> None:
    """Vehicle ``b`` into slot ``k`` of the chunk state."""
    st[X * CHUNK + k] = poses[b, 0]
    st[Y * CHUNK + k] = poses[b, 1]
    st[TH * CHUNK + k] = poses[b, 2]
    sn, cs = vsincos(poses[b, 2])
    st[COS * CHUNK + k] = cs
    st[SIN * CHUNK + k] = sn
    st[RET * CHUNK + k] = returns[b]
    st[ALIVE * CHUNK + k] = 1.0 if alive[b] else 0.0
    st[LOST * CHUNK + k] = 1.0 if lost[b] else 0.0
    st[SIG * CHUNK + k] = sigma[b]
    if filt:
        st[QL * CHUNK + k] = filtered[b, 0]
        st[QR * CHUNK + k] = filtered[b, 1]
        st[GN * CHUNK + k] = gains[b]
    else:  # K = 1, q = 0: the filter passes the reading through exactly
        st[QL * CHUNK + k] = 0.0
        st[QR * CHUNK + k] = 0.0
        st[GN * CHUNK + k] = 1.0
    if own:
        for r in range(NMAX):
            st[(COEF + r) * CHUNK + k] = cf[r, b]
    ix[k] = b


_load = njit(inline="always", **FLAGS)(_load)


def _store(
    st: Any,
    ix: Any,
    k: int,
    poses: Any,
    alive: Any,
    lost: Any,
    returns: Any,
    filt: bool,
    filtered: Any,
) -> None:
    """Slot ``k`` of the chunk state back to its vehicle."""
    b = ix[k]
    if filt:
        filtered[b, 0] = st[QL * CHUNK + k]
        filtered[b, 1] = st[QR * CHUNK + k]
    poses[b, 0] = st[X * CHUNK + k]
    poses[b, 1] = st[Y * CHUNK + k]
    poses[b, 2] = st[TH * CHUNK + k]
    returns[b] = st[RET * CHUNK + k]
    alive[b] = st[ALIVE * CHUNK + k] != 0.0
    lost[b] = st[LOST * CHUNK + k] != 0.0


_store = njit(inline="always", **FLAGS)(_store)


def _draw(st: Any, m: int, t: Any, k0: Any, k1: Any) -> None:
    """The step-``t`` noise of slots ``0 .. m-1`` into rows EL, ER, each slot drawing
    its column (row COL): every access affine in the slot, so the loop vectorises (a
    gather through the vehicle index and the noise columns did not, and ran 3x slower)."""
    for k in range(m):
        i = np.uint64(k)
        el, er = step_pair(t, np.uint64(st[COL * CHUNK + i]), k0, k1)
        st[EL * CHUNK + i] = el
        st[ER * CHUNK + i] = er


_draw = njit(inline="always", **FLAGS)(_draw)


def _chunk(
    sde: bool,
    st: Any,
    ix: Any,
    b0: int,
    b1: int,
    cfg: Any,
    cf0: Any,
    state: Any,
    draws: Any,
    rec: Any,
) -> None:
    """Vehicles ``b0 .. b1-1`` through the block's steps, in structure-of-arrays form
    (the bundles ``cfg``, ``state``, ``rec``: `block_serial`), for one backend: ``sde``
    is a compile-time constant of the caller (`_VARIANTS`), so a kinematic run never
    compiles the sde loops, nor an sde run the kinematic ones.

    The active vehicles sit in slots ``0 .. m-1`` of the state ``st (ROWS * CHUNK,)``,
    their indices in ``ix``. Each step first draws the slots' noise into rows EL, ER
    (`_draw`), then runs the vectorised loop. With
    ``terminate`` finished vehicles are frozen, so once a quarter of the slots hold
    finished ones they are written back and the rest moved down: the loop runs over the
    vehicles still driving (in training most episodes end within a few steps). ``draws =
    (k0, k1, step0, steps)``: the run's noise key (uint64 words), the first step's
    counter and the block's length. With
    ``record`` every vehicle stays (frozen ones are recorded too, as in the reference)
    and each step is written to ``rp (steps, B, 3)``, ``rr, rw (steps, B, 2)``, ``ra``."""
    kind, own, noise, short = cfg[1], cfg[2], cfg[3], cfg[4]
    sigma, src, sc, cf, par = cfg[5], cfg[6], cfg[7], cfg[8], cfg[9]
    terminate, moving_only, record, filt, gains = cfg[10:]
    poses, alive, lost, returns, filtered = state
    rp, rr, rw, ra = rec
    skip = terminate and not record
    m = 0
    for b in range(b0, b1):
        if alive[b] or not skip:
            _load(st, ix, m, b, own, poses, alive, lost, returns, sigma, cf, filt, filtered, gains)
            st[COL * CHUNK + m] = float(noise[b])
            m += 1
    rbf = kind == RBF
    k0, k1, step0, steps = draws
    for t in range(steps):
        if m == 0:
            break
        _draw(st, m, np.uint64(step0 + t), k0, k1)
        # one loop per case, each with compile-time flags, so each vectorises on its own
        if not rbf:
            _steps(m, sde, False, False, st, cf0, src, sc, par, terminate, moving_only, SHORT)
        elif own:
            if short:
                _steps(m, sde, True, True, st, cf0, src, sc, par, terminate, moving_only, SHORT)
            else:
                _steps(m, sde, True, True, st, cf0, src, sc, par, terminate, moving_only, NMAX)
        elif short:
            _steps(m, sde, True, False, st, cf0, src, sc, par, terminate, moving_only, SHORT)
        else:
            _steps(m, sde, True, False, st, cf0, src, sc, par, terminate, moving_only, NMAX)
        if record:
            for k in range(m):
                b = ix[k]
                rp[t, b, 0] = st[X * CHUNK + k]
                rp[t, b, 1] = st[Y * CHUNK + k]
                rp[t, b, 2] = st[TH * CHUNK + k]
                rr[t, b, 0] = st[RDL * CHUNK + k]
                rr[t, b, 1] = st[RDR * CHUNK + k]
                rw[t, b, 0] = st[VL * CHUNK + k]
                rw[t, b, 1] = st[VR * CHUNK + k]
                ra[t, b] = st[ALIVE * CHUNK + k] != 0.0
        if skip:
            done = 0
            for k in range(m):
                done += st[ALIVE * CHUNK + k] == 0.0
            if 4 * done > m:
                keep = 0
                for k in range(m):
                    if st[ALIVE * CHUNK + k] == 0.0:
                        _store(st, ix, k, poses, alive, lost, returns, filt, filtered)
                        continue
                    if keep != k:
                        for r in range(ROWS):
                            st[r * CHUNK + keep] = st[r * CHUNK + k]
                        ix[keep] = ix[k]
                    keep += 1
                m = keep
    for k in range(m):
        _store(st, ix, k, poses, alive, lost, returns, filt, filtered)


_chunk = njit(inline="always", **FLAGS)(_chunk)


# The chunk for each backend, and the serial and parallel block functions over each:
# the same loop over chunks, compiled apart (numba caches one function per set of
# flags), so a run compiles only its backend's loops. Measured from a cold cache
# (`benchmarks/bench_compile.py`, 2026-12-20): one chunk of all ten loops took about
# 85 s, the kinematic one alone about 60 s, the sde one on its first use about 90 s;
# finer variants (each Horner length apart) cost more in all, each compiling the
# shared parts again.
def _chunk_kinematic(
    st: Any, ix: Any, b0: int, b1: int, cfg: Any, cf0: Any, state: Any, draws: Any, rec: Any
) -> None:
    _chunk(False, st, ix, b0, b1, cfg, cf0, state, draws, rec)


_chunk_kinematic = njit(**NO_NRT)(_chunk_kinematic)


def _chunk_sde(
    st: Any, ix: Any, b0: int, b1: int, cfg: Any, cf0: Any, state: Any, draws: Any, rec: Any
) -> None:
    _chunk(True, st, ix, b0, b1, cfg, cf0, state, draws, rec)


_chunk_sde = njit(**NO_NRT)(_chunk_sde)


def block_serial(cfg: Any, state: Any, draws: Any, rec: Any) -> None:
    """All vehicles through a block of steps, chunk by chunk, on the calling thread
    (the kinematic backend; `block_serial_sde` the other).

    ``cfg = (sde, kind, own, noise, short, sigma, src, sc, cf, par, terminate,
    moving_only, record, filt, gains)``: the backend (sde or kinematic), the controller
    kind and whether each vehicle has its own coefficients, ``noise (B,)`` the column each
    vehicle draws from (common random numbers), ``short``: Horner over
    `SHORT` terms (else NMAX),
    ``sigma (B,)``, ``src (7,)`` the source (cx, cy, g0, eta, a11, a12, a22), ``sc, cf``
    from `bvphys.kernels.rbfpoly.rbf_poly`, ``par`` = nc0, nc1, delta, wheelbase, h,
    sqrt(h), 1/sqrt(h), the wheel floor (0, or -inf for the filtered sde step), the
    flags, and with ``filt`` the sensor filter's gains ``(B,)``. ``state = (poses (B, 3),
    alive, lost, returns (B,), filtered (B, 2))`` is updated in place; ``draws = (k0, k1,
    step0, steps)`` the run's noise key and the block's steps; with ``record``
    the block's poses, readings, wheel speeds and alive flags go to ``rec = (rp, rr, rw,
    ra)``.
    """
    n = state[0].shape[0]
    st = np.empty(ROWS * CHUNK)
    ix = np.empty(CHUNK, dtype=np.int64)
    cf0 = np.ascontiguousarray(cfg[8][:, 0])
    for b0 in range(0, n, CHUNK):
        _chunk_kinematic(st, ix, b0, min(b0 + CHUNK, n), cfg, cf0, state, draws, rec)


block_serial = njit(nogil=True, **FLAGS)(block_serial)


def block_parallel(cfg: Any, state: Any, draws: Any, rec: Any) -> None:
    """`block_serial` with the chunks shared among numba's threads (vehicles are
    independent and their noise counter-based, so the numbers do not depend on the
    thread count)."""
    n = state[0].shape[0]
    cf0 = np.ascontiguousarray(cfg[8][:, 0])
    for k in prange((n + CHUNK - 1) // CHUNK):
        st = np.empty(ROWS * CHUNK)
        ix = np.empty(CHUNK, dtype=np.int64)
        b0, b1 = k * CHUNK, min(k * CHUNK + CHUNK, n)
        _chunk_kinematic(st, ix, b0, b1, cfg, cf0, state, draws, rec)


block_parallel = njit(nogil=True, parallel=True, **FLAGS)(block_parallel)


# The sde pair repeats the kinematic pair's few lines with the other chunk. A shared
# inline body choosing the chunk by a constant flag does compile only the one chunk, but
# took longer to compile from a cold cache (108 s against 79 s for the kinematic
# kernels, one measurement each on 2026-12-20, the second beside other work), so the
# plain repetition stays until a cleaner measurement says otherwise.
def block_serial_sde(cfg: Any, state: Any, draws: Any, rec: Any) -> None:
    """`block_serial` for the sde backend (`_chunk_sde`)."""
    n = state[0].shape[0]
    st = np.empty(ROWS * CHUNK)
    ix = np.empty(CHUNK, dtype=np.int64)
    cf0 = np.ascontiguousarray(cfg[8][:, 0])
    for b0 in range(0, n, CHUNK):
        _chunk_sde(st, ix, b0, min(b0 + CHUNK, n), cfg, cf0, state, draws, rec)


block_serial_sde = njit(nogil=True, **FLAGS)(block_serial_sde)


def block_parallel_sde(cfg: Any, state: Any, draws: Any, rec: Any) -> None:
    """`block_parallel` for the sde backend (`_chunk_sde`)."""
    n = state[0].shape[0]
    cf0 = np.ascontiguousarray(cfg[8][:, 0])
    for k in prange((n + CHUNK - 1) // CHUNK):
        st = np.empty(ROWS * CHUNK)
        ix = np.empty(CHUNK, dtype=np.int64)
        b0, b1 = k * CHUNK, min(k * CHUNK + CHUNK, n)
        _chunk_sde(st, ix, b0, b1, cfg, cf0, state, draws, rec)


block_parallel_sde = njit(nogil=True, parallel=True, **FLAGS)(block_parallel_sde)


#: (threaded, sde) -> the block function of that variant.
_VARIANTS: dict[tuple[bool, bool], Any] = {
    (False, False): block_serial,
    (True, False): block_parallel,
    (False, True): block_serial_sde,
    (True, True): block_parallel_sde,
}


@contextmanager
def _vector_width(width: int) -> Iterator[None]:
    """LLVM's loop vectoriser forced to ``width`` while compiling (a process-wide LLVM
    option, so it is set only around the kernels' first call and reset after).

    With a forced width LLVM prints a "remark:" line on stderr for every loop it cannot
    vectorise (the chunk's copy and compaction loops, which need not be): stderr is
    caught at the file-descriptor level meanwhile and everything but those lines is
    written back after."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as caught:
        os.dup2(caught.fileno(), 2)
        llvm.set_option("", f"-force-vector-width={width}")
        try:
            yield
        finally:
            llvm.set_option("", "-force-vector-width=0")
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            caught.seek(0)
            lines = caught.read().decode(errors="replace").splitlines(keepends=True)
            rest = [ln for ln in lines if not ln.startswith("remark: ")]
            if rest:
                sys.stderr.write("".join(rest))


#: The block functions already called in this process (compiled at the forced width).
_READY: set[Any] = set()


def run_block(threads: int, cfg: Any, state: Any, draws: Any, rec: Any) -> None:
    """The block function of the run's variant (`_VARIANTS`: serial with ``threads ==
    1``, the backend ``cfg[0]``) with the given bundles; the
    first call in a process compiles (or loads from the cache) that kernel at
    `VECTOR_WIDTH`."""
    fn: Any = _VARIANTS[threads > 1, bool(cfg[0])]
    if fn in _READY:  # a set lookup: numba's ``signatures`` hashes every type (~0.1 ms)
        fn(cfg, state, draws, rec)
        return
    with _vector_width(VECTOR_WIDTH):
        fn(cfg, state, draws, rec)
    _READY.add(fn)

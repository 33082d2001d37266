"""Scalar compiled (numba) kernels for the kinematic and SDE backends, and the physics
backend's wheel forces.

The numpy code in `bvphys.sim.kinematic` and `bvphys.model.sde` is the reference;
these kernels compute the same steps vehicle by vehicle in compiled loops, with the
step noise computed in the loop (`bvphys.kernels.noise.step_pair`, the reference's
counter-based draws).
They agree with the reference to rounding (tested to 1e-9 in every pose). They take
any number of sources; `bvphys.kernels.runner` uses the faster SIMD kernels of
`bvphys.kernels.simd` where those apply.

The RBF of eq. (6) has equally spaced centres ``c_i = c_0 + i Delta``; with
``z = (s - c_0) / w`` and ``kappa = Delta / w`` the basis obeys
``phi_{i+1} / phi_i = exp(kappa (z - i kappa) - kappa^2 / 2)``, so starting from the
centre nearest ``s`` and stepping outwards with a running ratio costs two exponentials
per reading instead of N; the ratios are exact identities, so the only error is
rounding (a few ulps; tested against the direct sum).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from bvphys.kernels.codes import LINE, RBF, form_of, uniform_spacing
from bvphys.kernels.noise import step_pair

FloatArray = NDArray[np.float64]


def controller_code(controller: Any) -> tuple[int, FloatArray] | None:
    """``(kind, params (R, P))`` for the kernels, or None if the controller is not supported.

    One row (R = 1) is shared by all vehicles; an `RBFBatch` gives one row per
    vehicle. Line: ``[a, s0]``. RBF: ``[c0, spacing, width, w_0 ... w_{N-1},
    exp(-kappa^2)]`` (uniform centres only). The kernels wire each sensor to its own
    wheel: a contralateral controller runs on the numpy engine.
    """
    form = form_of(controller)
    if form == LINE:
        return LINE, np.array([[controller.a, controller.s0]])
    if form == RBF:
        c = controller.centres_array
        spacing = uniform_spacing(controller.centres)
        assert spacing is not None
        kappa = spacing / controller.width
        w = np.atleast_2d(np.asarray(controller.weights, dtype=np.float64))
        r = w.shape[0]
        head = np.tile([c[0], spacing, controller.width], (r, 1))
        tail = np.full((r, 1), math.exp(-kappa * kappa))
        return RBF, np.ascontiguousarray(np.hstack([head, w, tail]))
    return None


def _stim(st: Any, x: float, y: float) -> float:
    out = 0.0
    for k in range(st.shape[0]):
        dx = x - st[k, 0]
        dy = y - st[k, 1]
        q = st[k, 4] * dx * dx + 2.0 * st[k, 5] * dx * dy + st[k, 6] * dy * dy
        out += st[k, 2] / (1.0 + st[k, 3] * q)
    return out


_stim = njit(cache=True, inline="always")(_stim)


def _stim_grad(st: Any, x: float, y: float) -> tuple[float, float, float]:
    s = 0.0
    gx = 0.0
    gy = 0.0
    for k in range(st.shape[0]):
        dx = x - st[k, 0]
        dy = y - st[k, 1]
        ax = st[k, 4] * dx + st[k, 5] * dy
        ay = st[k, 5] * dx + st[k, 6] * dy
        den = 1.0 + st[k, 3] * (dx * ax + dy * ay)
        s += st[k, 2] / den
        kk = -2.0 * st[k, 2] * st[k, 3] / (den * den)
        gx += kk * ax
        gy += kk * ay
    return s, gx, gy


_stim_grad = njit(cache=True, inline="always")(_stim_grad)


def _rbf(cps: Any, row: int, s: float, deriv: bool) -> tuple[float, float, float]:
    """F, F', F'' of the uniform-centre RBF in row ``row`` of ``cps`` (F' and F'' only
    if ``deriv``)."""
    cp = cps[row]
    c0, dc, w = cp[0], cp[1], cp[2]
    n = cp.shape[0] - 4
    kappa = dc / w
    z = (s - c0) / w
    i0 = int(math.floor(z / kappa + 0.5))
    if i0 < 0:
        i0 = 0
    elif i0 > n - 1:
        i0 = n - 1
    e = z - i0 * kappa
    phi0 = math.exp(-0.5 * e * e)
    q = cp[-1]  # exp(-kappa^2), precomputed
    # each ratio only where its loop below runs: beyond the last centre (first) ``e`` can
    # be large enough that the unused one overflows (inf in numba, OverflowError in the
    # kernels' Python source under NUMBA_DISABLE_JIT, the mutation run). Not q / up: up
    # underflows to 0 for a reading far below the centres (narrow Gaussians), and numba
    # raises ZeroDivisionError where numpy would give inf.
    up = math.exp(kappa * e - 0.5 * kappa * kappa) if i0 < n - 1 else 0.0
    down = math.exp(-kappa * e - 0.5 * kappa * kappa) if i0 > 0 else 0.0
    inv_w = 1.0 / w
    f = cp[3 + i0] * phi0
    f1 = 0.0
    f2 = 0.0
    if deriv:
        f1 = cp[3 + i0] * phi0 * (-e * inv_w)
        f2 = cp[3 + i0] * phi0 * (e * e - 1.0) * inv_w * inv_w
    phi = phi0
    r = up
    for i in range(i0 + 1, n):
        phi *= r
        r *= q
        f += cp[3 + i] * phi
        if deriv:
            zi = z - i * kappa
            f1 += cp[3 + i] * phi * (-zi * inv_w)
            f2 += cp[3 + i] * phi * (zi * zi - 1.0) * inv_w * inv_w
    phi = phi0
    r = down
    for i in range(i0 - 1, -1, -1):
        phi *= r
        r *= q
        f += cp[3 + i] * phi
        if deriv:
            zi = z - i * kappa
            f1 += cp[3 + i] * phi * (-zi * inv_w)
            f2 += cp[3 + i] * phi * (zi * zi - 1.0) * inv_w * inv_w
    return f, f1, f2


_rbf = njit(cache=True)(_rbf)


def _F(kind: int, cps: Any, row: int, s: float) -> float:
    if kind == LINE:
        return cps[row, 0] * (cps[row, 1] - s)
    return _rbf(cps, row, s, False)[0]


_F = njit(cache=True, inline="always")(_F)


def _F012(kind: int, cps: Any, row: int, s: float) -> tuple[float, float, float]:
    if kind == LINE:
        return cps[row, 0] * (cps[row, 1] - s), -cps[row, 0], 0.0
    return _rbf(cps, row, s, True)


_F012 = njit(cache=True, inline="always")(_F012)


def stim1(
    x: float,
    y: float,
    cx: float,
    cy: float,
    g0: float,
    eta: float,
    a11: float,
    a12: float,
    a22: float,
) -> float:
    """One source, its constants hoisted out of the loops."""
    dx = x - cx
    dy = y - cy
    return g0 / (1.0 + eta * (a11 * dx * dx + 2.0 * a12 * dx * dy + a22 * dy * dy))


stim1 = njit(cache=True, inline="always")(stim1)


def sde_move(
    f0: float,
    f1: float,
    f2: float,
    sm: float,
    gp: float,
    sig: float,
    nc0: float,
    nc1: float,
    delta: float,
    d: float,
    h: float,
    sqrt_h: float,
    el: float,
    er: float,
) -> tuple[float, float]:
    """Euler-Maruyama step of eqs. (3)-(5) for one vehicle: ``(displacement along the
    heading, heading change)`` from F, F', F'' at the centre reading ``sm``, the
    gradient across the axle ``gp``, noise ``sig (nc0 + nc1 s)`` and standard normals
    ``el, er`` (Wiener increments ``sqrt(h) e``). Shared by the scalar and SIMD kernels."""
    sg = sig * (nc0 + nc1 * sm)
    dsg = sig * nc1
    d1 = 0.25 * delta * delta * f2 * sg * gp * gp + f1 * sg
    d2 = 0.5 * delta * gp * (f1 * dsg + f2 * sg)
    dwl = sqrt_h * el
    dwr = sqrt_h * er
    dp = d1 + d2
    dm = d1 - d2
    disp = max(f0 * h + 0.5 * (dp * dwl + dm * dwr), 0.0)
    # (1 / d) is hoisted out of the callers' loops: a product, not a division
    return disp, -(delta / d) * f1 * gp * h + (-dp * dwl + dm * dwr) * (1.0 / d)


sde_move = njit(cache=True, inline="always")(sde_move)


def _chunk(b0: int, b1: int, cfg: Any, state: Any, draws: Any, rec: Any) -> None:
    """Vehicles ``b0 .. b1-1`` through the block's steps: ``cfg`` the run's constants
    (`bvphys.kernels.runner.run_block` builds the bundle), ``state = (poses (B,
    3), alive, lost, returns (B,))`` updated in place, ``draws = (k0, k1, step0,
    steps, columns (B,))`` the noise key, the block's steps and each vehicle's noise
    column, ``rec`` the recording arrays (empty when not recording). The inner loop runs over
    vehicles so that their independent dependency chains (trig, divisions) overlap."""
    sde, kind, sigma, st, cps, nc0, nc1, delta, d, h, terminate, moving_only, record = cfg
    poses, alive, lost, returns = state
    rp, rr, rw, ra = rec
    half = 0.5 * delta
    sqrt_h = math.sqrt(h)
    inv_sqrt_h = 1.0 / sqrt_h
    cth = np.empty(b1 - b0)
    sth = np.empty(b1 - b0)
    shared = cps.shape[0] == 1
    single = st.shape[0] == 1
    cx, cy, g0, eta, a11, a12, a22 = (
        st[0, 0],
        st[0, 1],
        st[0, 2],
        st[0, 3],
        st[0, 4],
        st[0, 5],
        st[0, 6],
    )
    for b in range(b0, b1):
        cth[b - b0] = math.cos(poses[b, 2])
        sth[b - b0] = math.sin(poses[b, 2])
    k0, k1, step0, steps, cols = draws
    for t in range(steps):
        tc = np.uint64(step0 + t)
        for b in range(b0, b1):
            al = alive[b]
            if terminate and not al and not record:
                continue  # a finished episode: frozen, no reward, nothing to record
            row = 0 if shared else b
            x = poses[b, 0]
            y = poses[b, 1]
            th = poses[b, 2]
            c = cth[b - b0]
            s = sth[b - b0]
            scale = sigma[b] * inv_sqrt_h
            if single:
                sl = stim1(x - half * s, y + half * c, cx, cy, g0, eta, a11, a12, a22)
                sr = stim1(x + half * s, y - half * c, cx, cy, g0, eta, a11, a12, a22)
            else:
                sl = _stim(st, x - half * s, y + half * c)
                sr = _stim(st, x + half * s, y - half * c)
            el, er = step_pair(tc, cols[b], k0, k1)
            rl = sl + scale * (nc0 + nc1 * sl) * el
            rrd = sr + scale * (nc0 + nc1 * sr) * er
            vl = max(_F(kind, cps, row, rl), 0.0)
            vr = max(_F(kind, cps, row, rrd), 0.0)
            if sde:
                sm, gx, gy = _stim_grad(st, x, y)
                gp = -s * gx + c * gy
                f0, f1, f2 = _F012(kind, cps, row, sm)
                disp, dth = sde_move(
                    f0, f1, f2, sm, gp, sigma[b], nc0, nc1, delta, d, h, sqrt_h, el, er
                )
                nx = x + disp * c
                ny = y + disp * s
                nth = th + dth
            else:
                v = 0.5 * (vl + vr)
                om = (vr - vl) / d
                nx = x + v * c * h
                ny = y + v * s * h
                nth = th + om * h
            if al and (vl + vr > 0.0 or not moving_only):
                returns[b] += (rl + rrd) * h
            if al or not terminate:
                x = nx
                y = ny
                th = nth
                c = math.cos(th)
                s = math.sin(th)
                poses[b, 0] = x
                poses[b, 1] = y
                poses[b, 2] = th
                cth[b - b0] = c
                sth[b - b0] = s
            if single:  # grad S = -(positive) A (x - c): only the sign of A r matters
                dx = x - cx
                dy = y - cy
                off = c * (a11 * dx + a12 * dy) + s * (a12 * dx + a22 * dy) > 0.0
            else:
                _, gx2, gy2 = _stim_grad(st, x, y)
                off = c * gx2 + s * gy2 < 0.0
            if off:
                lost[b] = True
                al = False
                alive[b] = False
            if record:
                rp[t, b, 0] = x
                rp[t, b, 1] = y
                rp[t, b, 2] = th
                rr[t, b, 0] = rl
                rr[t, b, 1] = rrd
                rw[t, b, 0] = vl
                rw[t, b, 1] = vr
                ra[t, b] = al


_chunk = njit(cache=True)(_chunk)

CHUNK = 256


# The serial and parallel block functions: the same loop over chunks, compiled apart
# (numba caches one function per set of flags, so one body cannot be compiled twice).
def _block_serial(cfg: Any, state: Any, draws: Any, rec: Any) -> None:
    n = state[0].shape[0]
    for b0 in range(0, n, CHUNK):
        _chunk(b0, min(b0 + CHUNK, n), cfg, state, draws, rec)


_block_serial = njit(cache=True, nogil=True)(_block_serial)


def _block_parallel(cfg: Any, state: Any, draws: Any, rec: Any) -> None:
    n = state[0].shape[0]
    for k in prange((n + CHUNK - 1) // CHUNK):
        _chunk(k * CHUNK, min(k * CHUNK + CHUNK, n), cfg, state, draws, rec)


_block_parallel = njit(cache=True, nogil=True, parallel=True)(_block_parallel)


def servo_forces(
    c: float,
    s: float,
    vx: float,
    vy: float,
    om: float,
    vl: float,
    vr: float,
    half_d: float,
    k: float,
    k_lat: float,
    max_drive: float,
    friction_limit: float,
) -> tuple[float, float, float]:
    """``(fx, fy, torque)`` on a chassis heading ``(c, s) = (cos theta, sin theta)``
    moving at ``(vx, vy, om)`` with wheel commands ``(vl, vr)``: the drive servo and
    the lateral friction of `bvphys.sim.physics` (one source for both kernels that
    use it, `wheel_forces` and `bvphys.kernels.bodies.free_substeps`)."""
    v_long = vx * c + vy * s
    v_lat = -vx * s + vy * c
    fl = k * (vl - (v_long - om * half_d))
    fr = k * (vr - (v_long + om * half_d))
    fl = min(max(fl, -max_drive), max_drive)
    fr = min(max(fr, -max_drive), max_drive)
    g = min(max(-k_lat * v_lat, -friction_limit), friction_limit)
    f_long = fl + fr
    f_lat = 2.0 * g
    return f_long * c - f_lat * s, f_long * s + f_lat * c, half_d * (fr - fl)


servo_forces = njit(inline="always")(servo_forces)


def wheel_forces(
    st: Any,
    v_cmd: Any,
    half_d: float,
    k: float,
    k_lat: float,
    max_drive: float,
    friction_limit: float,
    out: Any,
) -> None:
    """Force and torque ``out (B, 3)`` of the physics backend's drive servo and lateral
    friction, from the state ``st (B, 6)`` = x, y, theta, vx, vy, omega (see physics)."""
    for b in range(st.shape[0]):
        c = math.cos(st[b, 2])
        s = math.sin(st[b, 2])
        fx, fy, tq = servo_forces(
            c, s, st[b, 3], st[b, 4], st[b, 5], v_cmd[b, 0], v_cmd[b, 1], half_d, k,
            k_lat, max_drive, friction_limit,
        )  # fmt: skip
        out[b, 0] = fx
        out[b, 1] = fy
        out[b, 2] = tq


wheel_forces = njit(cache=True)(wheel_forces)


def rbf_values(cp: Any, s: Any) -> Any:
    """``(n, 3)``: F, F', F'' of the uniform RBF at readings ``s (n,)`` (for tests)."""
    out = np.empty((s.shape[0], 3))
    for i in range(s.shape[0]):
        f, f1, f2 = _rbf(cp, 0, s[i], True)
        out[i, 0] = f
        out[i, 1] = f1
        out[i, 2] = f2
    return out


rbf_values = njit(cache=True)(rbf_values)

"""The one entry to the compiled code: `plan` a run, then `run_block` it.

A `KernelPlan` is the typed bundle of everything constant over a run (backend,
controller coefficients, stimulus, noise form, geometry, step, flags), built once from
the model's objects; `run_block` advances a `BlockState` through one block
of steps, in the SIMD kernels of `bvphys.kernels.simd` where they apply (one
source, a line or an RBF with uniform centres) and in the scalar kernels of
`bvphys.kernels.scalar` otherwise. The positional argument lists of the numba
functions appear only here, once per kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numba
import numpy as np
from numpy.typing import NDArray

from bvphys.kernels import simd
from bvphys.kernels.codes import form_of
from bvphys.kernels.rbfpoly import SHORT, horner_terms, rbf_poly, simd_form
from bvphys.kernels.scalar import (
    _block_parallel,
    _block_serial,
    controller_code,
)
from bvphys.model.controllers import Connection
from bvphys.model.filters import has_filter
from bvphys.model.world import World

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class BlockState(NamedTuple):
    """The state a block updates in place: ``poses (B, 3)``, ``alive, lost (B,)``,
    ``returns (B,)`` (eq. 11 summed)."""

    poses: FloatArray
    alive: BoolArray
    lost: BoolArray
    returns: FloatArray


class Noise(NamedTuple):
    """A block's step noise, by its counters: the run's ``key (2,)`` uint32, the first
    step ``step0`` (the state's step count) and the block's ``steps``
    (`bvphys.model.philox.step_normals`; the kernels compute it in their loop)."""

    key: NDArray[np.uint32]
    step0: int
    steps: int


class Record(NamedTuple):
    """Where a recorded block writes its steps: ``poses (nb, B, 3)``, ``readings (nb, B,
    2)``, ``wheels (nb, B, 2)``, ``alive (nb, B)`` (slices of the rollout's arrays)."""

    poses: FloatArray
    readings: FloatArray
    wheels: FloatArray
    alive: BoolArray


_NO_FILTER = np.zeros((0, 2))
_NO_GAINS = np.zeros(0)
_NO_RECORD = Record(
    np.empty((0, 0, 3)), np.empty((0, 0, 2)), np.empty((0, 0, 2)), np.empty((0, 0), dtype=np.bool_)
)


def owned(a: Any, dtype: Any = np.float64) -> Any:
    """``a`` as a C-contiguous, writable array of ``dtype`` (copied only where it is not).

    Numba types an array by its dtype, layout *and* whether it is read-only, and compiles
    a kernel once per type: a read-only ``sigma`` (a ``np.broadcast_to`` view, a frozen
    array) once compiled the SIMD block kernels a second time, about two minutes."""
    return np.require(a, dtype, ["C_CONTIGUOUS", "WRITEABLE"])


def supported(controller: Any, world: World, filtered: bool | None = None) -> bool:
    """Whether the block kernels can run ``controller`` (a line, or an RBF / RBF batch
    with equally spaced centres, ipsilateral) in ``world``. A controller that filters
    its readings (``filtered``, default: whether it has a filter) runs in the SIMD
    kernels only (one light source); elsewhere on the numpy engine. The kernels clip
    each wheel at 0 alone: a body with a top speed (or without the clip) takes the
    numpy engine."""
    if form_of(controller) is None:
        return False
    veh = world.vehicle
    if not veh.clip_wheels or veh.v_max is not None:
        return False
    if has_filter(controller) if filtered is None else filtered:
        # only the SIMD kernels filter: one source, and an F their polynomial form holds
        return world.stimulus.params_array().shape[0] == 1 and simd_form(controller) is not None
    return True


@dataclass
class KernelPlan:
    """Everything constant over a compiled run (see `plan`).

    Attributes:
        sde: the sde backend (else kinematic).
        kind, cp: the scalar kernels' controller code and coefficients ``(R, P)``.
        poly: the SIMD kernels' ``(kind, scalars, coefficients)``, or None where they
            do not apply.
        short: the SIMD kernels run the short Horner loop
            (`bvphys.kernels.rbfpoly.horner_terms`).
        st: stimulus sources ``(K, 7)``.
        nc0, nc1: noise form ``sigma(s) = sigma (nc0 + nc1 s)``.
        delta, d, h: sensor separation, wheelbase (length), step (time).
        par: ``(nc0, nc1, delta, d, h, sqrt h, 1/sqrt h, wheel floor)`` for the SIMD
            kernels (the floor is 0, or -inf for the filtered sde split step).
        sigma: ``(B,)`` noise intensities.
        terminate, moving_only, threads: as in `bvphys.sim.rollout`.
    """

    sde: bool
    kind: int
    cp: FloatArray
    poly: tuple[int, FloatArray, FloatArray] | None
    short: bool
    st: FloatArray
    nc0: float
    nc1: float
    delta: float
    d: float
    h: float
    par: FloatArray
    sigma: FloatArray
    terminate: bool
    moving_only: bool
    threads: int
    #: per-vehicle filter gains ``K (B,)`` (filtered controllers), else None
    gains: FloatArray | None = None
    _noise_key: tuple[int, bytes | None] | None = field(default=None, repr=False)
    _noise: NDArray[np.uint64] = field(default_factory=lambda: np.zeros(0, np.uint64), repr=False)

    @property
    def vectorised(self) -> bool:
        """Whether the blocks run in the SIMD kernels."""
        return self.poly is not None

    def noise_columns(self, noise: NDArray[np.intp] | None, b: int) -> NDArray[np.uint64]:
        """``(B,)`` the noise column of each vehicle as the SIMD kernels take it (cached)."""
        key = None if noise is None else noise.tobytes()
        if self._noise_key != (b, key):
            cols = np.arange(b) if noise is None else noise
            self._noise = owned(cols, np.uint64)
            self._noise_key = (b, key)
        return self._noise


def plan(
    backend: str,
    world: World,
    controller: Connection,
    sigma: FloatArray,
    h: float,
    terminate: bool,
    threads: int = 1,
    moving_only: bool = True,
    gains: FloatArray | None = None,
) -> KernelPlan:
    """The `KernelPlan` of a run of ``backend`` (``kinematic`` or ``sde``) with
    ``controller`` in ``world``, noise intensities ``sigma (B,)`` and step ``h``;
    ``gains (B,)``: the sensor filter's K per vehicle (its state goes to `run_block`)."""
    code = controller_code(controller)
    if code is None:
        raise ValueError("controller not supported by the compiled kernels")
    if gains is not None and world.stimulus.params_array().shape[0] != 1:
        raise ValueError("filtered controllers run in the SIMD kernels only (one source)")
    st = world.stimulus.params_array()
    nc0, nc1 = world.noise.coefficients
    delta, d = world.vehicle.delta, world.vehicle.wheelbase
    sqrt_h = math.sqrt(h)
    # a filtered sde run is the 5-D split step: the kinematic update with F(q) itself
    # (wheel floor -inf) and the forward displacement clipped at 0
    split = gains is not None and backend == "sde"
    floor = -math.inf if split else 0.0
    poly = rbf_poly(controller) if st.shape[0] == 1 else None
    if gains is not None and poly is None:  # the scalar kernels would drop the filter
        raise ValueError("filtered controllers run in the SIMD kernels only (see supported)")
    return KernelPlan(
        sde=backend == "sde" and not split,
        kind=code[0],
        cp=code[1],
        poly=poly,
        short=poly is not None and horner_terms(poly[2]) == SHORT,
        st=st,
        nc0=nc0,
        nc1=nc1,
        delta=delta,
        d=d,
        h=h,
        par=np.array([nc0, nc1, delta, d, h, sqrt_h, 1.0 / sqrt_h, floor]),
        sigma=owned(sigma),
        terminate=terminate,
        moving_only=moving_only,
        threads=threads,
        gains=None if gains is None else owned(gains),
    )


def _kernel_threads(n: int) -> int:
    """``n`` threads for numba's parallel loops (at most NUMBA_NUM_THREADS), set; >= 1."""
    n = max(1, min(n, int(getattr(numba.config, "NUMBA_NUM_THREADS", n))))
    if n > 1:
        numba.set_num_threads(n)
    return n


def run_block(
    p: KernelPlan,
    state: BlockState,
    draws: Noise,
    rec: Record | None = None,
    noise: NDArray[np.intp] | None = None,
    filtered: FloatArray | None = None,
) -> None:
    """Advance ``state`` in place through the block's ``draws.steps`` steps, vehicle b
    drawing the step noise of column ``noise[b]`` (default b) under ``draws``' key and
    counters. With ``rec`` the block's steps are written there; with a filtered plan
    its state ``filtered (B, 2)`` is advanced in place too."""
    record = rec is not None
    filt = p.gains is not None
    if filt and filtered is None:
        raise ValueError("a filtered plan needs the filter state")
    r = rec if rec is not None else _NO_RECORD
    k0, k1 = (np.uint64(int(w)) for w in draws.key)
    cols = p.noise_columns(noise, state.poses.shape[0])
    counters = (k0, k1, np.int64(draws.step0), np.int64(draws.steps))
    if p.poly is not None:
        kind, sc, cf = p.poly
        cfg = (
            p.sde,
            kind,
            cf.shape[1] > 1,  # own coefficients per vehicle
            cols,
            p.short,
            p.sigma,
            p.st[0],
            sc,
            cf,
            p.par,
            p.terminate,
            p.moving_only,
            record,
            filt,
            p.gains if p.gains is not None else _NO_GAINS,
        )
        mem = filtered if filtered is not None else _NO_FILTER
        simd.run_block(_kernel_threads(p.threads), cfg, (*state, mem), counters, tuple(r))
        return
    fn: Any = _block_parallel if _kernel_threads(p.threads) > 1 else _block_serial
    bundle = (
        p.sde,
        p.kind,
        p.sigma,
        p.st,
        p.cp,
        p.nc0,
        p.nc1,
        p.delta,
        p.d,
        p.h,
        p.terminate,
        p.moving_only,
        record,
    )
    fn(bundle, tuple(state), (*counters, cols), tuple(r))

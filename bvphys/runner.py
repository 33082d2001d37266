"""Runs blocks of steps of the kinematic and sde backends in compiled code: the SIMD
kernels of :mod:`bvphys.simd` where they apply (one source, a line or uniform-centre
RBF), else the scalar kernels of :mod:`bvphys.fast`.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from bvphys import simd
from bvphys.controllers import Controller, LinearController
from bvphys.fast import (
    HAVE_NUMBA,
    _block_parallel,
    _block_serial,
    controller_code,
    wheel_forces,
)
from bvphys.rbfpoly import rbf_poly
from bvphys.stimulus import Source, Stimulus

FloatArray = NDArray[np.float64]


def warm_up() -> None:
    """Compile (or load from the on-disk cache) the serial kernels in this process.

    Called before a pool of worker processes starts, so the workers find a finished
    cache instead of all compiling, and writing it, at once."""
    two = Stimulus((Source(), Source(centre=(1.0, 0.0))))
    for stim in (Stimulus(), two):  # the SIMD kernel, then the scalar one
        runner = FastRunner(
            "kinematic", stim, LinearController(), 0.1, 0.045, (1.0, 0.0), np.zeros(1), 0.05, True
        )
        state = (np.zeros((1, 3)), np.ones(1, bool), np.zeros(1, bool), np.zeros(1))
        runner.run(*state, np.zeros((1, 1, 2)))
    wheel_forces(np.zeros((1, 6)), np.zeros((1, 2)), 0.02, 1.0, 1.0, 1.0, 1.0, np.zeros((1, 3)))


def _kernel_threads(n: int) -> int:
    """``n`` threads for numba's parallel loops (at most NUMBA_NUM_THREADS), set; >= 1."""
    n = max(1, min(n, int(getattr(numba.config, "NUMBA_NUM_THREADS", n))))
    if n > 1:
        numba.set_num_threads(n)
    return n


class FastRunner:
    """Runs blocks of steps of the kinematic or sde backend in compiled code.

    State arrays are updated in place: ``poses (B, 3)``, ``alive, lost (B,)``,
    ``returns (B,)``; with ``record`` the block's poses, readings, wheel speeds and alive
    flags are written to the given ``(nb, B, .)`` slices.
    """

    def __init__(
        self,
        backend: str,
        stimulus: Stimulus,
        controller: Controller,
        delta: float,
        wheelbase: float,
        noise_coefficients: tuple[float, float],
        sigma: FloatArray,
        h: float,
        terminate: bool,
        threads: int = 1,
        moving_only: bool = True,
    ) -> None:
        code = controller_code(controller)
        if code is None or not HAVE_NUMBA:
            raise ValueError("controller not supported by the compiled kernels")
        self.sde = backend == "sde"
        self.kind, self.cp = code
        self.st = stimulus.params_array()
        self.nc0, self.nc1 = noise_coefficients
        self.delta, self.d, self.h = delta, wheelbase, h
        self.sigma = np.ascontiguousarray(sigma, dtype=np.float64)
        self.terminate = terminate
        self.threads = threads
        self.moving_only = moving_only
        # the SIMD kernels: one source, a line or uniform RBF
        self.poly = rbf_poly(controller) if self.st.shape[0] == 1 else None
        sqrt_h = math.sqrt(h)
        self.par = np.array([self.nc0, self.nc1, delta, wheelbase, h, sqrt_h, 1.0 / sqrt_h])
        self._noise_key: tuple[int, bytes | None] | None = None
        self._noise = np.zeros(0, dtype=np.uint64)

    def _noise_columns(self, noise: NDArray[np.intp] | None, b: int) -> NDArray[np.uint64]:
        key = None if noise is None else noise.tobytes()
        if self._noise_key != (b, key):
            cols = np.arange(b) if noise is None else noise
            self._noise = np.ascontiguousarray(cols, dtype=np.uint64)
            self._noise_key = (b, key)
        return self._noise

    @property
    def vectorised(self) -> bool:
        """Whether the blocks run in the SIMD kernels of :mod:`bvphys.simd`."""
        return self.poly is not None

    def run(
        self,
        poses: FloatArray,
        alive: NDArray[np.bool_],
        lost: NDArray[np.bool_],
        returns: FloatArray,
        eps: FloatArray,
        rec: tuple[Any, Any, Any, Any] | None = None,
        noise: NDArray[np.intp] | None = None,
    ) -> None:
        """Advance the state through the block's steps; ``eps (steps, n_noise, 2)``, and
        vehicle b draws column ``noise[b]`` (default b) of it."""
        record = rec is not None
        if rec is None:
            z3 = np.empty((0, 0, 3))
            z2 = np.empty((0, 0, 2))
            rec = (z3, z2, z2, np.empty((0, 0), dtype=np.bool_))
        if self.poly is not None:
            kind, sc, cf = self.poly
            # one thread draws the noise (simulate.noise_blocks): the kernel is about as
            # fast as the draws, so it gets the others
            simd.run_block(
                _kernel_threads(self.threads - 1),
                self.sde,
                kind,
                cf.shape[2] > 1,  # own coefficients per vehicle
                poses,
                alive,
                lost,
                returns,
                np.ascontiguousarray(eps).reshape(eps.shape[0], -1),
                self._noise_columns(noise, poses.shape[0]),
                noise is None,
                self.sigma,
                self.st[0],
                sc,
                cf,
                self.par,
                self.terminate,
                self.moving_only,
                record,
                *rec,
            )
            return
        if noise is not None:
            eps = eps[:, noise]
        # the scalar kernel takes several times longer than the draws: all threads
        fn: Any = _block_parallel if _kernel_threads(self.threads) > 1 else _block_serial
        fn(
            self.sde,
            poses,
            alive,
            lost,
            returns,
            eps,
            self.sigma,
            self.st,
            self.kind,
            self.cp,
            self.nc0,
            self.nc1,
            self.delta,
            self.d,
            self.h,
            self.terminate,
            record,
            *rec,
            self.moving_only,
        )

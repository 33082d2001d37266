"""All compiled (numba) code of bvphys, behind one entry.

`plan` builds the typed `KernelPlan` of a run, `run_block` advances a
`BlockState` through a block of steps (SIMD kernels where they apply, scalar ones
otherwise), `supported` says whether a controller can run compiled, and
`wheel_forces` is the physics backend's drive and friction kernel. The numpy code
in `bvphys.sim` is the reference these agree with (to 1e-9, tested).

Modules: ``codes`` (controller kind codes), ``scalar`` (any number of sources),
``simd`` (one source, vectorised), ``rbfpoly`` (eq. 6 as a polynomial), ``vecmath``
(vectorisable exp, log and sincos), ``noise`` (the counter-based step noise), ``runner``
(the entry).
"""

from bvphys.kernels.runner import (
    BlockState,
    KernelPlan,
    Noise,
    Record,
    plan,
    run_block,
    supported,
)
from bvphys.kernels.scalar import wheel_forces

__all__ = [
    "BlockState",
    "KernelPlan",
    "Noise",
    "Record",
    "plan",
    "run_block",
    "supported",
    "wheel_forces",
]

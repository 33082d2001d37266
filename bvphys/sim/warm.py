"""The compiled kernels, compiled once and up front.

numba compiles a kernel on its first call and caches it on disk (``cache=True``), so a
fresh install's first run would pause for minutes, silently, wherever it first
simulates, and each worker process of a sweep would compile again. `ensure_compiled`
does it once, before any work, with one line saying so: it compiles (or loads) every
variant a command may run (`compile_all`: the SIMD and the scalar kernels, serial and
threaded, the seeker's twin, the physics forces), then leaves a marker in the user's
cache directory (``platformdirs``; ``BVPHYS_CACHE`` overrides it) keyed by the kernels'
source, numba's version and where bvphys is installed, so later runs skip it at once.
"""

from __future__ import annotations

import hashlib
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np


def _say(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def marker(parts: tuple[str, ...] = ()) -> Path:
    """The file that says this install's kernels (those of ``parts``, default `PARTS`)
    are compiled and cached."""
    import numba
    from platformdirs import user_cache_dir

    import bvphys.kernels as kernels

    src = Path(kernels.__file__).parent
    h = hashlib.sha256(f"{numba.__version__} {sys.version} {src} {parts or PARTS}".encode())
    for p in sorted(src.glob("*.py")):
        h.update(p.read_bytes())
    root = Path(os.environ.get("BVPHYS_CACHE") or user_cache_dir("bvphys"))
    return root / "kernels" / h.hexdigest()[:16]


def _cached() -> int:
    """How many of numba's cache index files the kernels have (a cache deleted since the
    marker was written is compiled again); a large number where numba's cache lives
    elsewhere (``NUMBA_CACHE_DIR``), which is not checked."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return 1 << 30
    import bvphys.kernels as kernels

    return len(list((Path(kernels.__file__).parent / "__pycache__").glob("*.nbi")))


def _recorded(done: Path) -> int:
    try:
        return int(done.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return 1 << 30


#: The parts of `compile_all` a command compiles up front: what nearly every run uses
#: (the kinematic backend). The ``sde`` variants (the SIMD kernels of the sde backend)
#: compile on their first use instead (about 90 s on 2 cores; measured with
#: `benchmarks/bench_compile.py`); the test session compiles them too.
PARTS = ("serial", "threaded", "others")


def compile_all(parts: tuple[str, ...] = PARTS) -> None:
    """Compile (or load from the on-disk cache) every kernel variant, in this process:
    ``serial`` the SIMD kernels (one source) and the scalar ones (two sources) on one
    thread, ``threaded`` the same on two, ``others`` the Bayesian seeker's twin and the
    physics wheel forces, ``sde`` the SIMD kernels' sde variants on one and two
    threads."""
    from bvphys.model.controllers import LinearController
    from bvphys.model.params import VehicleParams
    from bvphys.model.seeker import BayesSeeker
    from bvphys.model.stimulus import Source, Stimulus
    from bvphys.model.world import World
    from bvphys.sim.rollout import simulate

    two = World(stimulus=Stimulus((Source(), Source(centre=(1.0, 0.0)))))
    p0 = np.zeros((2, 3))
    for part, n in (("serial", 1), ("threaded", 2)):
        if part in parts:
            for world in (World(), two):  # the SIMD kernels, then the scalar ones
                simulate(world, LinearController(), p0, 0.1, 0.05, 0, sigma=0.1, threads=n)
    if "others" in parts:
        body = World(vehicle=VehicleParams(v_max=4.0))
        simulate(body, BayesSeeker.for_world(body, grid=5), p0, 0.1, 0.05, 0, sigma=0.1)
        simulate(World(), LinearController(), p0, 0.1, 0.05, 0, sigma=0.1, backend="physics")
    if "sde" in parts:
        for n in (1, 2):
            simulate(
                World(), LinearController(), p0, 0.1, 0.05, 0, sigma=0.1, backend="sde", threads=n
            )


#: What `ensure_compiled` says it compiles, and about how long it takes in seconds (2
#: cores, measured from a cold cache on 2026-12-20: 67-78 s and 102 s).
_WHAT = {PARTS: ("the numba kernels", 75), ("sde",): ("the sde backend's numba kernels", 100)}


def ensure_compiled(
    say: Callable[[str], None] | None = _say, parts: tuple[str, ...] = PARTS
) -> float | None:
    """Compile the kernels of ``parts`` once for this install (`compile_all`), saying so
    in one line before and one after (``say``; None: silently); at once when the marker
    says it is done. Returns the seconds it took, or None when nothing was to do (already
    compiled)."""
    done = marker(parts)
    if done.exists() and _cached() >= _recorded(done):
        return None
    what, seconds = _WHAT.get(parts, ("the numba kernels", 100))
    if say is not None:
        say(
            f"bvphys: compiling {what}, once for this install (about {seconds} s on 2 "
            "cores; cached for every later run) ..."
        )
    t = time.perf_counter()
    compile_all(parts)
    took = time.perf_counter() - t
    try:
        done.parent.mkdir(parents=True, exist_ok=True)
        done.write_text(f"{_cached()} cache indexes; compiled in {took:.0f} s\n")
    except OSError:  # a read-only cache: compile again next time, no harm
        pass
    if say is not None:
        say(f"bvphys: {what} compiled in {took:.0f} s")
    return took

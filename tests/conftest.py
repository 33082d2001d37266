"""Test configuration: headless pygame and matplotlib, fixed seeds."""

import os
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

# The tests import bvphys from this checkout (pytest puts the root of the `tests` package
# on sys.path). The processes they start (the CLI tests run the `bvphys` script) would
# import the installed copy instead: code that may be older than the checkout, and with a
# numba cache of its own, so a fresh environment compiled every kernel twice (about 2.5
# minutes of a cold run). Put the checkout first on their path too.
_CHECKOUT = str(Path(__file__).resolve().parent.parent)
os.environ["PYTHONPATH"] = os.pathsep.join(
    [_CHECKOUT, *(p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p)]
)

if os.environ.get("BVPHYS_TEST_WARM_KERNELS"):
    # Mutation testing (.ci/mutation) forks one process per mutant from a server that has
    # collected the tests: the compiled kernels loaded here, once, are inherited by every
    # mutant's process instead of each loading them from the on-disk cache again.
    from bvphys.sim.warm import compile_all

    compile_all()  # loaded into this process (not only cached): the forks inherit them


def pytest_sessionstart(session: object) -> None:
    """Compile (or load from the on-disk cache) every kernel the tests run, once, before
    the first test (`bvphys.sim.warm.ensure_compiled`, as the CLI does). In a fresh
    clone the cache is empty, and the CLI tests' processes (some killed at random
    points, some several at once) would each compile what it lacks; here it is written
    once, and they all load it."""
    import time

    from bvphys.sim.warm import ensure_compiled

    t = time.perf_counter()
    ensure_compiled(say=None)  # what every command compiles up front, and its marker
    ensure_compiled(say=None, parts=("sde",))  # and what the sde backend compiles on use
    took = time.perf_counter() - t
    if took > 5:
        print(f"\nbvphys: the numba kernels compiled in {took:.0f} s (cached for later runs)")

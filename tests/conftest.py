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
    from bvphys.kernels import HAVE_NUMBA

    if HAVE_NUMBA:
        from bvphys.kernels import warm_up

        warm_up()


def pytest_sessionstart(session: object) -> None:
    """Compile (or load from the on-disk cache) every kernel the tests run, once, before
    the first test. In a fresh clone the cache is empty, and the CLI tests' processes
    (some killed at random points, some several at once) would each compile what it
    lacks; here it is written once, and they all load it."""
    import time

    import numpy as np

    from bvphys.kernels import HAVE_NUMBA

    if not HAVE_NUMBA:
        return
    from bvphys.model.controllers import LinearController
    from bvphys.model.params import VehicleParams
    from bvphys.model.seeker import BayesSeeker
    from bvphys.model.stimulus import Source, Stimulus
    from bvphys.model.world import World
    from bvphys.sim.rollout import simulate

    t = time.perf_counter()
    two = World(stimulus=Stimulus((Source(), Source(centre=(1.0, 0.0)))))
    p0 = np.zeros((2, 3))
    for world in (World(), two):  # the SIMD kernels, then the scalar ones
        for threads in (1, 2):
            simulate(world, LinearController(), p0, 0.1, 0.05, 0, sigma=0.1, threads=threads)
    body = World(vehicle=VehicleParams(v_max=4.0))
    simulate(body, BayesSeeker.for_world(body, grid=5), p0, 0.1, 0.05, 0, sigma=0.1)
    simulate(World(), LinearController(), p0, 0.1, 0.05, 0, sigma=0.1, backend="physics")
    took = time.perf_counter() - t
    if took > 5:
        print(f"\nbvphys: the numba kernels compiled in {took:.0f} s (cached for later runs)")

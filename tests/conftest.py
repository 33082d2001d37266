"""Test configuration: headless pygame and matplotlib, fixed seeds."""

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

if os.environ.get("BVPHYS_TEST_WARM_KERNELS"):
    # Mutation testing (.ci/mutation) forks one process per mutant from a server that has
    # collected the tests: the compiled kernels loaded here, once, are inherited by every
    # mutant's process instead of each loading them from the on-disk cache again.
    from bvphys.kernels import HAVE_NUMBA

    if HAVE_NUMBA:
        from bvphys.kernels import warm_up

        warm_up()

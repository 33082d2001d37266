"""How long the numba kernels take to compile from a cold cache, by part and in all,
one process against two at once, and a fresh install's first ``bvphys run``.

Each measurement runs in fresh processes with ``NUMBA_CACHE_DIR`` and ``BVPHYS_CACHE``
pointed at empty temporary folders, so the real caches are neither used nor touched.

    python benchmarks/bench_compile.py [--first-run]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from datetime import date

PARTS = ("serial", "threaded", "others")


def _env(tmp: str) -> dict[str, str]:
    return os.environ | {"NUMBA_CACHE_DIR": f"{tmp}/numba", "BVPHYS_CACHE": f"{tmp}/bvphys"}


def _compile(parts: tuple[str, ...], tmp: str) -> subprocess.Popen[bytes]:
    code = f"from bvphys.sim.warm import compile_all; compile_all({parts!r})"
    return subprocess.Popen([sys.executable, "-c", code], env=_env(tmp))


def _timed(groups: list[tuple[str, ...]]) -> float:
    """Wall seconds of compiling ``groups`` in one process each, all at once, cold."""
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        procs = [_compile(g, tmp) for g in groups]
        for p in procs:
            if p.wait() != 0:
                raise SystemExit("a compile process failed")
        return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--first-run", action="store_true", help="also time a cold bvphys run")
    args = ap.parse_args()
    print(f"{date.today()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    for part in PARTS:
        print(f"  {part:<10} alone, one process: {_timed([(part,)]):6.1f} s", flush=True)
    print(f"  all parts, one process:      {_timed([PARTS]):6.1f} s", flush=True)
    two = [("serial", "others"), ("threaded",)]
    print(f"  all parts, two processes:    {_timed(two):6.1f} s  {two}", flush=True)
    if args.first_run:
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            cmd = [sys.executable, "-m", "bvphys", "run", "--out", f"{tmp}/out"]
            subprocess.run(cmd, env=_env(tmp), check=True, stdout=subprocess.DEVNULL)
            print(f"  first bvphys run (cold):     {time.perf_counter() - t:6.1f} s")


if __name__ == "__main__":
    main()

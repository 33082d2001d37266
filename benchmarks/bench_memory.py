"""Peak memory of ``bvphys evaluate --controller bayes --vehicles 4000`` against the
seeker's posterior.

``python benchmarks/bench_memory.py [--checkout DIR] [--vehicles N] [--grid G]``:
runs the same evaluation (sigma 0.1, the default start, 8 s, seed 0) with the naive line
and with the Bayesian seeker, each in a process of its own, and prints each process's
peak resident memory (``ru_maxrss``), the posterior's size (``N x G^2`` float64: 301 MB
at 4000 x 97^2), and the seeker's peak above the naive run's, over the posterior's size:
the run's own memory for the posterior, which one run that keeps its window (and a
compiled update in place) holds once. ``--checkout`` times another copy of bvphys (an
older commit's worktree) the same way. Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = """
import resource, sys
from bvphys.cli import main
code = main(sys.argv[1:])
print("peak_kib", resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)
sys.exit(code)
"""


ROOT = Path(__file__).resolve().parents[1]


def peak_mib(controller: str, n: int, checkout: str | None, extra: list[str]) -> float:
    """The peak resident memory (MiB) of one evaluation in a fresh process that imports
    bvphys from ``checkout`` (default: this repository), run outside any source tree."""
    env = dict(os.environ, PYTHONPATH=checkout or str(ROOT))
    args = [sys.executable, "-c", CHILD, "evaluate", "--controller", controller]
    args += ["--sigma", "0.1", "--vehicles", str(n), "--quiet", *extra]
    run = dict(capture_output=True, text=True, env=env, check=True, cwd=tempfile.gettempdir())
    p = subprocess.run(args, **run)  # type: ignore[call-overload]
    line = [ln for ln in p.stderr.splitlines() if ln.startswith("peak_kib")][-1]
    return int(line.split()[1]) / 1024


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkout", help="a bvphys source tree to measure instead of this one")
    ap.add_argument("--vehicles", dest="trajectories", type=int, default=4000)
    ap.add_argument("--grid", type=int, default=97, help="the seeker's cells per side")
    a = ap.parse_args(argv)
    extra: list[str] = []
    if a.grid != 97:
        f = tempfile.NamedTemporaryFile("w", suffix=".json", delete=False)
        json.dump({"type": "bayes", "grid": a.grid}, f)
        f.close()
        extra = ["--weights", f.name]
    naive = peak_mib("naive", a.trajectories, a.checkout, [])
    bayes = peak_mib("bayes", a.trajectories, a.checkout, extra)
    posterior = a.trajectories * a.grid**2 * 8 / 2**20
    where = a.checkout or "this checkout"
    print(f"{where}: evaluate, {a.trajectories} trajectories, grid {a.grid}")
    print(f"  peak resident memory: naive {naive:.0f} MiB, bayes {bayes:.0f} MiB")
    print(f"  the posterior: {posterior:.0f} MiB")
    print(f"  bayes above naive: {bayes - naive:.0f} MiB = {(bayes - naive) / posterior:.2f} x")


if __name__ == "__main__":
    main()

"""Learning curves over training seeds: success against environment steps.

    python benchmarks/bench_methods.py --methods ppo --sigmas 0.08 --seeds 0 1 2 \\
        --timesteps 1000000 --out runs.jsonl
    python examples/learning_curves.py runs.jsonl --out curves.png

Reads the JSON lines of ``bench_methods.py`` (each RL run carries its ``curve``: the
Table II validation success rate at each evaluation of SB3's ``EvalCallback``) and draws,
per method and sigma, every seed's curve thin, the mean across seeds bold and the band
between the worst and the best seed. Prints the final mean and worst per group.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path, help="bench_methods.py JSON lines")
    ap.add_argument("--out", type=Path, default=Path("learning_curves.png"))
    args = ap.parse_args(argv)
    groups: dict[tuple[str, float], list[list[tuple[int, float]]]] = defaultdict(list)
    for line in args.runs.read_text().splitlines():
        row = json.loads(line)
        if row.get("curve"):
            groups[(row["method"], row["sigma"])].append(row["curve"])
    if not groups:
        print(f"learning_curves: error: no run with a curve in {args.runs}")
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for (method, sigma), curves in sorted(groups.items()):
        n = min(len(c) for c in curves)  # the evaluations every seed reached
        steps = np.array([t for t, _ in curves[0][:n]])
        rates = 100 * np.array([[r for _, r in c[:n]] for c in curves])
        (line,) = ax.plot(steps, rates.mean(axis=0), lw=2, label=f"{method}, sigma {sigma:g}")
        ax.fill_between(
            steps, rates.min(axis=0), rates.max(axis=0), alpha=0.2, color=line.get_color()
        )
        for r in rates:
            ax.plot(steps, r, lw=0.6, alpha=0.5, color=line.get_color())
        print(
            f"{method} sigma {sigma:g}: {len(curves)} seeds, last evaluation at {steps[-1]} "
            f"steps: mean {rates[:, -1].mean():.1f}%, worst {rates[:, -1].min():.1f}%"
        )
    ax.set_xlabel("environment steps")
    ax.set_ylabel("validation success at 8 s, Table II start (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(title="mean over seeds; band: worst to best")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

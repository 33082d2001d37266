"""SPSA against CMA-ES on equal budgets (vehicle-steps), at sigma = 0.1 on the equally
weighted Table II objective (success at 8 s and 20 s): trains each, then evaluates on
the same held-out trajectories from the Table II start. Prints a table; the README's
"SPSA against the frontier" quotes it.

    python benchmarks/bench_optimizers.py [--vehicles 4000] [--out DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from bvphys.analysis.evaluate import TABLE2_START, evaluate
from bvphys.io.scenario import load_scenario
from bvphys.io.training import TrainParams
from bvphys.learn.trainer import Trainer


def steps(p: TrainParams) -> int:
    """Vehicle-steps of a run (every episode runs to t_f: no termination here)."""
    per = 2 * p.spsa.perturbations if p.optimizer == "spsa" else p.cmaes.population + 1
    return p.iterations * per * p.episodes * round(p.t_f / 0.05)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--vehicles", dest="trajectories", type=int, default=4000)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="bvphys-opt-"))
    spsa_sc = load_scenario("train/sigma_0.1")
    cma_sc = load_scenario("train/sigma_0.1_cmaes")
    spsa, cma = spsa_sc.training, cma_sc.training
    matched = round(steps(spsa) / steps(replace(cma, iterations=1)))
    runs = {
        "SPSA best (as shipped: ring starts)": (spsa_sc, spsa),
        "SPSA best, Table II start (CMA-ES's objective)": (
            spsa_sc,
            replace(spsa, start_pose=(-2.8, 1.2, 0.0), sigma_spread=0.0),
        ),
        f"CMA-ES, {matched} generations (SPSA's budget)": (
            cma_sc,
            replace(cma, iterations=matched),
        ),
        f"CMA-ES, {cma.iterations} generations (as shipped)": (cma_sc, cma),
        "SPSA best, Table II start, CMA-ES's budget": (
            spsa_sc,
            replace(
                spsa,
                start_pose=(-2.8, 1.2, 0.0),
                sigma_spread=0.0,
                iterations=round(steps(cma) / steps(replace(spsa, iterations=1))),
            ),
        ),
    }
    print(f"{'run':50s} {'Mvsteps':>8s} {'train s':>8s} {'8 s %':>12s} {'20 s %':>12s}")
    for i, (name, (sc, p)) in enumerate(runs.items()):
        t0 = time.perf_counter()
        ctrl = Trainer(sc, p, 2026, out / f"run{i}").run()
        dt = time.perf_counter() - t0
        res = []
        for j, dur in enumerate((8.0, 20.0)):
            rng = np.random.default_rng(np.random.SeedSequence(77, spawn_key=(j,)))
            row = evaluate(
                sc.world,
                ctrl,
                [0.1],
                start=TABLE2_START,
                trajectories=args.trajectories,
                duration=dur,
                h=0.05,
                rng=rng,
            )
            r = row[0]["success_rate"]
            res.append(f"{100 * r:5.1f} ± {200 * np.sqrt(r * (1 - r) / args.trajectories):3.1f}")
        print(f"{name:50s} {steps(p) / 1e6:8.0f} {dt:8.0f} {res[0]:>12s} {res[1]:>12s}", flush=True)


if __name__ == "__main__":
    main()

"""One training recipe over several seeds: how the README reports a learnt result.

Trains the scenario's ``[training]`` recipe once per seed, then judges every controller on
the same fresh trajectories from the Table II start (-2.8, 1.2, 0) at the scenario's
``[noise] sigma``: success (S >= 3.3) at 8 s and at 20 s, each on its own evaluation
seed (11 and 12), shared by all the seeds' controllers. Prints one row per seed, then
the mean and the worst seed (a learnt result is the recipe's spread over seeds, not its
best draw).

    python examples/training_seeds.py train/sigma_0.1_cmaes --seeds 0 1 2 3 4
    python examples/training_seeds.py train/sigma_0.1_filtered --seeds 0 1 2 3 4 --zero
"""

from __future__ import annotations

import argparse
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from bvphys.analysis.evaluate import TABLE2_START, evaluate
from bvphys.io.files import write_json
from bvphys.io.scenario import load_scenario
from bvphys.learn.trainer import Trainer

#: (duration in time units, evaluation seed) of the two judgements
JUDGED = ((8.0, 11), (20.0, 12))


def one_seed(
    name: str, seed: int, trajectories: int, zero: bool, keep: Path | None
) -> tuple[int, str, list[float]]:
    """Train seed ``seed`` of scenario ``name``; its success rates (fractions); the
    controller written to ``keep/seed{seed}.json`` if ``keep`` is given."""
    sc = load_scenario(name)
    with tempfile.TemporaryDirectory() as tmp:
        ctrl = Trainer(sc, sc.training, seed, tmp).run()
    sigma = sc.world.noise.sigma
    rows = [(sigma, t, s) for t, s in JUDGED] + ([(0.0, 8.0, 13)] if zero else [])
    rates = [
        evaluate(
            sc.world,
            ctrl,
            [sg],
            start=TABLE2_START,
            trajectories=trajectories,
            duration=t,
            rng=np.random.default_rng(s),
        )[0]["success_rate"]
        for sg, t, s in rows
    ]
    if keep is not None:
        write_json(keep / f"seed{seed}.json", ctrl.to_json())
    tau = getattr(getattr(ctrl, "filter", None), "tau", None)
    return seed, "" if tau is None else f"{tau:.2f}", rates


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("scenario")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--vehicles", dest="trajectories", type=int, default=4000)
    ap.add_argument("--jobs", type=int, default=2, help="trainings at once (processes)")
    ap.add_argument("--zero", action="store_true", help="also judge at sigma = 0 (8 s)")
    ap.add_argument("--keep", type=Path, default=None, help="write each controller here")
    args = ap.parse_args(argv)
    load_scenario(args.scenario)  # a bad name fails here, before any training
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.jobs) as ex:
        n = len(args.seeds)
        res = list(
            ex.map(
                one_seed,
                [args.scenario] * n,
                args.seeds,
                [args.trajectories] * n,
                [args.zero] * n,
                [args.keep] * n,
            )
        )
    heads = ["8 s", "20 s"] + (["sigma 0, 8 s"] if args.zero else [])
    print(f"| seed | tau | {' | '.join(heads)} |")
    print("|---" * (2 + len(heads)) + "|")
    for seed, tau, rates in res:
        print(f"| {seed} | {tau} | " + " | ".join(f"{100 * r:.1f}" for r in rates) + " |")
    table = np.array([r for *_, r in res]) * 100
    print("| mean | | " + " | ".join(f"{m:.1f}" for m in table.mean(axis=0)) + " |")
    print("| worst | | " + " | ".join(f"{m:.1f}" for m in table.min(axis=0)) + " |")
    print(f"{n} trainings and their judgements: {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()

"""The ladder's finer numbers (README, "The ladder to the information limit"): other
starts, and a larger training budget.

    python examples/ladder_extras.py starts OUT/ladder [--sigma 0.1]
    python examples/ladder_extras.py budget [--generations 200] [--seeds 5]

``starts`` judges the controllers a ladder run kept (``OUT/ladder/controllers``, from
``bvphys run paper/ladder`` or ``bvphys reproduce``), trained from the Table II start,
from five starts: success at 8 s, 1000 trajectories each, the mean over the training
seeds. ``budget`` trains the ``trend`` rung at sigma 0.1 with the scenario's recipe and
with ``--generations`` generations, on the same training seeds, and judges both on the
same 4000 held-out draws: mean, worst and best seed at 8 s.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

from bvphys.experiments.ladder_measure import measure
from bvphys.io.controllers import controller_from_json
from bvphys.io.files import read_json
from bvphys.io.scenario import load_scenario
from bvphys.learn.ladder import train
from bvphys.model.seeding import seed_of

#: (label, start pose x, y, theta): the training start, its mirror image and three others
STARTS = (
    ("Table II start", (-2.8, 1.2, 0.0)),
    ("its mirror image", (-2.8, -1.2, 0.0)),
    ("(-2.8, 0)", (-2.8, 0.0, 0.0)),
    ("(2, 2) heading -2 rad", (2.0, 2.0, -2.0)),
    ("(0, -3) heading 1.2 rad", (0.0, -3.0, 1.2)),
)
EVAL_SEED = 7


def starts(folder: Path, sigma: float, n: int) -> None:
    sc = load_scenario("paper/ladder")
    cache = folder / "controllers"
    print(f"| class | {' | '.join(label for label, _ in STARTS)} |")
    print("|---" * (1 + len(STARTS)) + "|")
    for rung in ("trend", "steer"):
        paths = sorted(cache.glob(f"{rung}_sigma{sigma:g}_seed*.json"))
        if not paths:
            raise SystemExit(f"no {rung} controllers at sigma {sigma:g} in {cache}")
        ctrls = [controller_from_json(read_json(p, "ladder controller")) for p in paths]
        cells = []
        for _, start in STARTS:
            ok = [
                measure(sc.world, c, sigma, n, EVAL_SEED, start=start, table1=False)["ok8"].mean()
                for c in ctrls
            ]
            cells.append(f"{100 * np.mean(ok):.1f}")
        print(f"| {rung} ({len(ctrls)} seeds) | " + " | ".join(cells) + " |")


def _one(job: tuple[int, int, int]) -> float:
    """Train ``trend`` (generations, training seed) and judge it on the held-out seed."""
    gens, seed, eval_seed = job
    sc = load_scenario("paper/ladder")
    lp = replace(sc.ladder, generations=gens)
    ctrl, _ = train("trend", sc.world, 0.1, lp.recipe(8.0), seed)
    return float(measure(sc.world, ctrl, 0.1, 4000, eval_seed, table1=False)["ok8"].mean())


def budget(generations: int, seeds: int, jobs: int) -> None:
    base = load_scenario("paper/ladder").ladder.generations
    ss = np.random.SeedSequence(0)
    train_seeds = [seed_of(c) for c in ss.spawn(seeds)]
    eval_seed = seed_of(np.random.SeedSequence([0, 1]))
    t0 = time.perf_counter()
    work = [(g, s, eval_seed) for g in (base, generations) for s in train_seeds]
    with ProcessPoolExecutor(jobs) as ex:
        res = np.array(list(ex.map(_one, work))).reshape(2, seeds) * 100
    for g, row in zip((base, generations), res):
        per = ", ".join(f"{v:.1f}" for v in row)
        print(
            f"trend, sigma 0.1, {g} generations: mean {row.mean():.1f}%, worst {row.min():.1f}, "
            f"best {row.max():.1f} (seeds: {per})"
        )
    print(f"{len(work)} trainings: {time.perf_counter() - t0:.0f} s")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    sub = ap.add_subparsers(dest="what", required=True)
    s = sub.add_parser("starts")
    s.add_argument("folder", type=Path)
    s.add_argument("--sigma", type=float, default=0.1)
    s.add_argument("--vehicles", dest="trajectories", type=int, default=1000)
    b = sub.add_parser("budget")
    b.add_argument("--generations", type=int, default=200)
    b.add_argument("--seeds", type=int, default=5)
    b.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    if args.what == "starts":
        starts(args.folder, args.sigma, args.trajectories)
    else:
        budget(args.generations, args.seeds, args.jobs)


if __name__ == "__main__":
    main()

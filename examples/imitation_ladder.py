"""The imitation rows of the ladder page (issue 36): students taught by the seeker
(``bvphys imitate``), judged as every rung is, beside their teacher on the same draws.

    python examples/imitation_ladder.py RUN_DIR [RUN_DIR ...] --sigma 0.1 [--trend DIR ...]

Each ``RUN_DIR`` holds a ``controller.json`` from ``bvphys imitate`` (one per training
seed, all at ``--sigma``). On 4000 held-out trajectories (noise seed 1000, none of them
seen in training) from the Table II start it prints, per student and for the seeker on
the same draws: success at 8 s and 20 s, the paired difference from the seeker at 8 s
(± 2 paired SE), the share that arrives by 20 s and the mean time to arrive (the first
time from which S >= 3.3 holds to 20 s, over the arrivals); then the students' success
at 8 s from four other starts and with the source moved to (0.8, -0.6) (1000
trajectories each, noise seed 1001). The summary line is the mean over the students ±
2 SE over seeds, and the worst; then, as the ladder pairs its classes, each
trajectory's success averaged over the seeds against the seeker's and (``--trend``:
run directories of ``bvphys train ... --rung trend``) the trend class's on the same
draws, the paired difference ± 2 paired SE.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bvphys.analysis.evaluate import arrival_times
from bvphys.analysis.stats import paired_se
from bvphys.experiments.ladder_measure import measure
from bvphys.experiments.ladder_starts import SHIFT, other_cases
from bvphys.io.controllers import controller_from_json
from bvphys.io.files import read_json
from bvphys.io.scenario import load_scenario
from bvphys.model.seeker import BayesSeeker
from bvphys.sim.rollout import simulate

TABLE2 = (-2.8, 1.2, 0.0)
H = 0.05


def arrival(world, ctrl, sigma: float, n: int, seed: int) -> tuple[float, float]:
    """(share arrived by 20 s, mean time to arrive over the arrivals) from Table II."""
    roll = simulate(world, ctrl, np.tile(TABLE2, (n, 1)), 20.0, H, seed, sigma=sigma)
    times = arrival_times(world.stimulus.value(roll.poses[..., 0], roll.poses[..., 1]), H)
    arrived = np.isfinite(times)
    return float(arrived.mean()), float(times[arrived].mean()) if arrived.any() else np.nan


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--sigma", type=float, required=True)
    ap.add_argument("--trajectories", type=int, default=4000)
    ap.add_argument("--trend", nargs="*", type=Path, default=[])
    args = ap.parse_args()
    sc = load_scenario("paper/ladder")
    world, sigma, n = sc.world, args.sigma, args.trajectories
    lp = sc.ladder
    seeker = BayesSeeker.for_world(world, grid=lp.grid, box=lp.box)
    teacher = measure(world, seeker, sigma, n, 1000, table1=False)
    t_arr = arrival(world, seeker, sigma, n, 1000)
    print(f"sigma {sigma:g}, {n} trajectories, Table II start")
    head = ["vehicle", "8 s", "20 s", "8 s minus the seeker (± 2 paired SE)"]
    print("| " + " | ".join([*head, "arrived by 20 s", "mean time to arrive"]) + " |")
    print("|---|---|---|---|---|---|")
    ok = (f"{100 * teacher[k].mean():.1f}" for k in ("ok8", "ok20"))
    print(f"| bayes (teacher) | {' | '.join(ok)} | - | {100 * t_arr[0]:.1f} | {t_arr[1]:.2f} |")
    *starts, (_, moved, shifted_start) = other_cases(world)  # the ladder's cases
    ahead = teacher["ok8"].astype(float)
    ok8, ok20, others, per = [], [], [], []
    for run in args.runs:
        ctrl = controller_from_json(read_json(run / "controller.json", "controller"), world=world)
        got = measure(world, ctrl, sigma, n, 1000, table1=False)
        mine = got["ok8"].astype(float)
        arr = arrival(world, ctrl, sigma, n, 1000)
        per.append(mine)
        ok8.append(mine.mean())
        ok20.append(got["ok20"].mean())
        cells = [f"{100 * mine.mean():.1f}", f"{100 * got['ok20'].mean():.1f}"]
        cells.append(f"{100 * (mine - ahead).mean():+.1f} ± {200 * paired_se(mine, ahead):.1f}")
        cells += [f"{100 * arr[0]:.1f}", f"{arr[1]:.2f}"]
        print(f"| {run.name} | " + " | ".join(cells) + " |")
        cases = [(w, p) for _, w, p in starts] + [(moved, TABLE2), (moved, shifted_start)]
        others.append(
            [
                measure(w, ctrl, sigma, 1000, 1001, start=p, table1=False)["ok8"].mean()
                for w, p in cases
            ]
        )
    k = len(ok8)
    for name, v in (("8 s", ok8), ("20 s", ok20)):
        v = np.asarray(v)
        se = v.std(ddof=1) / np.sqrt(k) if k > 1 else np.nan
        mean = f"mean {100 * v.mean():.1f} ± {200 * se:.1f} (2 SE over {k} seeds)"
        print(f"{name}: {mean}, worst {100 * v.min():.1f}")
    mine = np.mean(per, axis=0)
    rivals = [("bayes", ahead)]
    if args.trend:
        trend = []
        for d in args.trend:
            rung = controller_from_json(read_json(d / "controller.json", "trend"), world=world)
            trend.append(measure(world, rung, sigma, n, 1000, table1=False)["ok8"].astype(float))
        worst = 100 * np.min(np.mean(trend, axis=1))
        print(f"trend ({len(trend)} seeds): {100 * np.mean(trend):.1f}, worst {worst:.1f}")
        rivals.append(("trend", np.mean(trend, axis=0)))
    for name, other in rivals:
        diff = f"{100 * (mine - other).mean():+.1f} ± {200 * paired_se(mine, other):.1f}"
        print(f"students minus {name} (8 s, paired on the draws): {diff}")
    o = 100 * np.asarray(others)
    labels = [label for label, _, _ in starts]
    labels += [f"source at {SHIFT}, Table II start", "source and start moved together"]
    for j, label in enumerate(labels):
        print(
            f"  {label}: mean {o[:, j].mean():.1f}, range {o[:, j].min():.1f}-{o[:, j].max():.1f}"
        )


if __name__ == "__main__":
    main()

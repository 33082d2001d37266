"""Kinematic against sde for learnt controllers: the README's "Learnt controllers: a
second, larger gap" and its table "Trained on one backend, judged on both".

Both backends draw the same standard normals for the same seed, so every comparison is
paired: the per-trajectory difference of the success indicators (S >= 3.3 at the end)
has its own standard error. All judgements: Table II start (-2.8, 1.2, 0), 8 s, h 0.05,
evaluation seed 5.

    python examples/cross_backend.py gap CONTROLLER.json [...] [--sigma 0.1]
    python examples/cross_backend.py table [--jobs 2]

``gap`` judges one controller file on both backends, with the wheels clipped at zero
(MODEL.md) and without. ``table`` trains three recipes on each backend over several
seeds and judges each controller on both: CMA-ES on Table II success at 8 s (60
generations x 16 x 300 episodes, sigma 0.1, seeds 1-4), SPSA ``best``
(``train/sigma_0.08``, seeds 1-6) and SPSA ``best`` on the Table II objective (start,
8 s; seeds 1-4).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.analysis.evaluate import TABLE2_START
from bvphys.io.controllers import load_controller
from bvphys.io.scenario import load_scenario
from bvphys.learn.trainer import train_or_load
from bvphys.model.params import SUCCESS_THRESHOLD
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

H = 0.05
EVAL_SEED = 5
TABLE2 = {"t_f": 8.0, "reward_times": (8.0,), "start_pose": TABLE2_START}
#: (label, scenario, overrides, seeds)
RECIPES: tuple[tuple[str, str, dict[str, Any], tuple[int, ...]], ...] = (
    (
        "CMA-ES, 60 gen x 16 x 300 episodes, Table II objective, sigma 0.1",
        "train/sigma_0.1_cmaes",
        {**TABLE2, "iterations": 60, "episodes": 300},
        (1, 2, 3, 4),
    ),
    ("SPSA `best` (`train/sigma_0.08`), sigma 0.08", "train/sigma_0.08", {}, (1, 2, 3, 4, 5, 6)),
    (
        "SPSA `best` on the Table II objective (start, 8 s), sigma 0.08",
        "train/sigma_0.08",
        TABLE2,
        (1, 2, 3, 4),
    ),
)


def finals(world: World, ctrl: Any, sigma: float, n: int, backend: str) -> np.ndarray:
    """``(n,)`` true S at the final positions after 8 s from the Table II start."""
    p0 = np.tile(np.asarray(TABLE2_START, dtype=float), (n, 1))
    roll = simulate(world, ctrl, p0, 8.0, H, EVAL_SEED, sigma=sigma, backend=backend, record=False)
    fp = roll.final_poses
    return world.stimulus(fp[:, :2])


def paired(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Mean of ``a - b`` and its standard error (paired: one draw per trajectory)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return float(d.mean()), float(d.std(ddof=1) / np.sqrt(d.size))


def gap(paths: list[str], sigma: float, n: int) -> None:
    """Each controller on both backends, wheels clipped and not: success and final S."""
    for path in paths:
        ctrl = load_controller(path)
        for clip in (True, False):
            w = World()
            w = replace(w, vehicle=replace(w.vehicle, clip_wheels=clip))
            s = {b: finals(w, ctrl, sigma, n, b) for b in ("kinematic", "sde")}
            ok = {b: s[b] >= SUCCESS_THRESHOLD for b in s}
            d, se = paired(ok["kinematic"], ok["sde"])
            ds, ses = paired(s["kinematic"], s["sde"])
            print(
                f"{path} clip {clip}: success kinematic {100 * ok['kinematic'].mean():.1f}% "
                f"sde {100 * ok['sde'].mean():.1f}% (difference {100 * d:+.1f}, paired SE "
                f"{100 * se:.1f}); final S {ds:+.4f} (paired SE {ses:.4f}); {n} trajectories"
            )


def judged(job: tuple[str, dict[str, Any], str, int, int]) -> tuple[float, float]:
    """Train one (scenario, overrides, backend, seed) and judge it on both backends."""
    name, over, backend, seed, n = job
    sc = load_scenario(name)
    sc = replace(sc, training=replace(sc.training, backend=backend, **over))
    with tempfile.TemporaryDirectory() as tmp:
        ctrl = train_or_load(sc, Path(tmp), seed=seed)
    sigma = sc.world.noise.sigma
    return tuple(  # type: ignore[return-value]
        100 * float((finals(sc.world, ctrl, sigma, n, b) >= SUCCESS_THRESHOLD).mean())
        for b in ("kinematic", "sde")
    )


def table(n: int, jobs: int) -> None:
    t0 = time.perf_counter()
    work = [
        (label, name, over, backend, seed)
        for label, name, over, seeds in RECIPES
        for backend in ("kinematic", "sde")
        for seed in seeds
    ]
    with ProcessPoolExecutor(jobs) as ex:
        res = list(ex.map(judged, [(nm, ov, b, s, n) for _, nm, ov, b, s in work]))
    print("| optimiser, settings | trained on | on kinematic | on sde |")
    print("|---|---|---|---|")
    for label, _, _, seeds in RECIPES:
        for backend in ("kinematic", "sde"):
            rows = np.array(
                [r for (lb, _, _, b, _), r in zip(work, res) if lb == label and b == backend]
            )
            m, sd = rows.mean(axis=0), rows.std(axis=0, ddof=1)
            per = [", ".join(f"{v:.1f}" for v in rows[:, k]) for k in (0, 1)]
            head = label if backend == "kinematic" else ""
            print(
                f"| {head} seeds {seeds[0]}-{seeds[-1]} | {backend} | {m[0]:.1f} ({sd[0]:.1f}): "
                f"{per[0]} | {m[1]:.1f} ({sd[1]:.1f}): {per[1]} |"
            )
    print(f"{len(work)} trainings and their judgements: {time.perf_counter() - t0:.0f} s")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    sub = ap.add_subparsers(dest="what", required=True)
    g = sub.add_parser("gap")
    g.add_argument("controllers", nargs="+")
    g.add_argument("--sigma", type=float, default=0.1)
    t = sub.add_parser("table")
    t.add_argument("--jobs", type=int, default=2)
    for p in (g, t):
        p.add_argument("--vehicles", dest="trajectories", type=int, default=4000)
    args = ap.parse_args(argv)
    if args.what == "gap":
        gap(args.controllers, args.sigma, args.trajectories)
    else:
        table(args.trajectories, args.jobs)


if __name__ == "__main__":
    main()

"""A plain random-search baseline on the vector environment (no RL library needed).

    python examples/random_search.py --iterations 40

Random search over the RBF weights with ``action_mode="rbf"`` and the reach objective on
raw readings (``filter_tau=0``, so F is a plain vehicle-3a connection): each candidate F
is the action of every sub-environment (one batch of episodes, scaled to the action
space ``[-1, 1]`` by ``w_max``); keep the best, then evaluate it with `bvphys evaluate`.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from bvphys.envs import BraitenbergVectorEnv
from bvphys.io.files import write_json
from bvphys.model.controllers import RBFController


def episode_return(env: BraitenbergVectorEnv, w: np.ndarray, seed: int) -> float:
    env.reset(seed=seed)
    act = np.tile((w / env.params.w_max).astype(np.float32), (env.num_envs, 1))
    total = np.zeros(env.num_envs)
    alive = np.ones(env.num_envs, dtype=bool)
    for _ in range(env.params.max_steps):
        _, r, term, trunc, _ = env.step(act)
        total += np.where(alive, r, 0.0)
        alive &= ~(term | trunc)
        if not alive.any():
            break
    return float(total.mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--iterations", type=int, default=40)
    ap.add_argument("--sigma", type=float, default=0.08)
    ap.add_argument("--out", type=Path, default=Path("results/random_search"))
    args = ap.parse_args()
    env = BraitenbergVectorEnv(num_envs=256, sigma=args.sigma, action_mode="rbf", filter_tau=0)
    rng = np.random.default_rng(0)
    best_w = RBFController.fit_line().weights_array
    best = episode_return(env, best_w, 0)
    for k in range(args.iterations):
        cand = np.clip(best_w + rng.normal(0, 0.2, best_w.size), -10, 10)
        r = episode_return(env, cand, k + 1)
        if r > best:
            best, best_w = r, cand
        print(f"iteration {k + 1}: best return {best:.3f}")
    path = args.out / "controller.json"
    write_json(path, RBFController.fit_line().with_weights(best_w).to_json())
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "bvphys",
            "evaluate",
            "--controller",
            "rbf",
            "--weights",
            str(path),
            "--sigma",
            str(args.sigma),
            "--start",
            "-2.8",
            "1.2",
            "0",
            "--vehicles",
            "2000",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    print(json.loads(out.stdout)["results"][0])


if __name__ == "__main__":
    main()

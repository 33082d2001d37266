"""Train one PPO policy that every vehicle of a swarm shares, and judge it in crowds.

    pip install torch==2.13.0 '.[rl]'
    python examples/swarm_ppo.py --seed 0 --timesteps 1000000 --out swarm_ppo.json

`bvphys.envs.swarm_sb3.SwarmSB3VecEnv`: M = 8 physics worlds of N = 10 colliding
vehicles from the crowd ring (MODEL.md), sigma 0.1, h = 0.05, 8-s episodes, each
vehicle one of SB3's sub-environments (parameter sharing); observation the filtered
readings (tau 0.5 s) and no clock (with the time left and a start always the same
relative to the source, PPO learns an open-loop path instead), action forward speed and
turn (the single vehicle environment's ``unicycle`` mode). PPO: the settings of
`bvphys.envs.sb3.ppo_settings` with one episode (160 steps) per rollout. Judged after
training, deterministic, on fresh draws (seed 10000) at N = 1 (200 worlds of one),
10 (20 worlds) and 30 (7 worlds) on the ring it was trained on, and at N = 1 and 10 on
the ring through the Table I start (-2.8, 0, 0), which it never saw; two episodes
each: success = true S >= 3.3 at 8 s.
Prints one line per N; ``--out`` writes them as JSON. Reproducible: the same seed and
``--timesteps`` give the same JSON.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecMonitor

from bvphys.envs.sb3 import ppo_settings, without_log_folder
from bvphys.envs.swarm_sb3 import SwarmSB3VecEnv

SETTINGS: dict[str, Any] = {"sigma": 0.1, "h": 0.05, "t_f": 8.0}
#: the crowds judged: (vehicles per world, worlds, the pose the ring rotates): the ring
#: trained on (Table II's start) and one the policy never saw (Table I's)
JUDGED = (
    (1, 200, (-2.8, 1.2, 0.0)),
    (10, 20, (-2.8, 1.2, 0.0)),
    (30, 7, (-2.8, 1.2, 0.0)),
    (1, 200, (-2.8, 0.0, 0.0)),
    (10, 20, (-2.8, 0.0, 0.0)),
)


def judge(
    model: PPO, n: int, worlds: int, ring: tuple[float, float, float], episodes: int = 2
) -> dict[str, Any]:
    """The deterministic policy's success and mean final S over ``episodes`` episodes
    of ``worlds`` worlds of ``n`` on the ring through ``ring``, noise of seed 10000."""
    env = SwarmSB3VecEnv(worlds, n_vehicles=n, ring_start=ring, **SETTINGS)
    env.seed(10_000)
    obs = env.reset()
    ok: list[bool] = []
    s: list[float] = []
    for _ in range(episodes):
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, done, infos = env.step(action)
            if done.all():
                ok += [i["is_success"] for i in infos]
                s += [i["stimulus"] for i in infos]
                break
    return {
        "N": n,
        "ring": list(ring),
        "vehicles": len(ok),
        "success": float(np.mean(ok)),
        "final_S": float(np.mean(s)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timesteps", type=int, default=1_000_000)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    torch.set_num_threads(1)
    env = VecMonitor(SwarmSB3VecEnv(8, n_vehicles=10, **SETTINGS))
    env.seed(args.seed)
    kw = ppo_settings() | {"n_steps": 160, "batch_size": 1280}
    model = PPO("MlpPolicy", env, seed=args.seed, device="cpu", **kw)
    t = time.perf_counter()
    without_log_folder(model).learn(args.timesteps)
    wall = time.perf_counter() - t
    rows = [judge(model, n, m, ring) for n, m, ring in JUDGED]
    for r in rows:
        print(f"seed {args.seed}: ring through {tuple(r['ring'])}, N = {r['N']:3d}: "
              f"{100 * r['success']:.1f}% of {r['vehicles']}")  # fmt: skip
    print(f"({args.timesteps} steps, {wall:.0f} s of training)")
    if args.out:
        doc = {"seed": args.seed, "timesteps": args.timesteps, "settings": SETTINGS, "rows": rows}
        args.out.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()

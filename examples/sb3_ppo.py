"""Train PPO (Stable-Baselines3) on bvphys/Braitenberg3a-v0 and judge it in the environment.

    pip install torch==2.13.0 '.[rl]'     # SB3 and a CPU torch
    python examples/sb3_ppo.py --sigma 0.08 --out ppo.json      # 3 minutes of training

The environment is the default re-posed one (``objective="reach"``, ``action_mode=
"unicycle"``, readings low-pass filtered with tau = 0.5 s and started settled, time left
observed; 8-s episodes from ring starts 2-3.2 from the source). PPO settings (stated, not
tuned here beyond the issue's probe): ``MlpPolicy`` (two hidden layers of 64, tanh),
``log_std_init = -1`` (exploration noise 0.37 of the action range: the default 1.0 turns
the vehicle at random), 64 environments x 256 steps per rollout, minibatch 2048,
5 epochs, gamma 0.995, gae_lambda 0.95, learning rate 3e-4, clip 0.2.

PPO is not monotone, so every ``--check-every`` rollouts SB3's ``EvalCallback`` runs the
deterministic policy on 500 episodes from the Table II start (its own seed) and keeps
the best one. Training runs ``--timesteps N`` environment steps (reproducible: the same
seed and N give the same JSON, bit for bit, on any machine) or, without it, until the
wall-clock ``--budget-minutes`` are spent (SB3 has no time limit; a small callback adds
one). The kept policy is then evaluated on 2000 fresh episodes from the Table II start
(-2.8, 1.2, 0), success = true S >= 3.3 at 8 s, with its Wilson 95% interval. Prints one
line; ``--out OUT`` writes ``{"algorithm", "sigma", "timesteps", "success_rate",
"success_ci95", "validation", ...}`` (and ``wall_s`` in budget mode only, so that a
``--timesteps`` run's JSON depends on nothing but its inputs).

    python examples/sb3_ppo.py --timesteps 500000 --seed 0 --out a.json
    python examples/sb3_ppo.py --timesteps 500000 --seed 0 --out b.json   # same JSON
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import PPO

from bvphys.envs.evaluation import success_in_env
from bvphys.envs.sb3 import SB3VecEnv, learn_keeping_best, policy_of, ppo_settings
from bvphys.model.seeding import seed_of

FINAL_EPISODES = 2000


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sigma", type=float, default=0.08, help="sensor noise (default 0.08)")
    ap.add_argument("--timesteps", type=int, default=None, help="environment steps (reproducible)")
    ap.add_argument(
        "--budget-minutes", type=float, default=3.0, help="wall clock without --timesteps (3)"
    )
    ap.add_argument("--envs", type=int, default=64, help="sub-environments (default 64)")
    ap.add_argument("--check-every", type=int, default=4, help="rollouts between validations")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None, help="write the result here")
    ap.add_argument(
        "--save",
        type=Path,
        default=Path("results/ppo/model.zip"),
        help="where the kept model goes (default results/ppo/model.zip; load with PPO.load)",
    )
    args = ap.parse_args(argv)
    if not 0 <= args.sigma <= 1 or args.budget_minutes <= 0 or args.envs < 1:
        print("sb3_ppo: error: need 0 <= --sigma <= 1, --budget-minutes > 0, --envs >= 1")
        return 2
    if args.timesteps is not None and args.timesteps < 1:
        print("sb3_ppo: error: --timesteps must be >= 1")
        return 2
    if args.out is not None and not args.out.parent.is_dir():
        print(f"sb3_ppo: error: folder {args.out.parent} does not exist; create it first")
        return 2
    if args.save.exists() and args.save.is_dir():
        print(f"sb3_ppo: error: --save {args.save} is a folder; name a .zip file")
        return 2
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    env = SB3VecEnv(num_envs=args.envs, sigma=args.sigma)
    model = PPO("MlpPolicy", env, seed=args.seed, verbose=0, device="cpu", **ppo_settings())
    budget = None if args.timesteps is not None else 60.0 * args.budget_minutes
    every = args.check_every * ppo_settings()["n_steps"]
    model, steps, curve = learn_keeping_best(
        model, args.sigma, every, args.seed, args.timesteps, budget
    )
    wall = time.perf_counter() - t0
    res = success_in_env(
        policy_of(model),
        FINAL_EPISODES,
        seed=seed_of(np.random.SeedSequence([args.seed, 2])),
        sigma=args.sigma,
    )
    out = {
        "algorithm": "PPO (stable-baselines3)",
        "sigma": args.sigma,
        "timesteps": steps,
        "kept_timesteps": int(model.num_timesteps),  # when the kept policy was evaluated
        "success_rate": res.rate,
        "success_ci95": list(res.ci95),
        "episodes": res.n,
        "validation": [{"timesteps": t, "success_rate": r} for t, r in curve],
        "settings": {k: v for k, v in ppo_settings().items() if k != "policy_kwargs"}
        | {"log_std_init": -1.0, "num_envs": args.envs},
    }
    print(
        f"PPO sigma {args.sigma}: {100 * res.rate:.1f}% "
        f"[{100 * res.ci95[0]:.1f}, {100 * res.ci95[1]:.1f}] at 8 s over {res.n} episodes "
        f"from the Table II start; {steps} steps in {wall:.0f} s"
    )
    if args.timesteps is None:
        out["wall_s"] = round(wall, 1)
    args.save.parent.mkdir(parents=True, exist_ok=True)  # inputs checked above
    model.save(args.save)
    print(f"model: {args.save}")
    if args.out is not None:
        tmp = args.out.with_suffix(args.out.suffix + ".tmp")
        tmp.write_text(json.dumps(out, indent=2))
        tmp.replace(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

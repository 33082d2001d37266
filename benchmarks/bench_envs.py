"""Vector environment speed: env-steps per second with 4096 sub-environments, one core.

``python benchmarks/bench_envs.py``; the policy is the naive line applied to the
observations (so the time includes computing actions). Prints figures only.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

import bvphys.envs  # noqa: F401  (registers bvphys/Braitenberg3a-v0)


def main() -> None:
    for n in (256, 4096):
        env = gym.make_vec("bvphys/Braitenberg3a-v0", num_envs=n)
        obs, _ = env.reset(seed=0)
        steps = 400
        t = time.perf_counter()
        for _ in range(steps):
            act = np.clip(4.0 - obs, 0.0, 4.0)
            obs, *_ = env.step(act)
        dt = time.perf_counter() - t
        print(
            f"{n:5d} sub-environments: {n * steps / dt / 1e6:.2f} M env-steps/s "
            f"(autoreset included)"
        )


if __name__ == "__main__":
    main()

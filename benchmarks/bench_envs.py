"""Vector environment speed: env-steps per second, one core, 256 and 4096 sub-environments.

``python benchmarks/bench_envs.py``. Each configuration steps 400 times (2.5 episodes,
autoresets included) with a policy computed from the observations, so the time includes
computing actions: the default environment (reach, unicycle, filtered readings) steers
by the observed difference; the paper's (eq. 11, raw readings, wheels) drives the naive
line. Target (issue 18): at least 2 M env-steps/s at 4096. Prints figures only.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from bvphys.envs import BraitenbergVectorEnv  # noqa: E402
from bvphys.envs.evaluation import line_policy  # noqa: E402


def steer(obs: np.ndarray) -> np.ndarray:
    """Full speed, turning towards the brighter side (a hand-written unicycle policy)."""
    act = np.empty((len(obs), 2), dtype=np.float32)
    act[:, 0] = 1.0
    np.clip(-obs[:, 1], -1.0, 1.0, out=act[:, 1])
    return act


CONFIGS = {
    "default (reach, unicycle, tau 0.5)": ({}, steer),
    "paper (eq. 11, wheels, raw)": (
        {"objective": "paper", "action_mode": "wheels"},
        line_policy(),
    ),
    "default, same_step autoreset": ({"autoreset_mode": "same_step"}, steer),
}


def main() -> None:
    for name, (kwargs, policy) in CONFIGS.items():
        for n in (256, 4096):
            env = BraitenbergVectorEnv(n, sigma=0.08, **kwargs)
            obs, _ = env.reset(seed=0)
            steps = 400
            t = time.perf_counter()
            for _ in range(steps):
                obs, *_ = env.step(policy(obs))
            dt = time.perf_counter() - t
            print(f"{name:38s} {n:5d} envs: {n * steps / dt / 1e6:5.2f} M env-steps/s")


if __name__ == "__main__":
    main()

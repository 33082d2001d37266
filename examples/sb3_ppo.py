"""Train PPO (Stable-Baselines3) on the batched Braitenberg environment, distil the policy
into an RBF connection function, and evaluate that with `bvphys evaluate`.

    pip install '.[rl]'            # stable-baselines3 and torch (CPU is fine)
    python examples/sb3_ppo.py --timesteps 200000 --out results/ppo

The policy sees the two noisy readings and commands the two wheel speeds. A vehicle 3a
connection has v_l = F(s_l), v_r = F(s_r); we read F off the trained policy at symmetric
readings (s, s), fit the paper's 11-neuron RBF to it by least squares, and hand that to
`bvphys evaluate` (Tables I and II figures at sigma = 0.08 and 0.1).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv

from bvphys.envs import BraitenbergVectorEnv
from bvphys.io.files import write_json
from bvphys.model.controllers import RBFController


class SB3Adapter(VecEnv):
    """Stable-Baselines3's VecEnv interface over one BraitenbergVectorEnv (one batch).

    The policy acts in [-1, 1]^2 (SB3's advice for Box actions), mapped to wheel speeds
    in [0, v_max]^2: an untrained policy (mean 0) drives at half speed instead of
    standing still."""

    def __init__(self, env: BraitenbergVectorEnv, seed: int) -> None:
        self.env = env
        self._seed = seed
        self._actions: np.ndarray | None = None
        act = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        super().__init__(env.num_envs, env.single_observation_space, act)

    def reset(self) -> np.ndarray:
        obs, _ = self.env.reset(seed=self._seed)
        return obs.astype(np.float32)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = to_wheels(actions, self.env.params.v_max)

    def step_wait(self) -> Any:
        obs, rew, term, trunc, _ = self.env.step(self._actions)
        done = term | trunc
        # SB3 expects the terminal observation and a reset in the same step; the
        # environment resets on the next step (Gymnasium NEXT_STEP), so we pass the last
        # observation as the terminal one and let the next step return the reset one.
        infos = [
            {"terminal_observation": o.astype(np.float32), "TimeLimit.truncated": bool(t)}
            if d
            else {}
            for o, d, t in zip(obs, done, trunc)
        ]
        return obs.astype(np.float32), rew.astype(np.float32), done, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.env, attr_name)] * self.num_envs

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any) -> list[Any]:
        return [getattr(self.env, method_name)(*args, **kw)]

    def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
        return [False] * self.num_envs


def to_wheels(actions: np.ndarray, v_max: float) -> np.ndarray:
    """Policy actions in [-1, 1] -> wheel speeds in [0, v_max]."""
    a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
    return 0.5 * (a + 1.0) * v_max


def distil(model: PPO) -> RBFController:
    """Fit the 11-neuron RBF to the policy's left wheel at symmetric readings (s, s)."""
    s = np.linspace(0.0, 4.0, 201)
    obs = np.stack([s, s], axis=1).astype(np.float32)
    act, _ = model.predict(obs, deterministic=True)
    f = to_wheels(np.asarray(act), 4.0)[:, 0]
    base = RBFController.fit_line()
    w, *_ = np.linalg.lstsq(base.basis(s), f, rcond=None)
    return base.with_weights(w)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--timesteps", type=int, default=200_000)
    ap.add_argument("--sigma", type=float, default=0.08)
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("results/ppo"))
    args = ap.parse_args()
    env = SB3Adapter(BraitenbergVectorEnv(num_envs=args.envs, sigma=args.sigma), args.seed)
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=1024, seed=args.seed, verbose=0)
    model.learn(total_timesteps=args.timesteps)
    ctrl = distil(model)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "controller.json"
    write_json(
        path,
        {
            **ctrl.to_json(),
            "meta": {"algorithm": "PPO (stable-baselines3)", "timesteps": args.timesteps},
        },
    )
    print(f"distilled controller: {path}")
    res = subprocess.run(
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
            "0.08",
            "0.1",
            "--start=-2.8,1.2,0",
            "--trajectories",
            "2000",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    for row in json.loads(res.stdout)["results"]:
        print(
            f"sigma {row['sigma']:.2f}: success {100 * row['success_rate']:.1f}% "
            f"{[round(100 * v, 1) for v in row['success_ci95']]}, "
            f"S at mean final position {row['stimulus_at_mean_final_position']:.3f}"
        )


if __name__ == "__main__":
    main()

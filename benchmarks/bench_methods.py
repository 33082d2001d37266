"""Methods on equal wall-clock budgets: Table II success at 8 s from (-2.8, 1.2, 0).

    python benchmarks/bench_methods.py [--budgets 1 5 10] [--sigmas 0.08 0.1]
        [--methods naive line spsa cmaes ppo rppo sac] [--out bench_methods.jsonl]

Each (method, sigma, budget) trains within ``budget`` minutes of wall clock on one core
(numba and torch limited to one thread), then is judged on 2000 fresh episodes from the
Table II start at that sigma (seed 77, Wilson 95% interval):

- ``naive``: the line v = 4 - s (no training).
- ``line``: the best a of v = a (4 - s) on a grid (`bvphys.analysis.baseline`), chosen on
  the Table II objective at 8 s (4000 trajectories per a), which takes seconds.
- ``spsa``: the ``best`` preset (`train/sigma_0.1` with sigma replaced); its step
  schedule needs the number of iterations, so a 3-iteration probe times one and the run
  gets as many as fill 90% of the budget (capped at the preset's 300).
- ``cmaes``: the ``cmaes`` preset (`train/sigma_0.1_cmaes`, sigma replaced), generations
  until the budget is spent.
- ``ppo``: `examples/sb3_ppo.py`'s settings and keep-the-best validation (SB3's
  ``EvalCallback`` on 500 episodes from the Table II start every 4 rollouts).
- ``rppo``: sb3-contrib's ``RecurrentPPO`` (issue 36's model-free RL recipe for a
  learnt memory): ``MlpLstmPolicy`` with an LSTM of `LSTM_UNITS` units for the actor
  and one for the critic, on the **raw** readings (``filter_tau = 0``: the memory is
  the network's to learn, not a designed filter), PPO's settings otherwise, the same
  keep-the-best validation; judged with its LSTM state carried and restarted where each
  episode starts (`bvphys.envs.sb3.recurrent_policy_of`), from the Table II start and
  from its mirror image ``(-2.8, -1.2, 0)`` (``mirror_success_rate``: the LSTM is not
  mirror-symmetric by construction, so a learnt handedness shows as a difference).
- ``sac``: SB3's SAC, 16 environments, buffer 10^6, batch 256, learning starts 10^4,
  one gradient step per vector step, gamma 0.995, the same keep-the-best validation
  every 1250 vector steps (20 000 env-steps).

``--timesteps N`` trains the RL methods for N env-steps instead of the budget (the run
is then reproducible on any machine); ``--seeds`` runs each RL cell for several training
seeds (a learnt result is reported over seeds: mean and worst).

F controllers (naive, line, spsa, cmaes) are evaluated with :func:`bvphys.analysis.
evaluate` on the kinematic model, RL policies in the environment itself
(:func:`bvphys.envs.evaluation.success_in_env`; the naive line agrees between the two
within their error). Results go to ``--out`` as JSON lines, one per run, appended
atomically; a run already there is skipped, so a killed benchmark resumes.
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from bvphys.analysis.baseline import grid_search  # noqa: E402
from bvphys.analysis.evaluate import TABLE2_START, evaluate  # noqa: E402
from bvphys.io.scenario import Scenario, load_scenario  # noqa: E402
from bvphys.learn.trainer import Trainer  # noqa: E402
from bvphys.model.controllers import Controller, LinearController  # noqa: E402

EPISODES = 2000
METHODS = ("naive", "line", "spsa", "cmaes", "ppo", "rppo", "sac")
RL = ("ppo", "rppo", "sac")
#: the recurrent PPO's LSTM units (actor and critic each; issue 36 asks 8-32)
LSTM_UNITS = 32
MIRROR_START = (TABLE2_START[0], -TABLE2_START[1], -TABLE2_START[2])


def with_sigma(sc: Scenario, sigma: float) -> Scenario:
    world = replace(sc.world, noise=replace(sc.world.noise, sigma=sigma))
    return replace(sc, world=world)


def judge_f(ctrl: Controller, sigma: float) -> tuple[float, tuple[float, float]]:
    rng = np.random.default_rng(np.random.SeedSequence(77))
    row = evaluate(
        load_scenario("paper/table2").world,
        ctrl,
        [sigma],
        start=TABLE2_START,
        trajectories=EPISODES,
        duration=8.0,
        h=0.05,
        rng=rng,
    )[0]
    return row["success_rate"], tuple(row["success_ci95"])  # type: ignore[return-value]


def run_f(method: str, sigma: float, budget_s: float) -> tuple[Controller, dict[str, Any]]:
    t0 = time.perf_counter()
    if method == "naive":
        return LinearController(), {}
    if method == "line":
        res = grid_search(
            load_scenario("paper/table2").world,
            sigma,
            durations=(8.0,),
            trajectories=4000,
            trials=4000,  # Table II's count per a: with the paper's 50 the choice is noise
        )
        a = float(res["best"]["table2@8"]["a"])
        return LinearController(a=a), {"a": a}
    name = "train/sigma_0.1" if method == "spsa" else "train/sigma_0.1_cmaes"
    sc = with_sigma(load_scenario(name), sigma)
    p = sc.training
    out = Path(tempfile.mkdtemp(prefix=f"bvphys-{method}-"))
    if method == "spsa":
        probe = Trainer(sc, replace(p, iterations=3), 2026, out / "probe")
        st = probe.fresh()
        for _ in range(3):
            probe.iteration(st)
        per = (time.perf_counter() - t0) / 3
        p = replace(p, iterations=max(1, min(p.iterations, int(0.9 * budget_s / per))))
    else:
        p = replace(p, iterations=10**6)
    tr = Trainer(sc, p, 2026, out / "run")
    state = tr.fresh()
    while state.k < p.iterations and time.perf_counter() - t0 < budget_s:
        tr.iteration(state)
    ctrl = tr.controller_of(state.phi)
    return ctrl, {"iterations": state.k}


def run_rl(
    method: str, sigma: float, budget_s: float, timesteps: int | None, seed: int
) -> tuple[float, tuple[float, float], dict]:
    import torch
    from stable_baselines3 import PPO, SAC

    from bvphys.envs.evaluation import success_in_env
    from bvphys.envs.sb3 import (
        SB3VecEnv,
        learn_keeping_best,
        policy_of,
        ppo_settings,
        recurrent_policy_of,
    )

    torch.set_num_threads(1)
    env_kw: dict[str, Any] = {}
    if method == "ppo":
        env = SB3VecEnv(num_envs=64, sigma=sigma)
        model: Any = PPO("MlpPolicy", env, seed=seed, device="cpu", **ppo_settings())
        every = 4 * ppo_settings()["n_steps"]
    elif method == "rppo":
        from sb3_contrib import RecurrentPPO

        env_kw = {"filter_tau": 0.0}
        env = SB3VecEnv(num_envs=64, sigma=sigma, **env_kw)
        kw = ppo_settings()
        kw["policy_kwargs"] = kw["policy_kwargs"] | {"lstm_hidden_size": LSTM_UNITS}
        model = RecurrentPPO("MlpLstmPolicy", env, seed=seed, device="cpu", **kw)
        every = 4 * kw["n_steps"]
    else:
        env = SB3VecEnv(num_envs=16, sigma=sigma)
        model = SAC(
            "MlpPolicy",
            env,
            seed=seed,
            device="cpu",
            batch_size=256,
            gamma=0.995,
            learning_starts=10_000,
            train_freq=1,
            gradient_steps=1,
        )
        every = 1250
    budget = None if timesteps else budget_s
    model, steps, curve = learn_keeping_best(
        model, sigma, every, seed, timesteps or None, budget, **env_kw
    )
    policy = recurrent_policy_of(model) if method == "rppo" else policy_of(model)
    res = success_in_env(policy, EPISODES, seed=77, sigma=sigma, **env_kw)
    extra: dict[str, Any] = {"timesteps": steps, "validations": len(curve), "curve": curve}
    if method == "rppo":
        mirror = success_in_env(policy, EPISODES, 78, MIRROR_START, sigma=sigma, **env_kw)
        extra["mirror_success_rate"] = mirror.rate
    return res.rate, res.ci95, extra


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budgets", type=float, nargs="+", default=[1.0, 5.0, 10.0])
    ap.add_argument("--sigmas", type=float, nargs="+", default=[0.08, 0.1])
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    ap.add_argument("--out", type=Path, default=Path("bench_methods.jsonl"))
    ap.add_argument(
        "--timesteps",
        type=int,
        default=None,
        help="RL methods: this many env-steps instead of the wall-clock budget (reproducible)",
    )
    ap.add_argument("--seeds", type=int, nargs="+", default=[0], help="RL training seeds")
    args = ap.parse_args()
    done = set()
    if args.out.exists():
        for line in args.out.read_text().splitlines():
            r = json.loads(line)
            done.add((r["method"], r["sigma"], r["budget_min"], r.get("seed", 0)))
    for budget in args.budgets:
        for sigma in args.sigmas:
            for method in args.methods:
                for seed in args.seeds if method in RL else [0]:
                    if (method, sigma, budget, seed) in done:
                        continue
                    run_one(args, method, sigma, budget, seed)


def run_one(args: argparse.Namespace, method: str, sigma: float, budget: float, seed: int) -> None:
    """Train and judge one (method, sigma, budget, seed); append its JSON line."""
    t0 = time.perf_counter()
    if method in RL:
        rate, ci, extra = run_rl(method, sigma, 60 * budget, args.timesteps, seed)
    else:
        ctrl, extra = run_f(method, sigma, 60 * budget)
        rate, ci = judge_f(ctrl, sigma)
    row = {
        "method": method,
        "sigma": sigma,
        "budget_min": budget,
        "seed": seed,
        "wall_s": round(time.perf_counter() - t0, 1),
        "success_rate": rate,
        "success_ci95": list(ci),
        **extra,
    }
    with open(args.out, "a") as fh:  # one line per run: a torn run leaves none
        fh.write(json.dumps(row) + "\n")
    print(
        f"{method:6s} sigma {sigma:.2f} budget {budget:4.0f} min: "
        f"{100 * rate:5.1f}% [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}] "
        f"seed {seed} ({row['wall_s']:.0f} s) "
        f"{ {k: v for k, v in extra.items() if k != 'curve'} }",
        flush=True,
    )


if __name__ == "__main__":
    main()

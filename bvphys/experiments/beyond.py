"""Beyond the paper: controllers that low-pass filter their sensors (kind ``beyond``).

1. The best filtered line ``a (4 - s~)``: a grid over ``a`` and the filter's ``tau``,
   chosen on Table II success at 8 s at the last sigma (its own noise); the same grid
   gives, per tau, the best line's success at ``tau_sigmas``: the lag-versus-noise
   trade-off (a plot of success against tau).
2. Tables I and II at every experiment sigma, from the paper's starts, for the naive
   line, the paper's RBF column, our best unfiltered controller, the filtered learnt
   controller and the best filtered line (held-out noise, the same for every controller
   at a sigma).
3. The frontier with the filter: CMA-ES on Table II success at 8 s from the Table II
   start, with and without a learnt tau, on equal budgets at ``frontier_sigmas``; a plot
   of success at 8 s against sigma beside the references and the paper.
4. Verdicts at the last sigma: does the filtered learnt controller reach the paper's
   88% at 8 s (``beyond``: more than 2 combined SE above; ``within``; ``below``), and
   does it beat our best unfiltered controller.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.analysis.evaluate import (
    TABLE1_START,
    TABLE2_START,
    arrivals,
    evaluate,
)
from bvphys.analysis.stats import VERDICT_Z, binomial_se, paired_se, verdict
from bvphys.errors import BvphysError
from bvphys.experiments.common import Result, RunContext, Table, get_controller, rows_at
from bvphys.io.beyond import BeyondParams
from bvphys.io.controllers import controller_from_json
from bvphys.io.scenario import Scenario
from bvphys.learn.sweep import make_executor, sweep
from bvphys.model.controllers import LinearController
from bvphys.model.filters import filter_of
from bvphys.model.protocol import Controller
from bvphys.model.seeding import seed_of
from bvphys.viz.plots import beyond_frontier_figure, frontier_figure, save_figure, tau_figure

T8 = 8.0


def _success_at(
    scenario: Scenario,
    ctrl: Controller,
    sigma: float,
    n: int,
    seed: int,
    durations: tuple[float, ...] = (T8,),
    threads: int = 1,
) -> list[float]:
    """Table II success at each of ``durations`` of one run from the Table II start on
    noise ``seed``, with the scenario's step and backend (``threads`` kernel threads:
    the number does not depend on them)."""
    rows = rows_at(scenario, ctrl, sigma, n, seed, durations, TABLE2_START, threads)
    return [r.success_rate for r in rows]


def _success(
    scenario: Scenario, ctrl: Controller, sigma: float, n: int, seed: int, threads: int = 1
) -> float:
    return _success_at(scenario, ctrl, sigma, n, seed, (T8,), threads)[0]


def _outcomes(
    scenario: Scenario, ctrl: Controller, sigma: float, n: int, rng: np.random.Generator
) -> NDArray[np.bool_]:
    """``(n,)`` each trajectory's Table II success at 8 s (what `evaluate` counts,
    per trajectory: the verdicts pair controllers on the same draws)."""
    got = arrivals(
        scenario.world,
        ctrl,
        np.tile(TABLE2_START, (n, 1)),
        (T8,),
        scenario.sim.h,
        rng,
        window=0.0,
        sigma=sigma,
        backend=scenario.sim.backend,
    )
    return got.success(scenario.world)[0]


def _line(a: float, tau: float) -> LinearController:
    return LinearController(a, 4.0, filter_of(tau))


def line_grid(
    scenario: Scenario, bp: BeyondParams, sigmas: list[float], seed: int, threads: int = 1
) -> dict[float, list[dict[str, Any]]]:
    """Success at 8 s of every (a, tau) at each sigma, on the same noise (paired), with
    ``threads`` kernel threads."""
    out: dict[float, list[dict[str, Any]]] = {}
    for i, sigma in enumerate(sigmas):
        s = seed_of(np.random.SeedSequence([seed, i]))
        n = bp.select_trajectories
        out[sigma] = [
            {
                "a": a,
                "tau": tau,
                "success": _success(scenario, _line(a, tau), sigma, n, s, threads),
            }
            for tau in bp.taus
            for a in bp.lines
        ]
    return out


def _frontier(
    scenario: Scenario, bp: BeyondParams, out: Path, ctx: RunContext, seed: int
) -> list[dict[str, Any]]:
    """CMA-ES with and without the learnt filter at ``frontier_sigmas``: the controllers."""
    base: dict[str, Any] = {
        "iterations": bp.generations,
        "episodes": bp.episodes,
        "cmaes": {"population": bp.population},
        "t_f": T8,
        "reward_times": (T8,),
    }
    groups = {
        "CMA-ES, F(s)": base,
        "CMA-ES, F(s~) and tau": base | {"filter_tau": bp.tau0, "learn_tau": True},
    }
    points = []
    pool = make_executor(ctx.scheduler, ctx.workers)
    try:
        for i, (name, over) in enumerate(groups.items()):
            label = "filtered" if over.get("learn_tau") else "unfiltered"
            summary = sweep(
                scenario.raw,
                bp.frontier_sigmas,
                1,
                out / "runs" / label,
                seed_of(np.random.SeedSequence([seed, i])),
                pool,
                "cmaes",
                over,
            )
            for r in summary["results"]:
                points.append({"name": name, "sigma": r["sigma"], "controller": r["controller"]})
    finally:
        pool.close()
    return points


def run(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    ex = scenario.experiment
    bp = scenario.beyond.quick() if ctx.quick else scenario.beyond
    n1 = min(ex.trajectories, 500) if ctx.quick else ex.trajectories
    n2 = min(ex.trials_large, 500) if ctx.quick else ex.trials_large
    sigmas = list(ex.sigmas)
    last = sigmas[-1]
    for key in (bp.unfiltered, bp.filtered):
        if key not in ex.controllers:
            raise BvphysError(
                f"{scenario.path}: beyond names controller {key!r}; list it in "
                "experiment.controllers"
            )
    grid_ss, eval_ss, train_ss, front_ss = ss.spawn(4)
    grid_sigmas = sorted({*bp.tau_sigmas, last})
    grid = line_grid(scenario, bp, grid_sigmas, seed_of(grid_ss), ctx.threads)
    best_line = max(grid[last], key=lambda g: g["success"])
    ctrls: dict[str, Controller] = {
        name: get_controller(scenario, name, ctx) for name in ex.controllers
    }
    ctrls[f"best filtered line a={best_line['a']:g}, tau={best_line['tau']:g}"] = _line(
        best_line["a"], best_line["tau"]
    )
    # Tables I and II: every controller on the same held-out noise at a sigma
    seeds = [seed_of(c) for c in eval_ss.spawn(len(sigmas))]
    t1: dict[str, list[float]] = {k: [] for k in ctrls}
    t2: dict[str, list[float]] = {k: [] for k in ctrls}
    ok_last: dict[str, NDArray[np.bool_]] = {}  # per trajectory at the last sigma
    for sigma, sd in zip(sigmas, seeds):
        for name, ctrl in ctrls.items():
            r1 = evaluate(
                scenario.world,
                ctrl,
                [sigma],
                start=TABLE1_START,
                trajectories=n1,
                duration=T8,
                h=scenario.sim.h,
                rng=np.random.default_rng(np.random.SeedSequence(sd, spawn_key=(1,))),
                backend=scenario.sim.backend,
                threads=ctx.threads,
            )[0]
            rng2 = np.random.default_rng(np.random.SeedSequence(sd, spawn_key=(2,)))
            ok = _outcomes(scenario, ctrl, sigma, n2, rng2)
            t1[name].append(r1["stimulus_at_mean_final_position"])
            t2[name].append(int(np.count_nonzero(ok)) / n2)
            if sigma == last:
                ok_last[name] = ok
    paper1 = list(scenario.paper.get("table1_rbf", ()))
    paper2 = list(scenario.paper.get("table2_rbf", ()))
    result = Result(scenario.name, "beyond")
    names = list(ctrls)
    result.tables.append(
        Table(
            f"Table I with filtered controllers: S at the mean final position, 8 s, {n1} "
            "trajectories from (-2.8, 0, 0)",
            ["sigma", *names, "paper RBF"],
            [
                [s, *[t1[k][i] for k in names], paper1[i] if i < len(paper1) else ""]
                for i, s in enumerate(sigmas)
            ],
        )
    )
    result.tables.append(
        Table(
            f"Table II with filtered controllers: success % at 8 s, {n2} trajectories from "
            "(-2.8, 1.2, 0) (± is 2 SE)",
            ["sigma", *names, "paper RBF"],
            [
                [
                    s,
                    *[
                        f"{100 * t2[k][i]:.1f} ± {200 * binomial_se(t2[k][i], n2):.1f}"
                        for k in names
                    ],
                    paper2[i] if i < len(paper2) else "",
                ]
                for i, s in enumerate(sigmas)
            ],
        )
    )
    # success against tau: the best line at each tau
    curves: dict[float, dict[str, Any]] = {}
    for sigma in bp.tau_sigmas:
        best = [
            max((g for g in grid[sigma] if g["tau"] == t), key=lambda g: g["success"])
            for t in bp.taus
        ]
        curves[sigma] = {
            "taus": list(bp.taus),
            "success": [g["success"] for g in best],
            "se": [binomial_se(g["success"], bp.select_trajectories) for g in best],
            "a": [g["a"] for g in best],
        }
    figs = out / "figures"
    result.figures += save_figure(
        tau_figure(curves, f"best line a (4 - s~) per tau, {bp.select_trajectories} trajectories"),
        figs / "success_vs_tau",
    )
    # the frontier with the filter
    points = _frontier(scenario, bp, out, ctx, seed_of(train_ss))
    fseeds = {
        s: seed_of(c) for s, c in zip(bp.frontier_sigmas, front_ss.spawn(len(bp.frontier_sigmas)))
    }
    rows = []
    for q in points:
        at = (T8, 20.0) if abs(q["sigma"] - last) < 1e-9 else (T8,)
        ctrl_json = q.pop("controller")
        got = _success_at(
            scenario, controller_from_json(ctrl_json), q["sigma"], n2, fseeds[q["sigma"]], at
        )
        p = got[0]
        tau = ctrl_json.get("filter", {}).get("tau")
        row = q | {"success": p, "se": binomial_se(p, n2), "tau": tau, "controller_json": ctrl_json}
        rows.append(row | ({"success20": got[1]} if len(got) > 1 else {}))
    for name in ("naive", names[-1]):
        for s in bp.frontier_sigmas:
            p = _success(scenario, ctrls[name], s, n2, fseeds[s], ctx.threads)
            rows.append(
                {
                    "name": name if name == "naive" else "best filtered line",
                    "sigma": s,
                    "success": p,
                    "se": binomial_se(p, n2),
                }
            )
    paper_at = dict(zip(sigmas, paper2))
    result.figures += save_figure(
        beyond_frontier_figure(
            rows,
            {s: paper_at[s] for s in bp.frontier_sigmas if s in paper_at},
            f"CMA-ES {bp.generations} generations x {bp.population} x {bp.episodes} episodes; "
            f"{n2} trajectories per point",
        ),
        figs / "frontier_filtered",
    )
    # the frontier figure (8 s against 20 s) at the last sigma, the filtered runs added
    at_last = [q for q in rows if abs(q["sigma"] - last) < 1e-9 and "controller_json" in q]
    scatter = [
        {"weights": q["name"], "success@8": q["success"], "success@20": q["success20"]}
        for q in at_last
    ]
    for q in rows:
        q.pop("controller_json", None)
        q.pop("success20", None)
    refs = [
        {
            "name": name,
            "success@8": t2[name][-1],
            "success@20": _success_at(
                scenario, ctrls[name], last, n2, fseeds[last], (20.0,), ctx.threads
            )[0],
        }
        for name in names
    ]
    result.figures += save_figure(
        frontier_figure(
            scatter,
            [],
            refs,
            paper_at.get(last),
            f"sigma = {last:g}: the CMA-ES frontier runs with and without a learnt filter",
        ),
        figs / f"frontier_8s_20s_sigma_{last:g}",
    )
    result.tables.append(
        Table(
            "The frontier with and without the learnt filter: success % at 8 s (± 2 SE)",
            ["sigma", "controller", "success 8 s %", "tau (s)"],
            [
                [
                    r["sigma"],
                    r["name"],
                    f"{100 * r['success']:.1f} ± {200 * r['se']:.1f}",
                    r.get("tau") or "",
                ]
                for r in sorted(rows, key=lambda r: (r["sigma"], r["name"]))
            ],
        )
    )
    result.data = {
        "sigmas": sigmas,
        "table1": t1,
        "table2": t2,
        "trajectories": {"table1": n1, "table2": n2},
        "line_grid": {f"{s:g}": g for s, g in grid.items()},
        "best_line": best_line,
        "tau_curves": {f"{s:g}": c for s, c in curves.items()},
        "frontier": rows,
        "verdicts": _verdicts(t2, ok_last, bp, n2, paper_at.get(last)),
    }
    result.tables.append(
        Table(
            f"Verdicts at sigma = {last:g}, 8 s",
            ["claim", "ours %", "against %", "margin %", "verdict"],
            [
                [v["claim"], v["ours"], v["against"], v["margin"], v["verdict"]]
                for v in result.data["verdicts"]
            ],
            f"beyond / below: more than {VERDICT_Z:g} SE apart (combined with the paper's 50 "
            "trials; paired with ours on the same draws)",
        )
    )
    return result


def _verdicts(
    t2: dict[str, list[float]],
    ok_last: dict[str, NDArray[np.bool_]],
    bp: BeyondParams,
    n: int,
    paper: float | None,
) -> list[dict[str, Any]]:
    """The filtered learnt controller at the last sigma against the paper's RBF value
    (its 50 trials: the combined SE) and against our best unfiltered controller (the
    same draws: the paired SE)."""
    filt, unf = bp.filtered, bp.unfiltered
    ours = t2[filt][-1]
    out = []
    a, b = ok_last[filt].astype(float), ok_last[unf].astype(float)
    against = [(f"{unf} (ours, unfiltered)", t2[unf][-1], paired_se(a, b), True)]
    if paper is not None:
        se = math.hypot(binomial_se(ours, n), binomial_se(paper / 100, 50))
        against.insert(0, ("paper's RBF", paper / 100, se, False))
    for label, p, se, paired in against:
        word = verdict(ours - p, se)
        out.append(
            {
                "claim": f"{filt} vs {label}",
                "ours": round(100 * ours, 2),
                "against": round(100 * p, 2),
                "margin": round(100 * VERDICT_Z * se, 2),
                "paired": paired,
                "verdict": {"above": "beyond"}.get(word, word),
            }
        )
    return out

"""The frontier of what any F(s) reaches (kind ``frontier``), and the verdict on the
paper's RBF column.

For each sigma and each pair of objective weights (8 s : 20 s) on Table II success,
CMA-ES trains an RBF controller from the Table II start (several restarts; other
parametrisations at the last sigma); every controller is then evaluated on held-out
noise with ``trials_large`` trajectories at 8 s and 20 s of one run (the scenario's
``[sim]`` step and backend). The best success at 8 s over
all runs at a sigma is the frontier's reach there; the paper's Table II RBF value is
*beyond* it when it exceeds that reach by more than twice the combined standard error
(the paper's 50 trials and our trajectories), else *within* sampling error. At the last
sigma the figure places the CMA-ES points beside the lines a (4 - s), the naive line,
the SPSA controllers and the paper's RBF value.

Runs go through `bvphys.learn.sweep.sweep` (one sweep per weight pair and variant):
they run in parallel, survive dead workers and resume after a kill.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.analysis.stats import VERDICT_Z, binomial_se, percent
from bvphys.experiments.common import Result, RunContext, Table, get_controller, rows_at
from bvphys.io.controllers import controller_from_json
from bvphys.io.scenario import FrontierParams, Scenario
from bvphys.learn.sweep import make_executor, sweep
from bvphys.model.controllers import LinearController
from bvphys.model.protocol import Controller
from bvphys.model.seeding import seed_of
from bvphys.viz.plots import frontier_figure, save_figure

DURATIONS = (8.0, 20.0)


def _label(w: tuple[float, float]) -> str:
    return f"{w[0]:g}:{w[1]:g}"


def _quick(fp: FrontierParams) -> FrontierParams:
    return replace(
        fp,
        weights=((1.0, 0.0), (1.0, 1.0), (0.0, 1.0)),
        restarts=1,
        verdict_sigmas=(),
        generations=12,
        episodes=60,
        population=8,
        variants=(),
        lines=(0.15, 0.3, 0.6, 1.0),
    )


def _groups(scenario: Scenario, fp: FrontierParams) -> list[dict[str, Any]]:
    """Sweeps to run: ``{label, sigmas, weights, variant, overrides}``."""
    sigmas = tuple(scenario.experiment.sigmas)
    base: dict[str, Any] = {
        "iterations": fp.generations,
        "episodes": fp.episodes,
        "cmaes": {"population": fp.population},
    }
    specs: list[tuple[str, tuple[float, float], tuple[float, ...]]] = []
    for w in fp.weights:
        extra = fp.verdict_sigmas if w in ((1.0, 0.0), (0.0, 1.0)) else ()
        specs.append(("rbf11", w, sigmas + extra))
    for v in fp.variants:
        specs += [(v, w, sigmas[-1:]) for w in fp.variant_weights]
    groups: list[dict[str, Any]] = []
    for variant, w, sig in specs:
        over: dict[str, Any] = dict(base, reward_weights=tuple(w))
        if variant == "monotone":
            over["parametrisation"] = "monotone"
        elif variant.startswith("neurons="):
            over["neurons"] = int(variant[8:])
        label = f"{variant}_w{_label(w).replace(':', '-')}"
        groups.append(
            {"variant": variant, "weights": w, "sigmas": sig, "overrides": over, "label": label}
        )
    return groups


def _evaluate(
    scenario: Scenario, ctrl: Controller, sigma: float, seed: int, n: int, threads: int = 1
) -> dict[str, dict[str, Any]]:
    """Success and arrived-and-stayed rates at 8 s and 20 s of one run from the
    experiment's start, on noise from ``seed`` (the same for every controller at a
    sigma: paired), with the scenario's step and backend and ``threads`` kernel threads."""
    first = np.random.SeedSequence(seed, spawn_key=(0,))  # the 8 s figures' draws as before
    rows = rows_at(scenario, ctrl, sigma, n, first, DURATIONS, scenario.experiment.start, threads)
    return {f"{dur:g}": r.to_dict() for dur, r in zip(DURATIONS, rows)}


def verdicts(
    points: list[dict[str, Any]], paper: dict[float, float], n: int
) -> list[dict[str, Any]]:
    """Per sigma with a paper value: the frontier's best success at 8 s and at 20 s, and
    whether the paper's value (50 trials) lies beyond it by more than VERDICT_Z combined
    standard errors."""
    rows = []
    for sigma, p_pct in sorted(paper.items()):
        here = [q for q in points if abs(q["sigma"] - sigma) < 1e-9]
        if not here:
            continue
        row: dict[str, Any] = {"sigma": sigma, "paper": p_pct}
        p = p_pct / 100
        for dur in ("8", "20"):
            best = max(q[f"success@{dur}"] for q in here)
            margin = VERDICT_Z * math.hypot(binomial_se(p, 50), binomial_se(best, n))
            row[f"best@{dur}"] = 100 * best
            row[f"margin@{dur}"] = 100 * margin
            row[f"verdict@{dur}"] = "beyond" if p - best > margin else "within"
        rows.append(row)
    return rows


def run(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    ex = scenario.experiment
    fp = _quick(scenario.frontier) if ctx.quick else scenario.frontier
    n = min(ex.trials_large, 1000) if ctx.quick else ex.trials_large
    train_ss, eval_ss = ss.spawn(2)
    groups = _groups(scenario, fp)
    points: list[dict[str, Any]] = []
    pool = make_executor(ctx.scheduler, ctx.workers)
    try:
        for g, child in zip(groups, train_ss.spawn(len(groups))):
            summary = sweep(
                scenario.raw,
                g["sigmas"],
                fp.restarts,
                out / "runs" / g["label"],
                seed_of(child),
                pool,
                ctx.preset(scenario.training.preset),
                g["overrides"],
            )
            for r in summary["results"]:
                points.append(
                    {
                        "sigma": r["sigma"],
                        "weights": _label(g["weights"]),
                        "variant": g["variant"],
                        "restart": r["index"],
                        "controller": r["controller"],
                    }
                )
    finally:
        pool.close()
    eval_seed = {s: seed_of(c) for s, c in zip(ex.sigmas, eval_ss.spawn(len(ex.sigmas)))}
    eval_seed |= {
        s: seed_of(np.random.SeedSequence([eval_seed[ex.sigmas[-1]], i]))
        for i, s in enumerate(fp.verdict_sigmas)
    }
    for q in points:
        ev = _evaluate(
            scenario,
            controller_from_json(q["controller"]),
            q["sigma"],
            eval_seed[q["sigma"]],
            n,
            ctx.threads,
        )
        for dur in ("8", "20"):
            q[f"success@{dur}"] = ev[dur]["success_rate"]
            q[f"stayed@{dur}"] = ev[dur]["stayed_rate"]
    last = ex.sigmas[-1]
    refs = []
    for name in ex.controllers:
        ev = _evaluate(
            scenario, get_controller(scenario, name, ctx), last, eval_seed[last], n, ctx.threads
        )
        refs.append({"name": name} | {f"success@{d}": ev[d]["success_rate"] for d in ("8", "20")})
    lines = []
    for a in fp.lines:
        ev = _evaluate(scenario, LinearController(a, 4.0), last, eval_seed[last], n, ctx.threads)
        lines.append({"a": a} | {f"success@{d}": ev[d]["success_rate"] for d in ("8", "20")})
    paper = dict(zip(scenario.paper.get("sigmas", ()), scenario.paper.get("rbf", ())))
    verdict_rows = verdicts(points, paper, n)
    result = Result(scenario.name, "frontier")
    result.data = {
        "points": [{k: v for k, v in q.items() if k != "controller"} for q in points],
        "references": refs,
        "lines": lines,
        "verdicts": verdict_rows,
        "trajectories": n,
        "budget": {
            "generations": fp.generations,
            "episodes": fp.episodes,
            "population": fp.population,
            "restarts": fp.restarts,
        },
    }
    result.tables += _tables(points, refs, lines, verdict_rows, fp, n, last)
    figs = out / "figures"
    fig = frontier_figure(
        [q for q in points if abs(q["sigma"] - last) < 1e-9],
        lines,
        refs,
        paper.get(last),
        f"sigma = {last:g}: success at 8 s and 20 s ({n} trajectories each)",
    )
    result.figures += save_figure(fig, figs / f"{scenario.name}_sigma_{last:g}")
    return result


def _pct(p: float, n: int) -> str:
    return percent(p, binomial_se(p, n))


def _tables(
    points: list[dict[str, Any]],
    refs: list[dict[str, Any]],
    lines: list[dict[str, Any]],
    verdict_rows: list[dict[str, Any]],
    fp: FrontierParams,
    n: int,
    last: float,
) -> list[Table]:
    budget = (
        f"CMA-ES: {fp.generations} generations x {fp.population} candidates x "
        f"{fp.episodes} episodes, {fp.restarts} restart(s); evaluated on {n} held-out "
        "trajectories per point (± is 2 SE)"
    )
    rows = [
        [
            q["sigma"],
            q["weights"],
            q["variant"],
            q["restart"],
            _pct(q["success@8"], n),
            _pct(q["success@20"], n),
            _pct(q["stayed@20"], n),
        ]
        for q in sorted(points, key=lambda q: (q["sigma"], q["variant"], q["weights"]))
    ]
    out = [
        Table(
            "Frontier: CMA-ES controllers on Table II success (weights 8 s : 20 s)",
            [
                "sigma",
                "weights",
                "variant",
                "restart",
                "success 8 s %",
                "success 20 s %",
                "stayed 20 s %",
            ],
            rows,
            budget,
        )
    ]
    ref_rows = [[r["name"], _pct(r["success@8"], n), _pct(r["success@20"], n)] for r in refs]
    ref_rows += [
        [f"line a = {ln['a']:g}", _pct(ln["success@8"], n), _pct(ln["success@20"], n)]
        for ln in lines
    ]
    out.append(
        Table(f"References at sigma = {last:g}", ["controller", "8 s %", "20 s %"], ref_rows)
    )
    if verdict_rows:
        out.append(
            Table(
                "Verdict: is the paper's Table II RBF value attainable by some F(s)?",
                [
                    "sigma",
                    "paper %",
                    "best 8 s %",
                    "verdict 8 s",
                    "best 20 s %",
                    "verdict 20 s",
                    "margin %",
                ],
                [
                    [
                        v["sigma"],
                        v["paper"],
                        v["best@8"],
                        v["verdict@8"],
                        v["best@20"],
                        v["verdict@20"],
                        v["margin@8"],
                    ]
                    for v in verdict_rows
                ],
                f"beyond: the paper exceeds the best found by more than {VERDICT_Z:g} combined "
                "SE (the paper's 50 trials and ours)",
            )
        )
    return out

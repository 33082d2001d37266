"""Runners for training (kind ``train``), sweeps and Figs. 2-3, and the line baseline."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.analysis.baseline import grid_search
from bvphys.analysis.equilibrium import equilibrium
from bvphys.analysis.evaluate import evaluate_tables
from bvphys.experiments.common import Result, RunContext, Table
from bvphys.io.controllers import controller_from_json
from bvphys.io.scenario import Scenario
from bvphys.model.controllers import LinearController
from bvphys.model.protocol import has
from bvphys.model.seeding import seed_of

#: What a sweep's table belongs to, by experiment kind.
_FIGURE = {"fig2": "Fig. 2", "fig3": "Fig. 3 runs", "sweep": "sweep"}


def run(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    kind = scenario.experiment.kind
    if kind == "train":
        return run_train(scenario, ss, out, ctx)
    if kind == "baseline":
        return run_baseline(scenario, ss, ctx)
    preset = ctx.preset(scenario.training.preset) if ctx.quick else None
    if ctx.quick:
        ex = scenario.experiment
        sig = ex.sigmas[:: max(1, len(ex.sigmas) // 5)]
        scenario = replace(scenario, experiment=replace(ex, sigmas=sig, runs=min(ex.runs, 2)))
    return run_sweep(scenario, ss, out, ctx.scheduler, ctx.workers, preset)


def run_train(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    """Train one controller, then evaluate it beside the naive line (Tables I and II)."""
    from bvphys.learn.trainer import train_or_load

    preset = ctx.preset(scenario.training.preset)
    ctrl = train_or_load(scenario, out, ctx.train_seed(scenario.name), preset)
    eq = equilibrium(ctrl)
    ex = scenario.experiment
    result = Result(scenario.name, "train")
    result.data = {"controller": ctrl.to_json(), "equilibrium": eq.s, "method": eq.method}
    rows = []
    for dur in ex.durations:
        for name, c in (("naive", LinearController()), ("learnt", ctrl)):
            t1, t2 = evaluate_tables(
                scenario.world,
                c,
                ex.sigmas,
                dur,
                ex.trajectories,
                ex.trials_large,
                scenario.sim.h,
                ss.spawn(1)[0],
            )
            for a, b in zip(t1, t2):
                rows.append(
                    [
                        a["sigma"],
                        f"{dur:g}",
                        name,
                        a["stimulus_at_mean_final_position"],
                        2 * a["stimulus_at_mean_final_position_se"],
                        100 * b["success_rate"],
                        f"[{100 * b['success_ci95'][0]:.1f}, {100 * b['success_ci95'][1]:.1f}]",
                    ]
                )
    eq_text = "none in range" if eq.s is None else f"{eq.s:.3f} ({eq.method})"
    result.tables.append(
        Table(
            f"{scenario.name}: learnt controller vs naive (equilibrium S = {eq_text})",
            ["sigma", "T", "controller", "Table I S", "±2se", "Table II %", "95% CI"],
            rows,
        )
    )
    return result


def run_baseline(scenario: Scenario, ss: np.random.SeedSequence, ctx: RunContext) -> Result:
    """Grid over ``a`` of ``F = a (4 - s)`` at each sigma of the scenario."""
    ex = scenario.experiment
    if ctx.quick:
        ex = replace(
            ex, trajectories=min(ex.trajectories, 500), trials_large=min(ex.trials_large, 500)
        )
    result = Result(scenario.name, "baseline")
    for sigma in ex.sigmas:
        g = grid_search(
            scenario.world,
            sigma,
            durations=ex.durations,
            trajectories=ex.trajectories,
            trials=ex.trials_large,
            h=scenario.sim.h,
            seed=seed_of(ss),
        )
        result.data[f"sigma={sigma:g}"] = g
        rows = []
        for r in g["rows"]:
            row: list[Any] = [r["a"]]
            for dur in ex.durations:
                row += [
                    r[f"table1@{dur:g}"]["stimulus_at_mean_final_position"],
                    100 * r[f"table2@{dur:g}"]["success_rate"],
                ]
            rows.append(row)
        cols = ["a"] + [f"{t} {d:g}s" for d in ex.durations for t in ("T1 S", "T2 %")]
        best = ", ".join(f"{k}: a = {v['a']:g}" for k, v in g["best"].items())
        result.tables.append(
            Table(f"Line baseline F = a (4 - s) at sigma = {sigma:g}", cols, rows, f"best: {best}")
        )
    return result


def run_sweep(
    scenario: Scenario,
    ss: np.random.SeedSequence,
    out: Path,
    scheduler: str | None = None,
    workers: int | None = None,
    preset: str | None = None,
    **overrides: Any,
) -> Result:
    """Training runs over ``experiment.sigmas`` x ``experiment.runs``: Fig. 2 and Fig. 3."""
    from bvphys.learn.sweep import equilibrium_table, make_executor, sweep
    from bvphys.viz.plots import fig2_figure, fig3_figure, save_figure

    ex = scenario.experiment
    pool = make_executor(scheduler, workers)
    try:
        summary = sweep(
            scenario.raw,
            ex.sigmas,
            ex.runs,
            out,
            seed_of(ss),
            pool,
            preset,
            overrides,
        )
    finally:
        pool.close()
    result = Result(scenario.name, scenario.experiment.kind)
    eq_rows = equilibrium_table(summary)
    result.data = {"equilibria": eq_rows, "failed": summary["failed"], "runs": summary["results"]}
    quoted = dict(
        zip(scenario.paper.get("equilibrium_sigmas", ()), scenario.paper.get("equilibrium", ()))
    )
    rows = []
    for r in eq_rows:
        p = next((v for s_, v in quoted.items() if abs(s_ - r["sigma"]) < 1e-9), "")
        rows.append(
            [
                r["sigma"],
                p,
                r["mean"] if r["mean"] is not None else "-",
                r["min"] if r["min"] is not None else "-",
                r["max"] if r["max"] is not None else "-",
                f"{r['with_zero']}/{r['runs']}",
            ]
        )
    note = (
        "S* is where the learnt F(s) crosses zero (searched on [0, 6]; 'with zero' counts "
        "the runs that have one); an S* above the peak g0 = 4 is a level the true stimulus "
        "never reaches, so such a vehicle does not stop at the source: F > 0 there, it "
        "drives through and circles back"
    )
    if summary["failed"]:
        note += f"; failed runs: {', '.join(summary['failed'])}"
    result.tables.append(
        Table(
            f"{scenario.name}: stimulus at the RBF zero crossing ({_FIGURE.get(ex.kind, 'sweep')})",
            ["sigma", "paper", "mean", "min", "max", "with zero"],
            rows,
            note,
        )
    )
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    ok = [r for r in eq_rows if r["mean"] is not None]
    if ok:
        fig = fig2_figure(
            np.array([r["sigma"] for r in ok]),
            np.array([r["mean"] for r in ok]),
            np.array([r["min"] for r in ok]),
            np.array([r["max"] for r in ok]),
        )
        result.figures += save_figure(fig, figs / f"{scenario.name}_equilibrium")
    s = np.linspace(0, 4, 201)
    curves: dict[str, Any] = {}
    for sigma in ex.sigmas[:: max(1, len(ex.sigmas) // 4)] if len(ex.sigmas) > 4 else ex.sigmas:
        ctrls = [
            controller_from_json(r["controller"])
            for r in summary["results"]
            if abs(r["sigma"] - sigma) < 1e-12
        ]
        if ctrls:
            curves[f"sigma = {sigma:g}"] = np.array([c.F(s) for c in ctrls if has(c, "connection")])
    if curves:
        result.figures += save_figure(fig3_figure(s, curves), figs / f"{scenario.name}_curves")
        result.data["curves"] = {k: v.tolist() for k, v in curves.items()}
        result.data["curve_s"] = s.tolist()
    return result

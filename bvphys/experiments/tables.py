"""Tables I and II (Section III-C): evaluate controllers over sigma, side by side with
the paper's numbers.

* ``table1``: ``trajectories`` vehicles per sigma from ``start``; the stimulus at the
  mean final position (the paper's figure) and the mean final stimulus, per duration.
* ``table2``: success rates (final true stimulus >= ``threshold``) over ``trials`` (the
  paper's 50) and ``trials_large`` vehicles with Wilson 95% intervals, per duration.

Paper columns come from ``[paper] naive = [...]`` / ``rbf = [...]`` (same order as sigmas).
Every controller of a scenario meets the same draws at a duration (common random
numbers), so their differences carry no noise of their own draws.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.analysis.evaluate import evaluate
from bvphys.experiments.common import Result, RunContext, Table, get_controller, paper_column
from bvphys.io.progress import bar
from bvphys.io.scenario import Scenario


def _stages(scenario: Scenario) -> list[tuple[str, float]]:
    ex = scenario.experiment
    return [(c, d) for c in ex.controllers for d in ex.durations]


def run(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    ex = scenario.experiment
    kind = ex.kind
    result = Result(scenario.name, kind)
    stages = _stages(scenario)
    # common random numbers: every controller meets the same draws at a duration
    seeds = ss.spawn(2 * len(ex.durations))
    controllers = {c: get_controller(scenario, c, ctx) for c in ex.controllers}
    if ctx.quick:  # the reduced version: fewer vehicles
        ex = replace(
            ex, trajectories=min(ex.trajectories, 500), trials_large=min(ex.trials_large, 500)
        )
    evals: dict[str, Any] = {}
    for name, dur in bar(stages, f"{scenario.name}: evaluating"):
        key = f"{name}@{dur:g}s"
        entry: dict[str, Any] = {}

        def run_n(n: int, rng: np.random.Generator, name: str = name, dur: float = dur) -> Any:
            return evaluate(
                scenario.world,
                controllers[name],
                ex.sigmas,
                start=ex.start,
                trajectories=n,
                duration=dur,
                h=scenario.sim.h,
                rng=rng,
                backend=scenario.sim.backend,
                threshold=ex.threshold,
                threads=ctx.threads,
            )

        j = ex.durations.index(dur)
        if kind in ("evaluate", "table1"):
            entry[kind] = run_n(ex.trajectories, np.random.default_rng(seeds[2 * j]))
        if kind == "table2":
            rng = np.random.default_rng(seeds[2 * j + 1])
            entry["table2"] = {
                "paper_size": run_n(ex.trials, rng),
                "large": run_n(ex.trials_large, rng),
            }
        evals[key] = entry
    result.data = {
        "evaluations": evals,
        "sigmas": list(ex.sigmas),
        "start": list(ex.start),
        "backend": scenario.sim.backend,
    }
    for name, dur in stages:
        entry = evals[f"{name}@{dur:g}s"]
        if "evaluate" in entry:
            result.tables.append(summary_table(scenario, name, dur, entry["evaluate"]))
        if "table1" in entry:
            result.tables.append(table1(scenario, name, dur, entry["table1"]))
        if "table2" in entry:
            result.tables.append(table2(scenario, name, dur, entry["table2"]))
    return result


def table1(scenario: Scenario, name: str, dur: float, rows: list[dict[str, Any]]) -> Table:
    """Table I layout for one controller and duration."""
    paper = paper_column(scenario, name, len(rows))
    out = []
    for p, r in zip(paper, rows):
        ours = r["stimulus_at_mean_final_position"]
        diff: float | str = ours - p if isinstance(p, float) else ""
        out.append(
            [
                r["sigma"],
                p,
                ours,
                diff,
                2 * r["stimulus_at_mean_final_position_se"],
                r["mean_final_stimulus"],
                r["lost_fraction"],
            ]
        )
    diffs = [row[3] for row in out if isinstance(row[3], float)]
    note = ""
    if diffs:
        rmse = float(np.sqrt(np.mean(np.square(diffs))))
        note = f"RMSE vs paper {rmse:.3f}; max |diff| {max(abs(d) for d in diffs):.3f}"
    return Table(
        f"Table I — {name}, {dur:g} s, {rows[0]['trajectories']} trajectories, "
        f"stimulus at the mean final position",
        ["sigma", "paper", "ours", "diff", "±2se", "mean S_final", "lost"],
        out,
        note,
    )


def table2(scenario: Scenario, name: str, dur: float, t2: dict[str, Any]) -> Table:
    """Table II layout for one controller and duration (success rates in %)."""
    small, large = t2["paper_size"], t2["large"]
    paper = paper_column(scenario, name, len(small))
    out = []
    for p, a, b in zip(paper, small, large):
        lo, hi = b["success_ci95"]
        diff: float | str = 100 * b["success_rate"] - p if isinstance(p, float) else ""
        out.append(
            [
                a["sigma"],
                p,
                100 * a["success_rate"],
                100 * b["success_rate"],
                f"[{100 * lo:.1f}, {100 * hi:.1f}]",
                diff,
            ]
        )
    n_small, n_large = small[0]["trajectories"], large[0]["trajectories"]
    return Table(
        f"Table II — {name}, {dur:g} s, success (%) = final S >= {scenario.experiment.threshold}",
        ["sigma", "paper", f"ours n={n_small}", f"ours n={n_large}", "95% CI", "diff"],
        out,
    )


def summary_table(scenario: Scenario, name: str, dur: float, rows: list[dict[str, Any]]) -> Table:
    """All figures of one evaluation (kind = "evaluate"), one row per sigma."""
    out = []
    for r in rows:
        lo, hi = r["success_ci95"]
        out.append(
            [
                r["sigma"],
                r["stimulus_at_mean_final_position"],
                r["mean_final_stimulus"],
                100 * r["success_rate"],
                f"[{100 * lo:.1f}, {100 * hi:.1f}]",
                r["lost_fraction"],
                r["contact_fraction"],
            ]
        )
    return Table(
        f"{scenario.name} — {name}, {dur:g} s, {rows[0]['trajectories']} trajectories from "
        f"{tuple(scenario.experiment.start)}, backend {scenario.sim.backend}",
        ["sigma", "S(mean pos)", "mean S_final", "success %", "95% CI", "lost", "touched"],
        out,
    )

"""Suites (several scenarios in turn) and ``bvphys reproduce``: every paper scenario in
turn, then the report (`bvphys.experiments.report`) with a computed verdict for
each claim (`bvphys.experiments.claims`)."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.errors import BvphysError
from bvphys.experiments.claims import all_claims
from bvphys.experiments.common import Result, RunContext
from bvphys.experiments.report import Report, render_html, render_markdown
from bvphys.io.progress import bar, say
from bvphys.io.rundir import check_name
from bvphys.io.scenario import Scenario, load_scenario
from bvphys.model.seeding import seed_of

#: ``run_experiment(scenario, seed, out, ctx) -> Result``: the dispatcher of
#: `bvphys.experiments`, handed in (it dispatches to this module too).
Runner = Callable[[Scenario, int, Path, RunContext], Result]


def run(
    scenario: Scenario,
    ss: np.random.SeedSequence,
    out: Path,
    ctx: RunContext,
    run_experiment: Runner,
) -> Result:
    if scenario.experiment.kind == "reproduce":
        return reproduce(out, ctx, run_experiment)
    return run_suite(scenario, ss, out, ctx, run_experiment)


def run_suite(
    scenario: Scenario,
    ss: np.random.SeedSequence,
    out: Path,
    ctx: RunContext,
    run_experiment: Runner,
) -> Result:
    """Run each scenario of ``experiment.scenarios`` (paths relative to this file)."""
    refs = scenario.experiment.scenarios
    if not refs:
        raise BvphysError(f"{scenario.path}: a suite needs experiment.scenarios = [...]")
    result = Result(scenario.name, "suite")
    children = ss.spawn(len(refs))
    for ref, child in zip(refs, children):
        path = scenario.resolve(ref)
        sub = load_scenario(path if path.is_file() else ref)
        if sub.experiment.kind in ("suite", "reproduce"):
            raise BvphysError(f"{scenario.path}: a suite cannot contain another suite ({ref})")
        seed = seed_of(child)
        r = run_experiment(sub, seed, out / check_name(sub.name, f"{ref}'s name"), ctx)
        result.tables += r.tables
        result.figures += r.figures
        result.claims += r.claims
        result.data[sub.name] = r.data
    return result


PAPER_SCENARIOS = (
    "paper/table1",
    "paper/table2",
    "paper/fig2",
    "paper/fig3",
    "paper/fig4",
    "paper/fig5",
    "paper/frontier",
    "paper/beyond",
    "paper/ladder",
    "swarm/crowd",
    "swarm/mutual",
)


def reproduce(out: Path, ctx: RunContext, run_experiment: Runner) -> Result:
    """Run the paper scenarios into ``out/NAME`` with ``run_experiment`` and write the
    report; returns a Result."""
    result = Result("reproduce", "reproduce")
    data: dict[str, Any] = {}
    timings: list[tuple[str, float]] = []
    sections: list[tuple[str, Result]] = []
    t_all = time.perf_counter()
    for i, ref in enumerate(bar(PAPER_SCENARIOS, "reproduce", total=len(PAPER_SCENARIOS))):
        sc = load_scenario(ref)
        t0 = time.perf_counter()
        r = run_experiment(sc, ctx.seed + i, out / check_name(sc.name, f"{ref}'s name"), ctx)
        dt = time.perf_counter() - t0
        timings.append((sc.name, dt))
        say(f"  {sc.name}: {dt:.1f} s")
        data[sc.name] = r.data
        sections.append((sc.name, r))
        result.tables += r.tables
        result.figures += r.figures
    total = time.perf_counter() - t_all
    result.claims = all_claims(data)
    result.data = {"timings": dict(timings), "total_seconds": total, "quick": ctx.quick}
    rep = Report(sections, result.claims, timings, total, ctx, out)
    result.extra = {"report.md": render_markdown(rep), "report.html": render_html(rep)}
    result.figures.append(str(out / "report.md"))
    return result

"""Suites (several scenarios in turn) and the full reproduction of the paper."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bvphys.errors import BvphysError
from bvphys.experiments.common import Result, RunContext
from bvphys.scenario import Scenario, load_scenario


def run(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    if scenario.experiment.kind == "reproduce":
        from bvphys.experiments.report import reproduce

        return reproduce(out, ctx)
    return run_suite(scenario, ss, out, ctx)


def run_suite(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    """Run each scenario of ``experiment.scenarios`` (paths relative to this file)."""
    from bvphys.experiments import run_experiment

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
        seed = int(child.generate_state(1)[0])
        r = run_experiment(sub, seed, out / sub.name, ctx)
        result.tables += r.tables
        result.figures += r.figures
        result.claims += r.claims
        result.data[sub.name] = r.data
    return result

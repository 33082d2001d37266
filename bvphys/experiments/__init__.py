"""One runner per table and figure of the paper, each driven by a scenario.

`run_experiment` dispatches on ``scenario.experiment.kind`` (the runner module
that `bvphys.io.scenario.EXPERIMENT_KINDS` names) and returns a
`Result` (tables to print, data to save, figures).
"""

from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np

from bvphys.errors import BvphysError
from bvphys.experiments.common import Result, RunContext
from bvphys.io.scenario import EXPERIMENT_KINDS, Scenario


def run_experiment(
    scenario: Scenario, seed: int, out: Path, ctx: RunContext | None = None
) -> Result:
    """Run ``scenario`` with root seed ``seed``, writing any artefacts under ``out``.

    ``ctx`` is shared by the experiments of one run (trained controllers, sweep executor);
    by default controllers are cached in ``out/controllers``.
    """
    ctx = ctx or RunContext(seed, out / "controllers", quick=scenario.experiment.quick)
    ss = np.random.SeedSequence(seed)
    kind = scenario.experiment.kind
    if kind not in EXPERIMENT_KINDS:  # pragma: no cover - the scenario check refuses it
        raise BvphysError(f"experiment kind {kind!r} has no runner")
    runner = importlib.import_module(f"bvphys.experiments.{EXPERIMENT_KINDS[kind]}")
    if kind in ("reproduce", "suite"):
        return runner.run(scenario, ss, out, ctx, run_experiment)
    return runner.run(scenario, ss, out, ctx)


def reproduce_paper(out: Path, ctx: RunContext) -> Result:
    """``bvphys reproduce``: every paper scenario into ``out/NAME``, then the report."""
    from bvphys.experiments import reproduce

    return reproduce.reproduce(out, ctx, run_experiment)


def check_inputs(scenario: Scenario) -> None:
    """Check what a run of ``scenario`` will read before anything is written: its
    controllers' files and training scenarios, and, for a suite or the reproduction,
    every scenario it runs (recursively)."""
    from bvphys.experiments.common import check_controllers
    from bvphys.experiments.reproduce import PAPER_SCENARIOS
    from bvphys.io.scenario import load_scenario

    check_controllers(scenario)
    kind = scenario.experiment.kind
    refs: tuple[str, ...] = ()
    if kind == "reproduce":
        refs = PAPER_SCENARIOS
    elif kind == "suite":
        refs = scenario.experiment.scenarios
        if not refs:
            raise BvphysError(f"{scenario.path}: a suite needs experiment.scenarios = [...]")
    for ref in refs:
        path = scenario.resolve(ref)
        sub = load_scenario(path if path.is_file() else ref)
        if kind == "suite" and sub.experiment.kind in ("suite", "reproduce"):
            raise BvphysError(f"{scenario.path}: a suite cannot contain another suite ({ref})")
        check_inputs(sub)

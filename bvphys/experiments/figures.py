"""Figs. 4 and 5: mean trajectories against the moment equations, and single trajectories."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.analysis.moments import moments
from bvphys.experiments.common import Result, RunContext, Table, get_controller
from bvphys.io.scenario import Scenario
from bvphys.sim.rollout import simulate
from bvphys.viz.plots import fig4_figure, fig5_figure, save_figure


def run(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    if scenario.experiment.kind == "fig4":
        return run_fig4(scenario, ss, out, ctx)
    return run_fig5(scenario, ss, out, ctx)


def _rollouts(
    scenario: Scenario,
    ss: np.random.SeedSequence,
    ctx: RunContext,
    n: int,
    sigma: float,
    dur: float,
) -> dict[str, Any]:
    """``name -> (controller, Rollout)``: n vehicles per controller from the start pose."""
    p0 = np.tile(np.asarray(scenario.experiment.start, float), (n, 1))
    names = scenario.experiment.controllers
    out = {}
    for name, child in zip(names, ss.spawn(len(names))):
        ctrl = get_controller(scenario, name, ctx)
        out[name] = (
            ctrl,
            simulate(
                scenario.world,
                ctrl,
                p0,
                dur,
                scenario.sim.h,
                np.random.default_rng(child),
                sigma=sigma,
                backend=scenario.sim.backend,
            ),
        )
    return out


def run_fig4(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    """Mean of ``trajectories`` paths per controller at ``sigmas[0]`` over the duration."""
    ex = scenario.experiment
    if ctx.quick:
        ex = replace(ex, trajectories=min(ex.trajectories, 500))
    sigma, dur, h = ex.sigmas[0], ex.durations[-1], scenario.sim.h
    runs = _rollouts(scenario, ss, ctx, ex.trajectories, sigma, dur)
    means = {}
    result = Result(scenario.name, "fig4")
    rows = []
    for name, (_, r) in runs.items():
        m = r.poses.mean(axis=1)
        means[name] = m
        s_end = float(scenario.world.stimulus.value(m[-1, 0], m[-1, 1]))
        rows.append([name, m[-1, 0], m[-1, 1], m[-1, 2], s_end])
    t, ref, _ = moments(
        scenario.world,
        next(iter(runs.values()))[0],
        np.asarray(ex.start, float),
        0.0,
        dur,
        h,
        method="ode",
    )
    s_ref = float(scenario.world.stimulus.value(ref[-1, 0], ref[-1, 1]))
    rows.append(["noise-free (moments)", ref[-1, 0], ref[-1, 1], ref[-1, 2], s_ref])
    result.tables.append(
        Table(
            f"Fig. 4 — mean of {ex.trajectories} trajectories at T = {dur:g}, sigma = {sigma:g}",
            ["controller", "x(T)", "y(T)", "theta(T)", "S(mean x(T))"],
            rows,
            "paper: naive x = -1.0129, S = 3.1666; RBF x = 0.0144, S = 3.9992",
        )
    )
    result.data = {
        "t": t.tolist(),
        "means": {k: v.tolist() for k, v in means.items()},
        "noise_free": ref.tolist(),
        "sigma": sigma,
    }
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    result.figures += save_figure(fig4_figure(t, means, ref, sigma), figs / scenario.name)
    return result


def run_fig5(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    """``trials`` single trajectories per controller at ``sigmas[0]``; successful ones drawn."""
    ex = scenario.experiment
    sigma, dur = ex.sigmas[0], ex.durations[0]
    result = Result(scenario.name, "fig5")
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, (_, r) in _rollouts(scenario, ss, ctx, ex.trials, sigma, dur).items():
        fp = r.final_poses
        ok = scenario.world.stimulus.value(fp[:, 0], fp[:, 1]) >= ex.threshold
        n_ok = int(ok.sum())
        rows.append([name, f"{n_ok}/{ex.trials}", 100.0 * n_ok / ex.trials])
        title = f"{name}: {n_ok}/{ex.trials} reach the source (sigma = {sigma:g}, {dur:g} s)"
        result.figures += save_figure(
            fig5_figure(scenario.world.stimulus, r.poses, ok, ex.start, title),
            figs / f"{scenario.name}_{name}",
        )
        result.data[name] = {"successes": n_ok, "trials": ex.trials, "final_poses": fp.tolist()}
    result.tables.append(
        Table(
            f"Fig. 5 — single trajectories from {tuple(ex.start)}, sigma = {sigma:g}, success = "
            f"final S >= {ex.threshold:g}",
            ["controller", "successes", "%"],
            rows,
            "paper: naive 23/50 (46%), RBF 44/50 (88%)",
        )
    )
    return result

"""The ladder to the information limit (kind ``ladder``, issue 24).

Every class of ``[ladder] classes`` on the same held-out draws at every experiment sigma:
the paper's naive line, the learnt rungs (`bvphys.learn.ladder`: filtered F(s),
decoupled speed and steering, the same on two timescales, and with the reading's trend
in its speed and turn), each trained at that sigma
with ``seeds`` training seeds on one recipe and budget, and the Bayesian seeker
(`bvphys.model.seeker`), the reference for what the sensors know.

Measured per controller and sigma, on one run per start (noise from the sigma's
evaluation seed, the same for every class of equal trajectory count):

* Table II: success (S >= 3.3) at 8 s and, continuing the same run, at 20 s, from the
  Table II start;
* Table I: the stimulus at the mean final position at 8 s, from the Table I start.

A learnt class is reported over its seeds: mean, worst and spread; its per-trajectory
successes averaged over the seeds are paired with the class below it on the ladder
(same draws) to say whether it separates from it (beyond 2 paired SE). The seeker runs
``seeker_trajectories`` (by default as many as the others, on the same draws; fewer
make it cheaper, and a comparison with it then uses the unpaired SE). Each class's
share of the limit is its success over the seeker's.

Trainings and evaluations fan out on the run's executor (local processes or Dask);
each trained controller is kept as ``out/controllers/RUNG_sigma_SEED.json`` (written
atomically), so a killed run resumes with what it had trained.
"""

from __future__ import annotations

import time
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.analysis.evaluate import TABLE2_START
from bvphys.analysis.stats import VERDICT_Z, binomial_se, paired_se, percent, verdict
from bvphys.errors import BvphysError
from bvphys.experiments.common import Result, RunContext, Table
from bvphys.experiments.ladder_measure import DURATIONS, measure_job
from bvphys.experiments.ladder_starts import other_starts, other_starts_table
from bvphys.experiments.trained import run_jobs, train_rungs
from bvphys.io.ladder import RUNGS, LadderParams
from bvphys.io.progress import say
from bvphys.io.scenario import Scenario
from bvphys.learn.sweep import make_executor
from bvphys.model.controllers import LinearController
from bvphys.model.seeding import seed_of
from bvphys.model.seeker import BayesSeeker
from bvphys.model.world import World
from bvphys.sim.backends import body_names
from bvphys.viz.plots import ladder_figure, save_figure

#: the sigmas of the quick version (those of the experiment's that it holds, else its first)
QUICK_SIGMAS = (0.1, 0.2, 0.4)


def _bodies_job(
    world: World, ctrl_json: dict[str, Any], sigma: float, n: int, seed: int, start: Any, h: float
) -> dict[str, Any]:
    return measure_job(
        world, ctrl_json, sigma, n, seed, backend="physics", start=start, table1=False, h=h,
        arrive=False,
    )  # fmt: skip


def _bodies(
    pool: Any,
    scenario: Scenario,
    lp: LadderParams,
    fixed: dict[str, dict[str, Any]],
    learnt: dict[str, Any] | None,
    seed: int,
) -> list[dict[str, Any]]:
    """What the seeker's model leaves out, measured: the physics backend (its dead
    reckoning drifts with the wheel servo and friction) without obstacles from the
    Table II start, and in the ``lp.obstacles`` world (walls it does not know) from that
    scenario's start; naive, the best learnt class (seed 0) and the seeker, same draws."""
    world = scenario.world
    worlds: list[tuple[str, World, Any]] = [("physics, open", world, TABLE2_START)]
    if lp.obstacles:
        from bvphys.io.scenario import load_scenario

        obst = load_scenario(lp.obstacles)
        walled = replace(world, obstacles=obst.world.obstacles)
        worlds.append((f"physics, {obst.name}", walled, obst.experiment.start))
    ctrls = dict(fixed) | ({} if learnt is None else {learnt["name"]: learnt["json"]})
    jobs = {}
    for where, w, start in worlds:
        for name, js in ctrls.items():
            if name == "bayes":  # the seeker of that world: it knows no walls either way
                js = BayesSeeker.for_world(w, grid=lp.grid, box=lp.box).to_json()
            job = (w, js, lp.bodies_sigma, lp.bodies_trajectories, seed, start, scenario.sim.h)
            jobs[(where, name)] = job
    done = run_jobs(pool, jobs, _bodies_job, what="ladder job")
    rows = []
    for (where, name), r in done.items():
        n = r["ok8"].size
        rows.append(
            {
                "world": where,
                "class": name,
                "success8": float(np.mean(r["ok8"])),
                "se8": binomial_se(float(np.mean(r["ok8"])), n),
                "success20": float(np.mean(r["ok20"])),
                "se20": binomial_se(float(np.mean(r["ok20"])), n),
                "contacts": r["contacts"],
                "drift8": r.get("drift8"),
                "drift20": r.get("drift20"),
            }
        )
    return sorted(rows, key=lambda r: (r["world"], list(ctrls).index(r["class"])))


def run(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    lp = scenario.ladder.quick() if ctx.quick else scenario.ladder
    ex = scenario.experiment
    sigmas = list(ex.sigmas)
    n = ex.trajectories
    if ctx.quick:
        sigmas = [s for s in sigmas if s in QUICK_SIGMAS] or sigmas[:1]
        n = min(n, 300)
    world = scenario.world
    h, backend = scenario.sim.h, scenario.sim.backend
    if backend not in body_names():
        raise BvphysError(
            f"the ladder's classes decide on a body's readings (the steering classes and the "
            f"seeker have no F(s) for eqs. 3-5): sim.backend = {backend!r} is refused; use "
            f"one of {', '.join(body_names())}"
        )
    train_root, eval_root = (seed_of(c) for c in ss.spawn(2))
    learnt = [c for c in lp.classes if c in RUNGS]
    t_start = time.perf_counter()
    pool = make_executor(ctx.scheduler, ctx.workers)
    try:
        # 1. the trainings (kept on disk: a killed run resumes from them)
        controllers = train_rungs(
            pool, learnt, sigmas, lp, world, h, backend, train_root, out / "controllers"
        )
        t_train = time.perf_counter() - t_start
        # 2. the held-out evaluations: every class on each sigma's draws
        seeker = BayesSeeker.for_world(world, grid=lp.grid, box=lp.box)
        fixed = {"naive": LinearController().to_json(), "bayes": seeker.to_json()}
        ev_jobs = {}
        for i, sigma in enumerate(sigmas):
            seed = seed_of(np.random.SeedSequence([eval_root, i]))
            for c in lp.classes:
                if c in RUNGS:
                    for k in range(lp.seeds):
                        ev_jobs[(c, sigma, k)] = (world, controllers[(c, sigma, k)], sigma, n, seed)
                else:
                    m = lp.seeker_trajectories if c == "bayes" else n
                    ev_jobs[(c, sigma, 0)] = (world, fixed[c], sigma, m, seed)
        say(f"  ladder: {len(ev_jobs)} held-out evaluations")
        measured = run_jobs(
            pool, ev_jobs, partial(measure_job, backend=backend, h=h), what="ladder job"
        )
        best = next((c for c in reversed(lp.classes) if c in RUNGS), None)
        at = lp.bodies_sigma
        top = None
        if best is not None and (best, at, 0) in controllers:
            top = {"name": best, "json": controllers[(best, at, 0)]}
        others = []
        if lp.other_trajectories > 0 and at in sigmas:
            oseed = seed_of(np.random.SeedSequence([eval_root, 98]))
            others = other_starts(pool, lp, world, controllers, fixed, oseed, h, backend)
        bodies = []
        if lp.bodies_trajectories > 0:
            bseed = seed_of(np.random.SeedSequence([eval_root, 99]))
            bodies = _bodies(pool, scenario, lp, fixed, top, bseed)
    finally:
        pool.close()
    t_total = time.perf_counter() - t_start
    rows = _summarise(lp, sigmas, measured)
    result = Result(scenario.name, "ladder")
    result.tables += _tables(rows, lp)
    budget = lp.recipe(8.0)
    note = (
        f"learnt: CMA-ES {budget.generations} x {budget.population} x {budget.episodes} "
        f"episodes, {lp.seeds} seeds (mean, worst); {n} held-out trajectories "
        f"({lp.seeker_trajectories} for the seeker)"
    )
    figs = out / "figures"
    for dur in DURATIONS:
        result.figures += save_figure(
            ladder_figure(rows, dur, note), figs / f"ladder_success_{dur:g}s"
        )
    result.data = {
        "sigmas": sigmas,
        "trajectories": n,
        "seeker_trajectories": lp.seeker_trajectories,
        "seeds": lp.seeds,
        "budget_episodes": budget.budget,
        "rows": rows,
        "verdicts": _verdicts(rows, sigmas, lp),
        "seconds": {"training": t_train, "total": t_total},
        "bodies": bodies,
        "others": others,
    }
    result.tables.append(_verdict_table(result.data["verdicts"]))
    if others:
        result.tables.append(other_starts_table(others, rows))
    if bodies:
        result.tables.append(_bodies_table(bodies, lp))
    return result


def _bodies_table(rows: list[dict[str, Any]], lp: LadderParams) -> Table:
    def drift(v: float | None) -> str:
        return "" if v is None else f"{v:.3f}"

    return Table(
        f"What the seeker's model leaves out: the physics backend, sigma = {lp.bodies_sigma:g}",
        ["world", "class", "8 s %", "20 s %", "touched", "dead-reckoning error 8 s / 20 s"],
        [
            [
                r["world"],
                r["class"],
                percent(r["success8"], r["se8"]),
                percent(r["success20"], r["se20"]),
                f"{100 * r['contacts']:.0f}%",
                f"{drift(r['drift8'])} / {drift(r['drift20'])}" if r["drift8"] is not None else "",
            ]
            for r in rows
        ],
        f"{lp.bodies_trajectories} trajectories each; touched: vehicles that touched an "
        "obstacle; the error is the mean distance (length units) between the seeker's "
        "dead-reckoned and its true position",
    )


def _summarise(
    lp: LadderParams, sigmas: list[float], measured: dict[Any, Any]
) -> list[dict[str, Any]]:
    """One row per class and sigma: success at 8 s and 20 s (mean over seeds, worst,
    spread, SE), Table I, the mean time to arrive over the trajectories that arrive by
    20 s (s; the mean over seeds of each seed's; None where none arrives), the
    per-trajectory successes averaged over seeds (for the paired verdicts), each as
    fractions."""
    out = []
    for sigma in sigmas:
        for c in lp.classes:
            runs = [measured[(c, sigma, k)] for k in range(lp.seeds if c in RUNGS else 1)]
            row: dict[str, Any] = {"class": c, "sigma": sigma, "n": int(runs[0]["ok8"].size)}
            for d in DURATIONS:
                key = f"ok{d:g}"
                per_seed = [float(np.mean(r[key])) for r in runs]
                row[f"success{d:g}"] = float(np.mean(per_seed))
                row[f"worst{d:g}"] = float(np.min(per_seed))
                row[f"spread{d:g}"] = float(np.std(per_seed))
                row[f"seeds{d:g}"] = per_seed
                row[f"se{d:g}"] = binomial_se(row[f"success{d:g}"], row["n"])
                row[f"_traj{d:g}"] = np.mean([r[key] for r in runs], axis=0)
            times = [r["arrive"][np.isfinite(r["arrive"])] for r in runs]
            means = [float(np.mean(a)) for a in times if a.size]
            row["arrive"] = float(np.mean(means)) if means else None
            row["table1"] = float(np.mean([r["table1"] for r in runs]))
            row["table1_mean"] = float(np.mean([r["table1_mean"] for r in runs]))
            out.append(row)
    limit = {(r["sigma"]): r for r in out if r["class"] == "bayes"}
    for r in out:
        b = limit.get(r["sigma"])
        r["share8"] = r["success8"] / b["success8"] if b and b["success8"] > 0 else None
    return out


def _verdicts(
    rows: list[dict[str, Any]], sigmas: list[float], lp: LadderParams
) -> list[dict[str, Any]]:
    """For each sigma and each class after the first: does it separate from the class
    below it on the ladder (success at 8 s), beyond `VERDICT_Z` SE?"""
    out = []
    for sigma in sigmas:
        at = {r["class"]: r for r in rows if r["sigma"] == sigma}
        order = [c for c in lp.classes if c in at]
        for lower, upper in zip(order, order[1:]):
            a, b = at[upper]["_traj8"], at[lower]["_traj8"]
            diff = float(np.mean(a) - np.mean(b))
            se = paired_se(a, b)
            margin = VERDICT_Z * se
            out.append(
                {
                    "sigma": sigma,
                    "claim": f"{upper} vs {lower}",
                    "difference": round(100 * diff, 2),
                    "margin": round(100 * margin, 2),
                    "paired": bool(a.size == b.size),
                    "verdict": verdict(diff, se),
                }
            )
    for r in rows:  # the per-trajectory arrays are not data to keep
        for d in DURATIONS:
            r.pop(f"_traj{d:g}", None)
    return out


def _tables(rows: list[dict[str, Any]], lp: LadderParams) -> list[Table]:
    cols = [
        "sigma",
        "class",
        "8 s % (± 2 SE)",
        "worst seed",
        "20 s %",
        "worst",
        "share of limit",
        "time to arrive s",
        "Table I S",
    ]
    body = []
    for r in rows:
        learnt = r["class"] in RUNGS
        body.append(
            [
                r["sigma"],
                r["class"],
                percent(r["success8"], r["se8"]),
                f"{100 * r['worst8']:.1f}" if learnt else "",
                percent(r["success20"], r["se20"]),
                f"{100 * r['worst20']:.1f}" if learnt else "",
                "" if r["share8"] is None else f"{100 * r['share8']:.1f}%",
                "" if r["arrive"] is None else f"{r['arrive']:.2f}",
                r["table1"],
            ]
        )
    return [
        Table(
            "The ladder: Table II success from its start, every class on the same draws",
            cols,
            body,
            f"learnt classes over {lp.seeds} training seeds (mean; worst seed); share = "
            "success at 8 s over the Bayesian seeker's; time to arrive: from the start to "
            "the first time from which S >= 3.3 holds to 20 s, over those that arrive",
        )
    ]


def _verdict_table(verdicts: list[dict[str, Any]]) -> Table:
    return Table(
        "Which rung separates from the one below it (success at 8 s)",
        ["sigma", "claim", "difference %", "margin %", "paired", "verdict"],
        [
            [v["sigma"], v["claim"], v["difference"], v["margin"], v["paired"], v["verdict"]]
            for v in verdicts
        ],
        f"above / below: more than {VERDICT_Z:g} SE apart (paired on shared draws)",
    )

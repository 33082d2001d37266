"""A crowd on one source (kind ``crowd``, issue 37): what crowding and contact change.

For each vehicle class of ``[swarm] classes`` and each world size N of ``sizes``, M =
ceil(vehicles / N) worlds of N vehicles start on MODEL.md's crowd ring (N equally
spaced copies of the Table II start rotated about the source; N = 1 is the Table II
start) and drive 20 s on the physics backend, colliding with each other. Measured per
vehicle: Table II's success (true S >= 3.3) at 8 s and 20 s of the one run, the time to
arrive (first S >= 3.3), whether it touched another vehicle.

**Statistics.** The vehicles of one world are not independent (they push each other),
so a share's standard error is taken over worlds: the spread of the M worlds' shares
over sqrt(M), never below the binomial SE of the vehicle runs (at the share shrunk by
half a run, so that 100 % has an error too). Every class
sees the same noise at the same N (same seed: the comparisons between classes at one N
are paired). The verdict of N against N = 1 for a class compares two independent runs:
``verdict(p_N - p_1, sqrt(se_N^2 + se_1^2))`` (beyond 2 SE either way), and says the
smallest difference it resolves (2 SE). A learnt class is reported over its training
seeds: the mean and the worst seed.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.analysis.evaluate import TABLE2_START
from bvphys.analysis.stats import binomial_se, percent, verdict
from bvphys.experiments.common import Result, RunContext, Table
from bvphys.experiments.swarmkit import (
    check_physics,
    class_controllers,
    render_world,
    run_worlds,
    swarm_world,
)
from bvphys.experiments.trained import run_jobs
from bvphys.io.scenario import Scenario
from bvphys.learn.sweep import make_executor
from bvphys.model.params import steps_for
from bvphys.model.seeding import seed_of
from bvphys.model.swarm import crowd_start
from bvphys.model.world import World


def crowd_job(
    world: World,
    ctrl: Any,
    n: int,
    m: int,
    sigma: float,
    durations: tuple[float, ...],
    h: float,
    seed: int,
    threshold: float,
    keep: bool = False,
) -> dict[str, Any]:
    """M worlds of N from the crowd ring: per vehicle ``ok{d}`` (success at each
    duration), ``arrive`` (first time S >= threshold, inf if never), ``touched``; with
    ``keep``, world 0's poses for the animation."""
    poses0 = np.tile(crowd_start(n, TABLE2_START, world.centre), (m, 1))
    poses, contacts = run_worlds(world, ctrl, poses0, sigma, max(durations), h, seed)
    s = world.stimulus.value(poses[..., 0], poses[..., 1])  # (T + 1, B)
    out: dict[str, Any] = {f"ok{d:g}": s[steps_for(d, h)] >= threshold for d in durations}
    hit = s >= threshold
    first = np.argmax(hit, axis=0)
    out["arrive"] = np.where(hit.any(axis=0), first * h, np.inf)
    out["touched"] = contacts > 0
    if keep:
        out["poses"] = poses[:, :n]
    return out


def _share(ok: np.ndarray, n: int, runs: int = 1) -> tuple[float, float]:
    """A share and its SE of per-vehicle flags ``(M N,)``, or their mean over ``runs``
    training seeds: the SE over worlds (module docstring), never below the binomial SE
    of the ``M N runs`` vehicle runs at the share shrunk by half a run, ``(k + 1/2) /
    (n + 1)`` (so that worlds all at 100 %, a world-level SE of 0, still resolve only
    what that many runs can)."""
    per_world = ok.reshape(-1, n).mean(axis=1)
    p = float(per_world.mean())
    total = ok.size * runs
    floor = binomial_se((float(ok.sum()) * runs + 0.5) / (total + 1), total)
    if per_world.size == 1:
        return p, floor
    return p, max(floor, float(per_world.std(ddof=1) / np.sqrt(per_world.size)))


def run(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    check_physics(scenario, "crowd")
    sp = scenario.swarm.quick() if ctx.quick else scenario.swarm
    lp = scenario.ladder.quick() if ctx.quick else scenario.ladder
    ex = scenario.experiment
    sigmas = list(ex.sigmas[:1]) if ctx.quick else list(ex.sigmas)
    h, durations = scenario.sim.h, tuple(ex.durations)
    train_root, eval_root = (seed_of(c) for c in ss.spawn(2))
    t0 = time.perf_counter()
    pool = make_executor(ctx.scheduler, ctx.workers)
    try:
        ctrls = class_controllers(scenario, sp, lp, sigmas, pool, train_root, out, "crowd")
        jobs = {}
        big = max(sp.sizes)
        for i, sigma in enumerate(sigmas):
            for n in sp.sizes:
                seed = seed_of(np.random.SeedSequence([eval_root, i, n]))
                w = swarm_world(scenario.world, sp, n)
                for c in sp.classes:
                    for k, ctrl in enumerate(ctrls[(c, sigma)]):
                        keep = sp.render and n == big and k == 0 and i == 0
                        jobs[(c, sigma, n, k)] = (
                            w, ctrl, n, sp.worlds(n), sigma, durations, h, seed,
                            ex.threshold, keep,
                        )  # fmt: skip
        done = run_jobs(pool, jobs, crowd_job, what="crowd job")
    finally:
        pool.close()
    rows = _rows(done, sp.classes, sigmas, sp.sizes, durations)
    verdicts = _verdicts(rows, durations[-1])
    result = Result(scenario.name, "crowd")
    result.tables += [_table(rows, durations, sp), _verdict_table(verdicts, durations[-1])]
    figs = out / "figures"
    from bvphys.viz.plots import save_figure
    from bvphys.viz.swarm import crowd_figure

    result.figures += save_figure(crowd_figure(rows, durations[-1]), figs / "crowd")
    if sp.render:
        c0 = sp.classes[0]
        poses = done[(c0, sigmas[0], big, 0)]["poses"]
        w = swarm_world(scenario.world, sp, big)
        path = figs / f"crowd_{c0}_N{big}.gif"
        result.figures.append(render_world(w, poses, h, sigmas[0], path, f"{c0}, N = {big}"))
    result.data = {
        "sigmas": sigmas,
        "sizes": list(sp.sizes),
        "vehicles": sp.vehicles,
        "seeds": lp.seeds,
        "rows": rows,
        "verdicts": verdicts,
        "seconds": time.perf_counter() - t0,
    }
    return result


def _rows(
    done: dict[Any, Any],
    classes: tuple[str, ...],
    sigmas: list[float],
    sizes: tuple[int, ...],
    durations: tuple[float, ...],
) -> list[dict[str, Any]]:
    """One row per class, sigma and N (module docstring): shares over seeds (mean and
    worst), their SE over worlds, the arrival times and the share that touched."""
    rows = []
    for sigma in sigmas:
        for c in classes:
            for n in sizes:
                keys = sorted((kk for kk in done if kk[:3] == (c, sigma, n)), key=lambda kk: kk[3])
                runs = [done[kk] for kk in keys]
                row: dict[str, Any] = {"class": c, "sigma": sigma, "N": n, "seeds": len(runs)}
                row["worlds"] = int(runs[0]["touched"].size // n)
                for d in durations:
                    mean_ok = np.mean([r[f"ok{d:g}"] for r in runs], axis=0)
                    row[f"success{d:g}"], row[f"se{d:g}"] = _share(mean_ok, n, len(runs))
                    row[f"worst{d:g}"] = min(float(np.mean(r[f"ok{d:g}"])) for r in runs)
                arrive = np.concatenate([r["arrive"] for r in runs])
                got = arrive[np.isfinite(arrive)]
                row["arrive_median"] = float(np.median(got)) if got.size else None
                row["arrived"] = float(got.size / arrive.size)
                row["touched"] = float(np.mean([np.mean(r["touched"]) for r in runs]))
                rows.append(row)
    return rows


def _verdicts(rows: list[dict[str, Any]], d: float) -> list[dict[str, Any]]:
    """Each class's success at ``d`` with N vehicles against N = 1 (the smallest size)."""
    out = []
    for r in rows:
        base = min(
            (b for b in rows if (b["class"], b["sigma"]) == (r["class"], r["sigma"])),
            key=lambda b: b["N"],
        )
        if r is base:
            continue
        diff = r[f"success{d:g}"] - base[f"success{d:g}"]
        se = float(np.hypot(r[f"se{d:g}"], base[f"se{d:g}"]))
        v = verdict(diff, se)
        out.append(
            {
                "class": r["class"],
                "sigma": r["sigma"],
                "N": r["N"],
                "base_N": base["N"],
                "difference": diff,
                "se": se,
                "verdict": {"above": "crowding raises it", "below": "crowding lowers it"}.get(
                    v, "no change resolved"
                ),
            }
        )
    return out


def _table(rows: list[dict[str, Any]], durations: tuple[float, ...], sp: Any) -> Table:
    cols = ["class", "sigma", "N", "worlds"] + [f"{d:g} s %" for d in durations]
    cols += ["worst seed %", "arrived by 20 s", "median time to arrive (s)", "touched"]
    d = durations[-1]
    body = [
        [
            r["class"],
            f"{r['sigma']:g}",
            r["N"],
            r["worlds"],
            *[percent(r[f"success{x:g}"], r[f"se{x:g}"]) for x in durations],
            f"{100 * r[f'worst{d:g}']:.1f}" if r["seeds"] > 1 else "",
            f"{100 * r['arrived']:.0f}%",
            "" if r["arrive_median"] is None else f"{r['arrive_median']:.2f}",
            f"{100 * r['touched']:.0f}%",
        ]
        for r in rows
    ]
    return Table(
        "A crowd on one source: success against the vehicles per world (physics, colliding)",
        cols,
        body,
        f"at least {sp.vehicles} vehicles per N from the crowd ring; +- 2 SE over worlds; "
        "a learnt class: mean over its training seeds (worst seed beside); touched: "
        "vehicles that touched another vehicle (or an obstacle)",
    )


def _verdict_table(verdicts: list[dict[str, Any]], d: float) -> Table:
    return Table(
        f"Crowding: success at {d:g} s with N vehicles against one alone (computed verdicts)",
        ["class", "sigma", "N", "difference (points)", "resolves (2 SE)", "verdict"],
        [
            [
                v["class"],
                f"{v['sigma']:g}",
                v["N"],
                f"{100 * v['difference']:+.1f}",
                f"{200 * v['se']:.1f}",
                v["verdict"],
            ]
            for v in verdicts
        ],
        "independent runs: SE = sqrt(se_N^2 + se_1^2), each over worlds",
    )

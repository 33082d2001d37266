"""Vehicles that see each other (kind ``mutual``, issue 37): the patterns they make.

Each class of ``[swarm] classes`` (Braitenberg's wirings, by default) drives M worlds
of N vehicles that emit light (MODEL.md), the fixed light off, from scattered starts
(the same starts and noise for every class: paired), in the scenario's world (walls).

**The statistic: the Clark-Evans ratio** ``R = mean nearest-neighbour distance / (0.5
sqrt(A / N))``, the mean distance from each vehicle to its nearest neighbour over the
value expected for N points placed at random on the start square's area A (Clark and
Evans, 1954). It is the standard one-number summary of a point pattern, needs no
length scale of ours, and reads directly: R ~ 1 at the random start, R < 1 clustered
(vehicles gathered near each other: aggression, love), R > 1 spread out (vehicles
keeping apart: fear, exploration). Edge effects bias R at the start a little above 1;
the verdict uses the change of R from the start in each world, where that bias
cancels to first order.

**Verdict** per class: the paired change ``R(t_end) - R(0)`` over worlds, its SE over
worlds (the vehicles of a world are not independent); ``cluster`` where it falls beyond
2 SE, ``spread`` where it rises beyond 2 SE, else no change resolved; beside the
pattern Braitenberg describes for the wiring (``[swarm] expect``), where given.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.analysis.stats import verdict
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
from bvphys.model.swarm import nearest
from bvphys.model.world import World

VERDICTS = {"below": "cluster", "above": "spread"}


def clark_evans(poses: np.ndarray, n: int, area: float) -> np.ndarray:
    """``(..., M)`` the Clark-Evans ratio of each world of poses ``(..., M N, 3)``."""
    nn = nearest(poses[..., :2], n).mean(axis=-1)
    out: np.ndarray = nn / (0.5 * np.sqrt(area / n))
    return out


def mutual_job(
    world: World,
    ctrl: Any,
    poses0: np.ndarray,
    sigma: float,
    times: tuple[float, ...],
    h: float,
    seed: int,
    keep: bool = False,
) -> dict[str, Any]:
    """One class's M worlds: the poses at ``times`` ``(len(times), M N, 3)``, the share
    that touched another vehicle; with ``keep``, world 0's whole path."""
    assert world.swarm is not None
    poses, contacts = run_worlds(world, ctrl, poses0, sigma, max(times), h, seed)
    idx = [steps_for(t, h) if t > 0 else 0 for t in times]
    out: dict[str, Any] = {"at": poses[idx], "touched": float(np.mean(contacts > 0))}
    if keep:
        out["poses"] = poses[:, : world.swarm.size]
    return out


def run(scenario: Scenario, ss: np.random.SeedSequence, out: Path, ctx: RunContext) -> Result:
    from bvphys.envs.swarm_core import scatter  # the environment's own scattered starts

    check_physics(scenario, "mutual")
    sp = scenario.swarm.quick() if ctx.quick else scenario.swarm
    lp = scenario.ladder.quick() if ctx.quick else scenario.ladder
    sigma = scenario.experiment.sigmas[0]
    h, times = scenario.sim.h, tuple(sp.times)
    n = sp.sizes[0]
    m = sp.worlds(n)
    area = (2 * sp.scatter_half_width) ** 2
    train_root, eval_root, start_root = (seed_of(c) for c in ss.spawn(3))
    world = swarm_world(scenario.world, sp, n)
    rng = np.random.default_rng(start_root)
    r = world.physics.radius
    poses0 = np.concatenate([scatter(rng, n, sp.scatter_half_width, world, r) for _ in range(m)])
    t0 = time.perf_counter()
    pool = make_executor(ctx.scheduler, ctx.workers)
    try:
        ctrls = class_controllers(scenario, sp, lp, [sigma], pool, train_root, out, "mutual")
        jobs = {
            (c, k): (world, ctrl, poses0, sigma, times, h, eval_root, sp.render and k == 0)
            for c in sp.classes
            for k, ctrl in enumerate(ctrls[(c, sigma)])
        }
        done = run_jobs(pool, jobs, mutual_job, what="mutual job")
    finally:
        pool.close()
    rows = []
    for i, c in enumerate(sp.classes):
        runs = [done[key] for key in sorted(k for k in done if k[0] == c)]
        ratio = np.mean([clark_evans(x["at"], n, area) for x in runs], axis=0)  # (times, M)
        change = ratio[-1] - ratio[0]
        se_change = float(change.std(ddof=1) / np.sqrt(m)) if m > 1 else float("nan")
        pattern = VERDICTS.get(verdict(float(change.mean()), se_change), "no change resolved")
        expect = sp.expect[i] if sp.expect else ""
        rows.append(
            {
                "class": c,
                "R": ratio.mean(axis=1).tolist(),
                "R_se": (ratio.std(axis=1, ddof=1) / np.sqrt(m)).tolist()
                if m > 1
                else [0.0] * len(times),
                "change": float(change.mean()),
                "change_se": se_change,
                "pattern": pattern,
                "expect": expect,
                "as_described": (pattern == expect) if expect else None,
                "touched": float(np.mean([x["touched"] for x in runs])),
            }
        )
    result = Result(scenario.name, "mutual")
    result.tables.append(_table(rows, times, n, m, sigma))
    from bvphys.viz.plots import save_figure
    from bvphys.viz.swarm import mutual_figure

    figs = out / "figures"
    result.figures += save_figure(mutual_figure(rows, list(times)), figs / "mutual")
    if sp.render:  # every class's; the reduced run the first class's alone
        for c in sp.classes[:1] if ctx.quick else sp.classes:
            path = figs / f"mutual_{c}.gif"
            result.figures.append(render_world(world, done[(c, 0)]["poses"], h, sigma, path, c))
    result.data = {
        "sigma": sigma,
        "N": n,
        "worlds": m,
        "times": list(times),
        "rows": rows,
        "seconds": time.perf_counter() - t0,
    }
    return result


def _table(
    rows: list[dict[str, Any]], times: tuple[float, ...], n: int, m: int, sigma: float
) -> Table:
    cols = ["class", *[f"R at {t:g} s" for t in times], "change (2 SE)", "pattern", "Braitenberg"]
    cols.append("touched")
    body = []
    for r in rows:
        said = (
            "" if not r["expect"] else ("as described" if r["as_described"] else "not as described")
        )
        body.append(
            [
                r["class"],
                *[f"{v:.2f}" for v in r["R"]],
                f"{r['change']:+.2f} ± {2 * r['change_se']:.2f}",
                r["pattern"],
                f"{r['expect']}: {said}" if r["expect"] else "",
                f"{100 * r['touched']:.0f}%",
            ]
        )
    return Table(
        "Vehicles that see each other's light: the Clark-Evans ratio R over time",
        cols,
        body,
        f"{m} worlds of {n} vehicles, sigma = {sigma:g}, same starts and noise for every "
        "class; R < 1 clustered, R > 1 spread out; the change from 0 s, paired over worlds; "
        "touched: vehicles that touched another vehicle or a wall",
    )

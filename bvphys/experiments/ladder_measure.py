"""What the ladder measures of one controller at one sigma (`measure`): Table II success
at 8 s and 20 s from a start, each trajectory's time to arrive, Table I's stimulus, a
dead-reckoning class's drift; `measure_job` the same from a controller file, for the
executor's workers (`bvphys.experiments.ladder`, `bvphys.experiments.ladder_starts`)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from bvphys.analysis.evaluate import TABLE1_START, TABLE2_START, arrivals
from bvphys.io.controllers import controller_from_json
from bvphys.model.protocol import Controller, has
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

#: the control step of a scenario that sets none (the scenario's [sim] h rules)
H = 0.05
DURATIONS = (8.0, 20.0)


def measure(
    world: World,
    ctrl: Controller,
    sigma: float,
    n: int,
    seed: int,
    backend: str = "kinematic",
    start: tuple[float, float, float] = TABLE2_START,
    table1: bool = True,
    h: float = H,
    arrive: bool = True,
) -> dict[str, Any]:
    """Table II success at 8 s and 20 s (one run from ``start``) and, with ``table1``,
    Table I's stimulus at the mean final position at 8 s, with ``n`` trajectories on
    the noise of ``seed``: ``{"ok8", "ok20"}`` per-trajectory successes ``(n,)``, the
    Table I numbers, with ``arrive`` ``"arrive"`` each trajectory's time to arrive (s;
    NaN where it has not by 20 s: `bvphys.analysis.evaluate.arrival_times`; every step
    kept for it), the contact fraction
    (physics) and, for a class with a position
    estimate of its own (capability ``dead_reckoning``: the seeker), its error at 8 s
    and 20 s (mean distance, length units)."""
    s2, s1 = np.random.SeedSequence(seed).spawn(2)
    kw: dict[str, Any] = {"sigma": sigma, "backend": backend}
    reckons = has(ctrl, "dead_reckoning")
    fn = ctrl.dead_reckoned if reckons else None  # type: ignore[attr-defined]
    p0 = np.tile(start, (n, 1))
    got = arrivals(
        world, ctrl, p0, DURATIONS, h, np.random.default_rng(s2), window=0.0, fn=fn,
        arrive=arrive, **kw,
    )  # fmt: skip
    ok = got.success(world)
    out: dict[str, Any] = {
        "ok8": ok[0],
        "ok20": ok[1],
        "contacts": float(np.mean(got.contacts > 0)),
    }
    if arrive:
        out["arrive"] = got.arrive
    if reckons:
        for d, est, poses in zip(DURATIONS, got.values, got.poses):
            out[f"drift{d:g}"] = float(np.mean(np.hypot(*(est - poses[:, :2]).T)))
    if table1:
        t1 = simulate(
            world,
            ctrl,
            np.tile(TABLE1_START, (n, 1)),
            DURATIONS[0],
            h,
            np.random.default_rng(s1),
            record=False,
            **kw,
        )
        m = t1.final_poses[:, :2].mean(axis=0)
        stim = world.stimulus
        out["table1"] = float(stim.value(m[0], m[1]))
        out["table1_mean"] = float(np.mean(stim.value(t1.final_poses[:, 0], t1.final_poses[:, 1])))
    return out


def measure_job(
    world: World, ctrl_json: dict[str, Any], sigma: float, n: int, seed: int, **kw: Any
) -> dict[str, Any]:
    t0 = time.perf_counter()
    out = measure(world, controller_from_json(ctrl_json, world=world), sigma, n, seed, **kw)
    return out | {"seconds": time.perf_counter() - t0}

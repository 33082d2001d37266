"""The ladder's other starts (issue 36): every class from four starts other than Table
II's and with the source moved, at one sigma, on the same draws for every class, beside
its success from the Table II start (`bvphys.experiments.ladder`), so that a class that
learnt the one start shows as a gap."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from bvphys.analysis.evaluate import TABLE2_START
from bvphys.experiments.common import Table
from bvphys.experiments.ladder_measure import measure_job
from bvphys.experiments.trained import run_jobs
from bvphys.io.ladder import RUNGS, LadderParams
from bvphys.model.seeding import seed_of
from bvphys.model.stimulus import Stimulus
from bvphys.model.world import World

#: four other starts (x, y, theta) than Table II's (issue 36): the far side facing away,
#: below the source facing up, the near side turned away, Table II's heading 0.5 rad off
OTHER_STARTS = (
    (2.8, 1.2, np.pi),
    (0.0, -3.0, np.pi / 2),
    (-2.0, 2.0, -np.pi / 4),
    (-2.8, 1.2, 0.5),
)
#: where the moved-source task puts the source (its Table II start moved with it)
SHIFT = (0.8, -0.6)


def _other_job(
    world: World,
    ctrl_json: dict[str, Any],
    sigma: float,
    n: int,
    seed: int,
    case: int,
    h: float,
    backend: str,
) -> dict[str, Any]:
    """Success at 8 s from other start ``case`` (`other_cases`), ``{"ok8"}``."""
    w, start = other_cases(world)[case][1:]
    out = measure_job(
        w, ctrl_json, sigma, n, seed, start=start, table1=False, h=h, backend=backend,
        arrive=False,
    )  # fmt: skip
    return {"ok8": out["ok8"]}


def other_cases(world: World) -> list[tuple[str, World, tuple[float, float, float]]]:
    """``(label, world, start)`` of the four other starts (`OTHER_STARTS`) and the
    moved-source task (every source at `SHIFT`, the Table II start moved with it)."""
    out = [(f"({x:g}, {y:g}, {th:.2f})", world, (x, y, th)) for x, y, th in OTHER_STARTS]
    moved = replace(
        world, stimulus=Stimulus(tuple(replace(s, centre=SHIFT) for s in world.stimulus.sources))
    )
    x, y, th = TABLE2_START
    dx, dy = SHIFT[0] - world.centre[0], SHIFT[1] - world.centre[1]
    out.append((f"source at ({SHIFT[0]:g}, {SHIFT[1]:g})", moved, (x + dx, y + dy, th)))
    return out


def other_starts(
    pool: Any,
    lp: LadderParams,
    world: World,
    controllers: dict[Any, Any],
    fixed: dict[str, dict[str, Any]],
    seed: int,
    h: float,
    backend: str = "kinematic",
) -> list[dict[str, Any]]:
    """Every class's success at 8 s at ``lp.bodies_sigma`` from each of `other_cases`
    (the learnt ones: mean over seeds), ``lp.other_trajectories`` each, the same draws
    for every class."""
    at, n = lp.bodies_sigma, lp.other_trajectories
    labels = [c[0] for c in other_cases(world)]
    jobs = {}
    for c in lp.classes:
        seeds = range(lp.seeds) if c in RUNGS else range(1)
        for k in seeds:
            js = controllers[(c, at, k)] if c in RUNGS else fixed[c]
            for i in range(len(labels)):
                case_seed = seed_of(np.random.SeedSequence([seed, i]))
                jobs[(c, k, i)] = (world, js, at, n, case_seed, i, h, backend)
    done = run_jobs(pool, jobs, _other_job, what="ladder job")
    rows = []
    for c in lp.classes:
        seeds = range(lp.seeds) if c in RUNGS else range(1)
        rates = [float(np.mean([np.mean(done[(c, k, i)]["ok8"]) for k in seeds])) for i in
                 range(len(labels))]  # fmt: skip
        rows.append({"class": c, "sigma": at, "n": n, "cases": labels, "success8": rates})
    return rows


def other_starts_table(others: list[dict[str, Any]], rows: list[dict[str, Any]]) -> Table:
    main = {(r["class"], r["sigma"]): r["success8"] for r in rows}
    labels = others[0]["cases"]
    body = []
    for o in others:
        ref = main[(o["class"], o["sigma"])]
        gap = max(abs(s - ref) for s in o["success8"])
        body.append(
            [o["class"], f"{100 * ref:.1f}", *(f"{100 * s:.1f}" for s in o["success8"]),
             f"{100 * gap:.1f}"]
        )  # fmt: skip
    return Table(
        f"Other starts and a moved source, sigma = {others[0]['sigma']:g} (success % at 8 s)",
        ["class", "Table II start", *labels, "largest gap"],
        body,
        f"{others[0]['n']} trajectories a case (the learnt classes: mean over their seeds), "
        "the same draws for every class; Table II start: the held-out run above; the moved "
        "source with the Table II start moved with it; largest gap: from the Table II start",
    )

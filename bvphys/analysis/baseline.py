"""The hand-tuned baseline: the best line ``F = a (4 - s)`` found by a grid over ``a``.

Each ``a`` is evaluated exactly as the learnt controllers are (Tables I and II, MODEL.md):
Table I from (-2.8, 0), Table II from (-2.8, 1.2), at each duration; the best ``a`` is
reported per table and duration (the highest stimulus at the mean final position, the
highest success rate).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from bvphys.analysis.evaluate import TABLE1_START, TABLE2_START, evaluate_tables
from bvphys.model.controllers import LinearController
from bvphys.sim.rollout import World

DEFAULT_GRID = tuple(round(0.05 * i, 2) for i in range(2, 21))  # 0.1 ... 1.0
__all__ = ["DEFAULT_GRID", "TABLE1_START", "TABLE2_START", "grid_search"]


def grid_search(
    world: World,
    sigma: float,
    a_values: Sequence[float] = DEFAULT_GRID,
    durations: Sequence[float] = (8.0, 20.0),
    trajectories: int = 4000,
    trials: int = 2000,
    h: float = 0.05,
    seed: int = 0,
    backend: str = "kinematic",
) -> dict[str, Any]:
    """Evaluate every ``a``; returns rows and the best ``a`` per (table, duration)."""
    rows = []
    ss = np.random.SeedSequence(seed)
    for a, child in zip(a_values, ss.spawn(len(a_values))):
        ctrl = LinearController(a=float(a))
        row: dict[str, Any] = {"a": float(a)}
        for dur in durations:
            t1, t2 = evaluate_tables(
                world, ctrl, [sigma], dur, trajectories, trials, h, child, backend
            )
            row[f"table1@{dur:g}"] = t1[0].to_dict()
            row[f"table2@{dur:g}"] = t2[0].to_dict()
        rows.append(row)
    best = {}
    for dur in durations:
        k1, k2 = f"table1@{dur:g}", f"table2@{dur:g}"
        b1 = max(rows, key=lambda r: r[k1]["stimulus_at_mean_final_position"])
        b2 = max(rows, key=lambda r: r[k2]["success_rate"])
        best[k1] = {"a": b1["a"], **b1[k1]}
        best[k2] = {"a": b2["a"], **b2[k2]}
    return {"sigma": sigma, "grid": list(a_values), "rows": rows, "best": best}

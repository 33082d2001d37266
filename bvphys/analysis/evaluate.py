"""Evaluation of a controller as in Tables I and II (Section III-C).

For each sigma, B vehicles start from one pose and run for a duration; from the final
poses we report

* ``stimulus_at_mean_final_position`` — S at the mean final position: Table I's figure
  (MODEL.md), with a delta-method standard error ``sqrt(g^T C g / n)``,
* ``mean_final_stimulus`` — the mean of S at the final positions, with its standard error,
* ``success_rate`` — the fraction whose final true stimulus is >= ``threshold`` (3.3,
  Table II), with a Wilson 95% interval ``success_ci95``,
* ``mean_final_pose`` — ``(x, y, theta)``, and ``lost_fraction`` — the fraction that ever
  had its heading more than 90 degrees off the source.

All sigmas run as one batch (one ``simulate`` call), so an 11-sigma table costs one pass.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.controllers import Controller
from bvphys.sim.rollout import World, simulate

FloatArray = NDArray[np.float64]

#: Table II: success when the final true stimulus is at least this (within ~0.9 of the source).
SUCCESS_THRESHOLD = 3.3
Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (default 95%)."""
    if n <= 0:
        raise BvphysError("a success rate needs at least one trial")
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def summarize(
    world: World,
    final_poses: FloatArray,
    lost: NDArray[np.bool_],
    threshold: float = SUCCESS_THRESHOLD,
    contacts: NDArray[np.int64] | None = None,
) -> dict[str, Any]:
    """Table I / II figures of one group of final poses ``(n, 3)`` and lost flags ``(n,)``
    (and, with obstacles, the fraction of vehicles that touched one: ``contact_fraction``)."""
    n = final_poses.shape[0]
    xy = final_poses[:, :2]
    mean_xy = xy.mean(axis=0)
    s_final = world.stimulus.value(xy[:, 0], xy[:, 1])
    s_at_mean = float(world.stimulus.value(mean_xy[0], mean_xy[1]))
    gx, gy = world.stimulus.grad(mean_xy[0], mean_xy[1])
    g = np.array([gx, gy], dtype=float)
    cov = np.cov(xy.T) if n > 1 else np.zeros((2, 2))
    se_at_mean = float(math.sqrt(max(g @ cov @ g, 0.0) / n))
    k = int(np.count_nonzero(s_final >= threshold))
    lo, hi = wilson_interval(k, n)
    return {
        "stimulus_at_mean_final_position": s_at_mean,
        "stimulus_at_mean_final_position_se": se_at_mean,
        "mean_final_stimulus": float(s_final.mean()),
        "mean_final_stimulus_se": float(s_final.std(ddof=1) / math.sqrt(n)) if n > 1 else 0.0,
        "success_rate": k / n,
        "success_ci95": [lo, hi],
        "successes": k,
        "trajectories": n,
        "mean_final_pose": [float(v) for v in final_poses.mean(axis=0)],
        "lost_fraction": float(np.mean(lost)),
        "contact_fraction": float(np.mean(contacts > 0)) if contacts is not None else 0.0,
    }


def evaluate(
    world: World,
    controller: Controller,
    sigmas: Sequence[float],
    start: Sequence[float],
    trajectories: int,
    duration: float,
    h: float,
    rng: np.random.Generator,
    *,
    backend: str = "kinematic",
    threshold: float = SUCCESS_THRESHOLD,
    threads: int = 1,
) -> list[dict[str, Any]]:
    """Evaluate ``controller`` at each sigma from pose ``start = (x, y, theta)``
    (``threads`` for the compiled kernels; the numbers do not depend on it).

    Returns one dict per sigma (see :func:`summarize`), with ``sigma``, ``duration`` and
    ``backend`` added.
    """
    if trajectories < 1:
        raise BvphysError(f"trajectories must be >= 1, got {trajectories}")
    sig = np.asarray(list(sigmas), dtype=float)
    if sig.ndim != 1 or sig.size == 0:
        raise BvphysError("give at least one sigma")
    if np.any(sig < 0) or not np.all(np.isfinite(sig)):
        raise BvphysError(f"sigma must be >= 0, got {sig.tolist()}")
    if len(start) != 3:
        raise BvphysError(f"the start pose must be X,Y,THETA, got {list(start)}")
    b = trajectories * sig.size
    poses0 = np.tile(np.asarray(start, dtype=float), (b, 1))
    roll = simulate(
        world,
        controller,
        poses0,
        duration,
        h,
        rng,
        backend=backend,
        sigma=np.repeat(sig, trajectories),
        record=False,
        threads=threads,
    )
    final = roll.final_poses.reshape(sig.size, trajectories, 3)
    lost = roll.lost.reshape(sig.size, trajectories)
    contacts = roll.contacts.reshape(sig.size, trajectories)
    out = []
    for i, s in enumerate(sig):
        row = {"sigma": float(s), "duration": float(duration), "backend": backend}
        row.update(summarize(world, final[i], lost[i], threshold, contacts[i]))
        out.append(row)
    return out


#: The paper's start poses: Table I (and Fig. 4) and Table II (and Fig. 5).
TABLE1_START = (-2.8, 0.0, 0.0)
TABLE2_START = (-2.8, 1.2, 0.0)


def evaluate_tables(
    world: World,
    controller: Controller,
    sigmas: Sequence[float],
    duration: float,
    trajectories: int,
    trials: int,
    h: float,
    ss: np.random.SeedSequence,
    backend: str = "kinematic",
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Table I (``trajectories`` from :data:`TABLE1_START`) and Table II (``trials`` from
    :data:`TABLE2_START`) figures per sigma, each with its own child of ``ss``."""
    s1, s2 = ss.spawn(2)
    t1 = evaluate(
        world,
        controller,
        sigmas,
        TABLE1_START,
        trajectories,
        duration,
        h,
        np.random.default_rng(s1),
        backend=backend,
    )
    t2 = evaluate(
        world,
        controller,
        sigmas,
        TABLE2_START,
        trials,
        duration,
        h,
        np.random.default_rng(s2),
        backend=backend,
    )
    return t1, t2

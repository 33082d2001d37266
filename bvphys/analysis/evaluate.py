"""Evaluation of a controller as in Tables I and II (Section III-C).

For each sigma, B vehicles start from one pose and run for a duration; from the final
poses we report

* ``stimulus_at_mean_final_position`` — S at the mean final position: Table I's figure
  (MODEL.md), with a delta-method standard error ``sqrt(g^T C g / n)``,
* ``mean_final_stimulus`` — the mean of S at the final positions, with its standard error,
* ``success_rate`` — the fraction whose final true stimulus is >= ``threshold`` (3.3,
  Table II), with a Wilson 95% interval ``success_ci95``,
* ``stayed_rate`` — "arrived and stayed": the fraction whose true stimulus is >=
  ``threshold`` at every step of the last ``stay_window`` (2 time units) of the run, with
  its Wilson interval ``stayed_ci95``. Unlike the paper's success it cannot be earned by
  passing through the source at t_f,
* ``mean_final_pose`` — ``(x, y, theta)``, and ``lost_fraction`` — the fraction that ever
  had its heading more than 90 degrees off the source.

All sigmas run as one batch, so an 11-sigma table costs one pass. The run is simulated
in two pieces, the last ``stay_window`` recorded; the state carries the noise key and
the step count (counter-based noise), so the pieces draw what one run would and the
final poses are the same to the last bit (the physics backend, whose bodies carry
velocities, runs in one recorded piece instead).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any, NamedTuple, overload

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.classes import AnyController
from bvphys.model.params import SUCCESS_THRESHOLD, steps_for
from bvphys.model.seeding import RNGLike, as_generator
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from bvphys.sim.state import SimState

FloatArray = NDArray[np.float64]

#: "Arrived and stayed": S >= SUCCESS_THRESHOLD over the last this many time units.
STAY_WINDOW = 2.0
Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (default 95%)."""
    if n <= 0:
        raise BvphysError("a success rate needs at least one trial")
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    # at 0 or n successes the bound is exactly 0 or 1 (the formula leaves rounding dust)
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi


def summarize(
    world: World,
    final_poses: FloatArray,
    lost: NDArray[np.bool_],
    threshold: float = SUCCESS_THRESHOLD,
    contacts: NDArray[np.int64] | None = None,
    window_min: FloatArray | None = None,
) -> dict[str, Any]:
    """Table I / II figures of one group of final poses ``(n, 3)`` and lost flags ``(n,)``
    (and, with obstacles, the fraction of vehicles that touched one: ``contact_fraction``;
    given ``window_min (n,)``, the least true stimulus over the last steps, the
    arrived-and-stayed rate)."""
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
    } | (_stayed(window_min, threshold) if window_min is not None else {})


def _stayed(window_min: FloatArray, threshold: float) -> dict[str, Any]:
    n = window_min.size
    k = int(np.count_nonzero(window_min >= threshold))
    lo, hi = wilson_interval(k, n)
    return {"stayed_rate": k / n, "stayed_ci95": [lo, hi], "stayed": k}


class Windowed(NamedTuple):
    """What :func:`run_with_window` returns for B vehicles."""

    final_poses: FloatArray  # (B, 3)
    lost: NDArray[np.bool_]  # (B,)
    contacts: NDArray[np.int64]  # (B,)
    low: FloatArray  # (B,) least true stimulus over the window
    state: SimState  # the state at the end (continue a run from it)


def run_with_window(
    world: World,
    controller: AnyController,
    poses0: FloatArray | None,
    duration: float,
    h: float,
    rng: RNGLike,
    window: float = STAY_WINDOW,
    state: SimState | None = None,
    **kw: Any,
) -> Windowed:
    """Run B vehicles as :func:`simulate` would (from ``poses0 (B, 3)`` or ``state``),
    unrecorded, and return the final poses ``(B, 3)``, the lost flags and contact counts
    ``(B,)``, the least true stimulus ``(B,)`` of each vehicle over the last ``window``
    (time units; all of a shorter run), and the final state: the run is two segments, the
    second continuing the first's state."""
    stim = world.stimulus
    rng = as_generator(rng)
    start = max(0.0, duration - window)
    if kw.get("backend") == "physics" or start <= 0.0:
        roll = simulate(world, controller, poses0, duration, h, rng, state=state, **kw)
        path = roll.poses[steps_for(start, h) if start > 0 else 0 :]
        low = stim.value(path[..., 0], path[..., 1]).min(axis=0)
        return Windowed(roll.final_poses, roll.lost, roll.contacts, low, roll.state)
    head = simulate(world, controller, poses0, start, h, rng, record=False, state=state, **kw)
    tail = simulate(world, controller, None, duration - start, h, rng, state=head.state, **kw)
    low = stim.value(tail.poses[..., 0], tail.poses[..., 1]).min(axis=0)
    return Windowed(tail.final_poses, tail.lost, tail.contacts, low, tail.state)


@dataclass(frozen=True)
class SigmaResult:
    """Table I / II figures of one controller at one sigma (:func:`evaluate`'s rows).

    Dict-style access (``row["success_rate"]``) and :meth:`to_dict` (the JSON form) give
    the same fields.

    Attributes:
        sigma, duration, backend: what was run (noise intensity; time units; simulator).
        stimulus_at_mean_final_position: Table I's number (stimulus units), with its
            standard error ``stimulus_at_mean_final_position_se`` (delta method).
        mean_final_stimulus, mean_final_stimulus_se: the mean of the final true stimuli.
        success_rate, success_ci95, successes, trajectories: Table II's number (true S
            >= the threshold at the end), its Wilson 95% interval, counts.
        mean_final_pose: ``(x, y, theta)`` averaged over the vehicles.
        lost_fraction: vehicles that ever lost the source; contact_fraction: that
            touched an obstacle (physics backend).
        stayed_rate, stayed_ci95, stayed: "arrived and stayed" (S >= the threshold over
            the whole stay window).
    """

    sigma: float
    duration: float
    backend: str
    stimulus_at_mean_final_position: float
    stimulus_at_mean_final_position_se: float
    mean_final_stimulus: float
    mean_final_stimulus_se: float
    success_rate: float
    success_ci95: tuple[float, float]
    successes: int
    trajectories: int
    mean_final_pose: tuple[float, float, float]
    lost_fraction: float
    contact_fraction: float
    stayed_rate: float
    stayed_ci95: tuple[float, float]
    stayed: int

    def to_dict(self) -> dict[str, Any]:
        """The row as plain JSON types (lists for the tuples)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    def __getitem__(self, key: str) -> Any:
        if key not in _ROW_FIELDS:
            raise KeyError(key)
        value = getattr(self, key)
        return list(value) if isinstance(value, tuple) else value  # as to_dict() has it

    def __contains__(self, key: object) -> bool:
        return key in _ROW_FIELDS


_ROW_FIELDS = frozenset(f.name for f in fields(SigmaResult))


@dataclass(frozen=True)
class Evaluation(Sequence[SigmaResult]):
    """What :func:`evaluate` returns: one :class:`SigmaResult` per sigma, in order (a
    sequence: ``result[0]``, ``len(result)``, iteration), with :meth:`to_dict` (the JSON
    form: a list of dicts) and :meth:`table` (a text table)."""

    rows: tuple[SigmaResult, ...]

    @overload
    def __getitem__(self, i: int) -> SigmaResult: ...

    @overload
    def __getitem__(self, i: slice) -> Sequence[SigmaResult]: ...

    def __getitem__(self, i: int | slice) -> SigmaResult | Sequence[SigmaResult]:
        return self.rows[i]

    def __len__(self) -> int:
        return len(self.rows)

    def to_dict(self) -> list[dict[str, Any]]:
        return [r.to_dict() for r in self.rows]

    def table(self) -> str:
        """The Table I / II view: sigma, S at the mean final position, success with its
        Wilson 95% interval, arrived-and-stayed, lost."""
        names = (("sigma", 6), ("S(mean x)", 10), ("success %", 10), ("95% CI", 15))
        head = " ".join(f"{n:>{w}}" for n, w in names) + f" {'stayed %':>9} {'lost %':>7}"
        lines = [head]
        for r in self.rows:
            lo, hi = r.success_ci95
            lines.append(
                f"{r.sigma:6.3f} {r.stimulus_at_mean_final_position:10.4f} "
                f"{100 * r.success_rate:10.1f} {f'[{100 * lo:.1f}, {100 * hi:.1f}]':>15} "
                f"{100 * r.stayed_rate:9.1f} {100 * r.lost_fraction:7.1f}"
            )
        return "\n".join(lines)


def evaluate(
    world: World,
    controller: AnyController,
    sigmas: Sequence[float],
    *,
    start: Sequence[float],
    trajectories: int,
    duration: float = 8.0,
    h: float = 0.05,
    rng: RNGLike = None,
    backend: str = "kinematic",
    threshold: float = SUCCESS_THRESHOLD,
    threads: int = 1,
    stay_window: float = STAY_WINDOW,
    engine: str = "auto",
) -> Evaluation:
    """Evaluate ``controller`` at each sigma: ``trajectories`` vehicles from ``start =
    (x, y, theta)`` for ``duration`` time units with step ``h``, with the noise of
    ``rng`` (a Generator, or anything ``np.random.default_rng`` takes) (``threads`` for
    the compiled kernels; the numbers do not depend on it; ``stay_window`` for the
    arrived-and-stayed rate, time units; ``engine`` as in
    :func:`bvphys.sim.rollout.simulate`).

    Returns an :class:`Evaluation`: one :class:`SigmaResult` per sigma (see
    :func:`summarize` for the figures).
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
    final_poses, lost_all, contacts_all, low, _ = run_with_window(
        world,
        controller,
        poses0,
        duration,
        h,
        rng,
        stay_window,
        backend=backend,
        sigma=np.repeat(sig, trajectories),
        threads=threads,
        engine=engine,
    )
    final = final_poses.reshape(sig.size, trajectories, 3)
    lost = lost_all.reshape(sig.size, trajectories)
    contacts = contacts_all.reshape(sig.size, trajectories)
    lows = low.reshape(sig.size, trajectories)
    out = []
    for i, s in enumerate(sig):
        row: dict[str, Any] = {"sigma": float(s), "duration": float(duration), "backend": backend}
        row.update(summarize(world, final[i], lost[i], threshold, contacts[i], lows[i]))
        for key in ("success_ci95", "stayed_ci95", "mean_final_pose"):
            row[key] = tuple(row[key])
        out.append(SigmaResult(**row))
    return Evaluation(tuple(out))


#: The paper's start poses: Table I (and Fig. 4) and Table II (and Fig. 5).
TABLE1_START = (-2.8, 0.0, 0.0)
TABLE2_START = (-2.8, 1.2, 0.0)


def evaluate_tables(
    world: World,
    controller: AnyController,
    sigmas: Sequence[float],
    duration: float,
    trajectories: int,
    trials: int,
    h: float,
    ss: RNGLike,
    backend: str = "kinematic",
) -> tuple[Evaluation, Evaluation]:
    """Table I (``trajectories`` from :data:`TABLE1_START`) and Table II (``trials`` from
    :data:`TABLE2_START`) figures per sigma, each with its own child stream of ``ss``
    (anything ``np.random.default_rng`` takes: a SeedSequence, an int, a Generator)."""
    s1, s2 = as_generator(ss).spawn(2)
    t1 = evaluate(
        world,
        controller,
        sigmas,
        start=TABLE1_START,
        trajectories=trajectories,
        duration=duration,
        h=h,
        rng=np.random.default_rng(s1),
        backend=backend,
    )
    t2 = evaluate(
        world,
        controller,
        sigmas,
        start=TABLE2_START,
        trajectories=trials,
        duration=duration,
        h=h,
        rng=np.random.default_rng(s2),
        backend=backend,
    )
    return t1, t2

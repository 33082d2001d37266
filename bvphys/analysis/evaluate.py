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

All sigmas run as one batch, so an 11-sigma table costs one pass, and each is one run
that keeps its trailing ``stay_window`` (`SaveAt`);
`evaluate_times` gives the figures at several times of one run (success at 8 s
and 20 s), from `arrivals`, the one routine for success and arrival at several
times that every experiment uses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any, overload

import numpy as np
from numpy.typing import NDArray

from bvphys.analysis.stats import wilson_interval
from bvphys.errors import BvphysError
from bvphys.model.floats import as_float64
from bvphys.model.params import SUCCESS_THRESHOLD, steps_for
from bvphys.model.protocol import Controller
from bvphys.model.seeding import RNGLike, as_generator
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from bvphys.sim.saveat import SaveAt
from bvphys.sim.state import SimState

FloatArray = NDArray[np.float64]

#: "Arrived and stayed": S >= SUCCESS_THRESHOLD over the last this many time units.
STAY_WINDOW = 2.0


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


@dataclass(frozen=True)
class Arrivals:
    """Where B vehicles are at J times of one run (`arrivals`).

    Attributes:
        times: ``(J,)`` the times (time units).
        poses: ``(J, B, 3)`` the poses there.
        low: ``(J, B)`` the least true stimulus over the window ending at each time.
        lost: ``(J, B)`` lost the source by each time.
        contacts: ``(B,)`` steps touching an obstacle over the whole run (physics).
        state: the run's final state.
        values: ``fn`` of the controller state at each time (where asked for).
        arrive: ``(B,)`` (where asked for) each vehicle's time to arrive (time units):
            the first time from which the true stimulus stays >= the success threshold
            to the run's end (0 where it starts there), NaN where it is below at the end.
    """

    times: tuple[float, ...]
    poses: FloatArray
    low: FloatArray
    lost: NDArray[np.bool_]
    contacts: NDArray[np.int64]
    state: SimState
    values: tuple[Any, ...] = ()
    arrive: FloatArray | None = None

    def stimulus(self, world: World) -> FloatArray:
        """``(J, B)`` the true stimulus at each vehicle's pose at each time."""
        return world.stimulus.value(self.poses[..., 0], self.poses[..., 1])

    def success(self, world: World, threshold: float = SUCCESS_THRESHOLD) -> NDArray[np.bool_]:
        """``(J, B)`` Table II's success: true S >= ``threshold`` at each time."""
        return self.stimulus(world) >= threshold

    def stayed(self, threshold: float = SUCCESS_THRESHOLD) -> NDArray[np.bool_]:
        """``(J, B)`` arrived and stayed: S >= ``threshold`` over each window."""
        return self.low >= threshold


def arrivals(
    world: World,
    controller: Controller,
    poses0: FloatArray | None,
    times: Sequence[float],
    h: float,
    rng: RNGLike,
    *,
    window: float = STAY_WINDOW,
    fn: Any = None,
    state: SimState | None = None,
    arrive: bool = False,
    **kw: Any,
) -> Arrivals:
    """One run of B vehicles (as `simulate` takes them, ``kw`` its options) to the
    last of ``times`` (time units), keeping the poses at each time and every step of the
    ``window`` before it (clipped at the run's start): the poses, the least true
    stimulus over each window, ``fn`` of the controller state at each time and, with
    ``arrive``, each vehicle's time to arrive (`Arrivals.arrive`: every step kept)."""
    ts = tuple(float(t) for t in times)
    if not ts or any(t <= 0 for t in ts):
        raise BvphysError(f"arrival times must be > 0, got {list(ts)}")
    spans = tuple((max(0.0, t - window), t) for t in ts)
    save = SaveAt(ts=ts, spans=spans + (((0.0, max(ts)),) if arrive else ()), fn=fn)
    roll = simulate(world, controller, poses0, max(ts), h, rng, save=save, state=state, **kw)
    stim = world.stimulus
    poses = np.stack([roll.at(t) for t in ts])
    low = np.stack(
        [
            stim.value(seg[..., 0], seg[..., 1]).min(axis=0)
            for seg in (roll.between(max(0.0, t - window), t) for t in ts)
        ]
    )
    # lost by time t: not alive at t (alive turns false at the first lost pose and stays)
    rows = roll.steps.searchsorted([steps_for(t, h) for t in ts])
    lost = ~roll.alive[rows]
    times_in = None
    if arrive:
        whole = roll.between(0.0, max(ts))
        times_in = arrival_times(stim.value(whole[..., 0], whole[..., 1]), h)
    return Arrivals(ts, poses, low, lost, roll.contacts, roll.state, roll.values, times_in)


def arrival_times(s: FloatArray, h: float, threshold: float = SUCCESS_THRESHOLD) -> FloatArray:
    """Each vehicle's time to arrive from its true stimulus at every step, ``s (T + 1,
    B)`` from time 0 by steps of ``h``: ``(B,)`` the first time from which ``s >=
    threshold`` holds to the last step (0 where it holds throughout), NaN where the last
    step is below it."""
    below = s < threshold
    n = below.shape[0]
    # the last step below the threshold (-1 where none); arrival is the step after it
    last = np.where(below.any(axis=0), n - 1 - np.argmax(below[::-1], axis=0), -1)
    return np.where(last < n - 1, (last + 1) * h, np.nan)


@dataclass(frozen=True)
class SigmaResult:
    """Table I / II figures of one controller at one sigma (`evaluate`'s rows).

    Dict-style access (``row["success_rate"]``) and `to_dict` (the JSON form) give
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
    """What `evaluate` returns: one `SigmaResult` per sigma, in order (a
    sequence: ``result[0]``, ``len(result)``, iteration), with `to_dict` (the JSON
    form: a list of dicts) and `table` (a text table)."""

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
    controller: Controller,
    sigmas: Sequence[float] | float,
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
    `bvphys.sim.rollout.simulate`).

    Returns an `Evaluation`: one `SigmaResult` per sigma (see
    `summarize` for the figures).
    """
    return evaluate_times(
        world,
        controller,
        sigmas,
        start=start,
        trajectories=trajectories,
        durations=(duration,),
        h=h,
        rng=rng,
        backend=backend,
        threshold=threshold,
        threads=threads,
        stay_window=stay_window,
        engine=engine,
    )[0]


def evaluate_times(
    world: World,
    controller: Controller,
    sigmas: Sequence[float] | float,
    *,
    start: Sequence[float],
    trajectories: int,
    durations: Sequence[float],
    h: float = 0.05,
    rng: RNGLike = None,
    backend: str = "kinematic",
    threshold: float = SUCCESS_THRESHOLD,
    threads: int = 1,
    stay_window: float = STAY_WINDOW,
    engine: str = "auto",
) -> tuple[Evaluation, ...]:
    """`evaluate` at each of ``durations`` (time units) of one run: one
    `Evaluation` per duration, the later ones continuing the earlier (success
    at 8 s and at 20 s of the same vehicles)."""
    if trajectories < 1:
        raise BvphysError(f"trajectories must be >= 1, got {trajectories}")
    sig = np.atleast_1d(as_float64(sigmas))
    if sig.ndim != 1 or sig.size == 0:
        raise BvphysError("give at least one sigma")
    if np.any(sig < 0) or not np.all(np.isfinite(sig)):
        raise BvphysError(f"sigma must be >= 0, got {sig.tolist()}")
    if len(start) != 3:
        raise BvphysError(f"the start pose must be X,Y,THETA, got {list(start)}")
    b = trajectories * sig.size
    poses0 = np.tile(as_float64(start), (b, 1))
    got = arrivals(
        world,
        controller,
        poses0,
        durations,
        h,
        rng,
        window=stay_window,
        backend=backend,
        sigma=np.repeat(sig, trajectories),
        threads=threads,
        engine=engine,
    )
    contacts = got.contacts.reshape(sig.size, trajectories)
    out = []
    for j, dur in enumerate(got.times):
        lost = got.lost[j].reshape(sig.size, trajectories)
        final = got.poses[j].reshape(sig.size, trajectories, 3)
        lows = got.low[j].reshape(sig.size, trajectories)
        rows = []
        for i, s in enumerate(sig):
            row: dict[str, Any] = {"sigma": float(s), "duration": float(dur), "backend": backend}
            row.update(summarize(world, final[i], lost[i], threshold, contacts[i], lows[i]))
            for key in ("success_ci95", "stayed_ci95", "mean_final_pose"):
                row[key] = tuple(row[key])
            rows.append(SigmaResult(**row))
        out.append(Evaluation(tuple(rows)))
    return tuple(out)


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
    rng: RNGLike = None,
    backend: str = "kinematic",
) -> tuple[Evaluation, Evaluation]:
    """Table I (``trajectories`` from `TABLE1_START`) and Table II (``trials`` from
    `TABLE2_START`) figures per sigma, each with its own child stream of ``rng``
    (anything ``np.random.default_rng`` takes: a SeedSequence, an int, a Generator; None,
    numpy's default, fresh entropy), as `evaluate` and `simulate` take it."""
    s1, s2 = as_generator(rng).spawn(2)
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

"""CMA-ES for the ladder's learnt rungs: one recipe, one budget, any parameter vector.

Each learnt class is a map from parameters ``theta (P,)`` to a controller, and a batch
map ``theta (M, P) -> controller of M * E vehicles`` so that a CMA-ES generation runs as
one ``simulate`` on shared episodes (common random numbers: the same start and noise
for every candidate). The rungs (MODEL.md, "The ladder"):

- ```filtered``` (controller F(s~) of eq. (6) on filtered readings): 11 weights, log tau
- ```steer``` (controller V(s~m), K(s~m) (s~l - s~r) / delta): 11 + 11 weights, log tau
- ```steer2``` (controller the same, the speed on a slower filter): + log speed_tau
- ```trend``` (controller steer2, speed and turn on the reading's trend): + the trend gains
  U, Q
- ```recurrent``` (controller the learnt memory, `bvphys.model.recurrent`: 4 GRU units, 2
  odd integrators): its 111 weights, from its designed start (a plain steering vehicle)

Every designed rung starts at the naive line (its least-squares fit) with tau0 (and
speed_tau0); none knows the field's formula. The objective (to maximise) is Table II's
task: from the Table II start, ``duration`` s, success ``S >= 3.3`` at the end plus
``shaping`` times the final stimulus over the peak (a slope where success is flat);
each generation draws fresh episodes from the training seed. The result is CMA-ES's
final *mean*, not its best sample (a sample's score is a noisy draw). Held-out
evaluation is the experiment's (`bvphys.experiments.ladder`), on other draws.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.io.ladder import RUNGS, Recipe
from bvphys.learn.cma import Search
from bvphys.learn.optimizers import Cmaes
from bvphys.model.controllers import RBFBatch, RBFController
from bvphys.model.filters import SensorFilter
from bvphys.model.params import SUCCESS_THRESHOLD
from bvphys.model.protocol import Controller
from bvphys.model.recurrent import RecurrentController
from bvphys.model.seeding import seed_of
from bvphys.model.steer import SteerBatch, SteerController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

FloatArray = NDArray[np.float64]

#: bounds of a learnt log time constant: 0.01 s (no filter at h = 0.05) to 20 s
LOG_TAU = (math.log(0.01), math.log(20.0))
#: bounds of an RBF weight (speed units; dimensionless for K)
WEIGHT = (-50.0, 50.0)
#: the Table II start (MODEL.md)
START = (-2.8, 1.2, 0.0)


@functools.cache
def _base() -> RBFController:
    """The paper's RBF basis with the naive line's fit (one least-squares fit, kept)."""
    return RBFController.fit_line()


def _recurrent(world: World) -> RecurrentController:
    """The recurrent rung's network on ``world``'s body (its designed start)."""
    return RecurrentController.for_world(world)


def theta0(rung: str, world: World, recipe: Recipe) -> FloatArray:
    """The start ``(P,)``: the naive line in the rung's parameters (the recurrent rung:
    its designed start)."""
    if rung not in RUNGS:
        raise BvphysError(f"unknown ladder rung {rung!r}; choose one of {', '.join(RUNGS)}")
    if rung == "recurrent":
        return _recurrent(world).theta
    tau = [math.log(recipe.tau0)]
    if rung == "filtered":
        return np.concatenate([_base().weights_array, tau])
    st = SteerController.naive(world.vehicle)
    out: list[Any] = [st.v_weights, st.k_weights, tau]
    if rung in ("steer2", "trend"):
        out.append([math.log(recipe.speed_tau0)])
    if rung == "trend":
        out.append([0.0, 0.0])
    return np.concatenate(out).astype(np.float64)


def _taus(col: FloatArray) -> FloatArray:
    return np.exp(np.clip(col, *LOG_TAU))


def batch(rung: str, world: World, theta: FloatArray, repeats: int) -> Controller:
    """The controller of ``M * repeats`` vehicles, candidate m on rows ``m * repeats ...``
    of parameters ``theta (M, P)``."""
    if rung == "recurrent":
        return _recurrent(world).stack(theta, repeats)
    t = np.repeat(np.asarray(theta, dtype=np.float64), repeats, axis=0)
    n = _base().n
    if rung == "filtered":
        return RBFBatch.stack(_base(), t[:, :n], _taus(t[:, n]))
    veh = world.vehicle
    speed = _taus(t[:, 2 * n + 1]) if rung in ("steer2", "trend") else None
    trend = np.ascontiguousarray(t[:, 2 * n + 2]) if rung == "trend" else None
    turn = np.ascontiguousarray(t[:, 2 * n + 3]) if rung == "trend" else None
    c, w = RBFController.grid()
    return SteerBatch(
        tuple(c),
        w,
        t[:, :n],
        t[:, n : 2 * n],
        _taus(t[:, 2 * n]),
        speed,
        veh.delta,
        veh.wheelbase,
        trend_gains_=trend,
        trend_turns_=turn,
    )


def controller(
    rung: str, world: World, theta: FloatArray, meta: dict[str, Any]
) -> RBFController | SteerController | RecurrentController:
    """The one controller of parameters ``theta (P,)``."""
    if rung == "recurrent":
        return replace(_recurrent(world).with_theta(theta), meta=meta)
    n = _base().n
    theta = np.asarray(theta, dtype=np.float64)
    tau = float(_taus(theta[n : n + 1] if rung == "filtered" else theta[2 * n : 2 * n + 1])[0])
    if rung == "filtered":
        base = _base()
        filt = SensorFilter(tau)
        v_max = world.vehicle.v_max
        return RBFController(base.centres, base.width, tuple(theta[:n]), meta, filt, v_max=v_max)
    speed = float(_taus(theta[2 * n + 1 : 2 * n + 2])[0]) if rung in ("steer2", "trend") else None
    c, w = RBFController.grid()
    veh = world.vehicle
    return SteerController(
        tuple(c),
        w,
        tuple(theta[:n]),
        tuple(theta[n : 2 * n]),
        SensorFilter(tau),
        speed,
        veh.delta,
        veh.wheelbase,
        meta,
        float(theta[2 * n + 2]) if rung == "trend" else 0.0,
        float(theta[2 * n + 3]) if rung == "trend" else 0.0,
        veh.v_max,
    )


def objective(
    rung: str,
    world: World,
    theta: FloatArray,
    sigma: float,
    recipe: Recipe,
    rng: np.random.Generator | int,
    backend: str = "kinematic",
) -> FloatArray:
    """``(M,)`` the objective of candidates ``theta (M, P)`` on ``recipe.episodes`` shared
    episodes drawn from ``rng`` (module docstring), on ``backend``."""
    e = recipe.episodes
    m = theta.shape[0]
    ctrl = batch(rung, world, theta, e)
    roll = simulate(
        world,
        ctrl,
        np.tile(START, (m * e, 1)),
        recipe.duration,
        recipe.h,
        np.random.default_rng(rng),
        sigma=sigma,
        noise_index=np.tile(np.arange(e), m),
        record=False,
        backend=backend,
    )
    p = roll.final_poses
    s = world.stimulus.value(p[:, 0], p[:, 1])
    score = (s >= SUCCESS_THRESHOLD) + recipe.shaping * s / world.stimulus.peak
    return np.asarray(score.reshape(m, e).mean(axis=1), dtype=np.float64)


def _bounds(rung: str, p: int, world: World) -> FloatArray:
    if rung == "recurrent":
        return _recurrent(world).bounds
    n = _base().n
    out = np.tile(WEIGHT, (p, 1)).astype(np.float64)  # weights and the trend gain
    taus = [n] if rung == "filtered" else [2 * n] if rung == "steer" else [2 * n, 2 * n + 1]
    out[taus] = LOG_TAU
    return out


def train(
    rung: str,
    world: World,
    sigma: float,
    recipe: Recipe,
    seed: int,
    progress: Callable[[int, float], None] | None = None,
    backend: str = "kinematic",
) -> tuple[RBFController | SteerController | RecurrentController, list[float]]:
    """Train ``rung`` at noise ``sigma`` with training seed ``seed`` on ``backend``:
    ``(the controller of CMA-ES's final mean, the mean objective of each generation's
    candidates)``, through the trainer's optimiser protocol
    (`bvphys.learn.optimizers.Cmaes`; its sampler seeded once from ``seed``,
    generation k's episodes from ``SeedSequence([seed, 1, k])``). Same seed, same
    controller, bit for bit."""
    x0 = theta0(rung, world, recipe)
    sampler = seed_of(np.random.SeedSequence([seed, 0]))
    search = Search(
        x0, _bounds(rung, x0.size, world), recipe.step, recipe.population, sampler, False
    )
    opt = Cmaes(search)
    phi = np.asarray(opt.cma.mean, dtype=np.float64).copy()

    def returns(rng: np.random.Generator, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
        score = objective(rung, world, theta, sigma, recipe, rng, backend)
        return score, np.ones(theta.shape[0])

    history: list[float] = []
    for k in range(1, recipe.generations + 1):
        rng = np.random.default_rng(seed_of(np.random.SeedSequence([seed, 1, k])))
        phi, row, _ = opt.step(k, phi, rng, returns)
        history.append(row["return_candidates"])
        if progress is not None:
            progress(k, history[-1])
    meta = {"sigma": sigma, "seed": seed, "meta": {"rung": rung, "budget": recipe.budget}}
    return controller(rung, world, phi, meta), history

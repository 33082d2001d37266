"""The training objective, shared by both optimisers, and the parametrisations of F.

The return R of a weight vector is estimated from E episodes (MODEL.md, Section II-A):
start positions uniform in ``centre + [-w, w]^2`` (or on a ring around the stimulus'
primary centre), headings within ``theta_t +- spread`` of the direction to it; the
reward is eq. (11) (``paper``), or what the tables measure at the reward times: the true
stimulus (``final``), success S >= 3.3 (``success``, Table II), or arrival that lasts
(``stayed``: S >= 3.3 at every step of the last ``stay_window``). Several weight vectors
(SPSA's plus and minus runs, a CMA-ES generation) run as one batch on the *same*
episodes: the same starts and noise draws (common random numbers).

A parametrisation maps the optimiser's parameters ``theta (M, N)`` to RBF weights
``(M, N)``: ``rbf`` is the identity; ``monotone`` is ``w_0 = theta_0``,
``w_i = w_{i-1} - exp(theta_i)``: decreasing weights, so F decreases (up to the ripple of
the Gaussian basis) whatever the optimiser proposes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.analysis.evaluate import arrivals
from bvphys.io.training import TrainParams
from bvphys.model.controllers import LinearController, RBFBatch, RBFController
from bvphys.model.protocol import Controller
from bvphys.model.world import World
from bvphys.sim.episodes import start_poses
from bvphys.sim.rollout import simulate

FloatArray = NDArray[np.float64]
#: Smallest decrement the monotone parametrisation starts from (speed units).
MIN_DECREMENT = 1e-6


#: bounds of a learnt log tau (tau in seconds): 0.01 s (no filter at h = 0.05) to 20 s
LOG_TAU_BOUNDS = (math.log(0.01), math.log(20.0))


def split_theta(
    theta: FloatArray, n: int, parametrisation: str, learn_tau: bool
) -> tuple[FloatArray, FloatArray | None]:
    """The RBF weights ``(..., n)`` and, when tau is learnt, the time constants
    ``(...,)`` (seconds) of parameters ``theta (..., n [+ 1])``: the last entry is
    ``log tau``, clipped to `LOG_TAU_BOUNDS`."""
    w = weights_of(theta[..., :n], parametrisation)
    if not learn_tau:
        return w, None
    return w, np.exp(np.clip(theta[..., n], *LOG_TAU_BOUNDS))


def weights_of(theta: FloatArray, parametrisation: str) -> FloatArray:
    """RBF weights ``(..., N)`` of parameters ``theta (..., N)``."""
    if parametrisation == "rbf":
        return theta
    dec = np.exp(theta[..., 1:])
    return np.concatenate([theta[..., :1], theta[..., :1] - np.cumsum(dec, axis=-1)], axis=-1)


def theta_of(weights: FloatArray, parametrisation: str) -> FloatArray:
    """Parameters ``(N,)`` of decreasing ``weights`` (``rbf``: the weights themselves;
    ``monotone``: decrements below `MIN_DECREMENT` are raised to it)."""
    if parametrisation == "rbf":
        return np.asarray(weights, dtype=np.float64).copy()
    w = np.asarray(weights, dtype=np.float64)
    return np.concatenate([w[:1], np.log(np.maximum(-np.diff(w), MIN_DECREMENT))])


def start_weights(base: RBFController, line: LinearController, parametrisation: str) -> FloatArray:
    """The starting weights ``(N,)``: ``base``'s (the least-squares fit of ``line``), or,
    for ``monotone``, the least-squares fit of the line among decreasing weights
    (non-negative least squares on ``w_0`` and the decrements)."""
    if parametrisation == "rbf":
        return base.weights_array.copy()
    s = np.linspace(0.0, base.centres[-1], 401)
    phi = base.basis(s)  # (S, N)
    tails = np.cumsum(phi[:, ::-1], axis=1)[:, ::-1]  # column j: sum of phi_i, i >= j
    total = tails[:, 0]
    design = np.column_stack([total, -total, -tails[:, 1:]])
    from scipy.optimize import nnls  # lazily, as scipy.optimize is slow to import

    x, _ = nnls(design, line.F(s))
    w0 = x[0] - x[1]
    return np.asarray(np.concatenate([[w0], w0 - np.cumsum(x[2:])]), dtype=np.float64)


def episode_starts(
    rng: np.random.Generator, n: int, params: TrainParams, world: World
) -> FloatArray:
    """``(n, 3)`` start poses of the training episodes: ``params.start_pose`` for all of
    them if it is set (no draws), else random ones (Section II-A) placed around and aimed
    at the stimulus' primary centre: `bvphys.sim.episodes.start_poses` with the
    square, ring and heading spread of ``params``."""
    if params.start_pose:
        return np.tile(np.asarray(params.start_pose, dtype=np.float64), (n, 1))
    return start_poses(
        rng,
        n,
        world,
        half_width=params.start_half_width,
        ring=params.start_ring,
        heading_spread=params.heading_spread,
    )


def episode_sigmas(
    rng: np.random.Generator, n: int, params: TrainParams, sigma: float
) -> FloatArray:
    """``(n,)`` noise intensity of each episode: ``sigma``, or uniform over the preset's range."""
    rng_range = params.sigma_range
    if rng_range is None and params.sigma_spread > 0:
        rng_range = (sigma, sigma + params.sigma_spread)
    if rng_range is None:
        return np.full(n, sigma)
    return rng.uniform(rng_range[0], rng_range[1], size=n)


def episode_returns(
    world: World,
    base: RBFController,
    weights: FloatArray,
    starts: FloatArray,
    sigmas: FloatArray,
    rng: np.random.Generator,
    params: TrainParams,
    h: float,
    taus: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Returns ``(M, E)`` of M weight vectors ``(M, N)`` (with their filter time
    constants ``taus (M,)``, seconds, when tau is learnt) on the same E episodes (shared
    starts and noise), and the fraction ``(M,)`` of episodes that ran to ``t_f``."""
    m, e = weights.shape[0], starts.shape[0]
    rows = None if taus is None else np.repeat(np.asarray(taus, dtype=np.float64), e)
    ctrl = RBFBatch.stack(base, np.repeat(weights, e, axis=0), rows)
    return controller_returns(world, ctrl, m, starts, sigmas, rng, params, h)


def controller_returns(
    world: World,
    ctrl: Controller,
    m: int,
    starts: FloatArray,
    sigmas: FloatArray,
    rng: np.random.Generator,
    params: TrainParams,
    h: float,
) -> tuple[FloatArray, FloatArray]:
    """Returns ``(M, E)`` of ``ctrl``, M candidates of E vehicles each (candidate m on rows
    ``m E .. (m + 1) E``), on the same E episodes ``starts (E, 3)`` with noise
    intensities ``sigmas (E,)``, and the fraction ``(M,)`` of episodes run to ``t_f``."""
    e = starts.shape[0]
    kw: dict[str, Any] = dict(
        backend=params.backend,
        sigma=np.tile(sigmas, m),
        terminate=params.terminate,
        noise_index=np.tile(np.arange(e), m),
        reward_moving_only=params.reward_moving_only,
    )
    if params.reward == "paper":
        roll = simulate(
            world, ctrl, np.tile(starts, (m, 1)), params.t_f, h, rng, record=False, **kw
        )
        returns = roll.returns.reshape(m, e)
        lost = roll.lost
    else:
        # the true stimulus (success, arrival) at each reward time, of one run; for
        # arrival, the stay_window before each time as evaluate has it
        times = params.times
        window = params.stay_window if params.reward == "stayed" else 0.0
        got = arrivals(world, ctrl, np.tile(starts, (m, 1)), times, h, rng, window=window, **kw)
        value = got.stimulus(world)  # (J, M E)
        if params.reward == "success":
            value = (value >= params.success_threshold).astype(np.float64)
        elif params.reward == "stayed":
            ok = got.success(world, params.success_threshold)
            value = (ok & got.stayed(params.success_threshold)).astype(np.float64)
        total = np.zeros(m * e)
        for i in range(len(times)):  # in time order, as the weights are
            total += params.time_weights[i] * value[i] if params.reward_weights else value[i]
        if not params.reward_weights:
            total /= len(times)
        returns = total.reshape(m, e)
        lost = got.lost[-1]
    completed = (~lost).reshape(m, e).mean(axis=1)
    return returns, completed

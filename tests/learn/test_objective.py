"""The training objective's parts one by one (`bvphys.learn.objective`): the
parametrisations of F, the learnt time constant's bounds, the episodes' starts and noise
intensities, and each reward against the simulation it is read from.

Expected values are worked out by hand from the definitions in the module's docstring
(the monotone map ``w_0 = theta_0``, ``w_i = w_{i-1} - exp(theta_i)``), or read off
`bvphys.sim.rollout.simulate` run separately with the same seed (the rewards); the
mutation run of 2026-12-25 found 55 of this module's first 82 mutants alive with no such
test in its tier.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from bvphys.io.training import TrainParams
from bvphys.learn.objective import (
    LOG_TAU_BOUNDS,
    MIN_DECREMENT,
    controller_returns,
    episode_sigmas,
    episode_starts,
    split_theta,
    start_weights,
    theta_of,
    weights_of,
)
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.world import World
from bvphys.sim.episodes import start_poses
from bvphys.sim.rollout import simulate


def test_the_rbf_parametrisation_is_the_identity() -> None:
    theta = np.array([[3.0, 2.5, -1.0], [0.5, 0.25, 0.125]])
    assert weights_of(theta, "rbf") is theta
    back = theta_of(theta[0], "rbf")
    assert back.dtype == np.float64 and np.array_equal(back, theta[0])
    assert back is not theta[0]  # a copy: the optimiser's state is never aliased


def test_the_monotone_parametrisation_by_hand() -> None:
    # w0 = 2, decrements 0.5 and 0.25 -> 2, 1.5, 1.25; a second row, 4 with 1 and 2
    theta = np.array([[2.0, math.log(0.5), math.log(0.25)], [4.0, 0.0, math.log(2.0)]])
    w = weights_of(theta, "monotone")
    np.testing.assert_allclose(w, [[2.0, 1.5, 1.25], [4.0, 3.0, 1.0]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(theta_of(w[0], "monotone"), theta[0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(theta_of(w[1], "monotone"), theta[1], rtol=0, atol=1e-15)


def test_the_maps_take_any_leading_shape_and_return_float64() -> None:
    """``(N,)``, ``(M, N)`` and ``(K, M, N)`` parameters map along the last axis; integer
    and float32 weights come back as float64 parameters (the float64 contract)."""
    one = np.array([2.0, math.log(0.5), math.log(0.25)])
    np.testing.assert_allclose(weights_of(one, "monotone"), [2.0, 1.5, 1.25], atol=1e-15)
    cube = np.broadcast_to(one, (2, 3, 3))
    np.testing.assert_allclose(weights_of(cube, "monotone"), np.full((2, 3, 3), [2, 1.5, 1.25]))
    for parametrisation in ("rbf", "monotone"):
        for weights in (np.array([3, 2, 1]), np.array([3.0, 2.0, 1.0], dtype=np.float32)):
            got = theta_of(weights, parametrisation)
            assert got.dtype == np.float64, (parametrisation, weights.dtype)
    np.testing.assert_array_equal(
        theta_of(np.array([3.0, 2.5, 1.0], dtype=np.float32), "monotone"),
        [3.0, math.log(0.5), math.log(1.5)],
    )


def test_monotone_theta_raises_flat_and_rising_steps_to_the_smallest_decrement() -> None:
    got = theta_of(np.array([1.0, 1.0, 0.5, 0.75]), "monotone")
    want = [1.0, math.log(MIN_DECREMENT), math.log(0.5), math.log(MIN_DECREMENT)]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


def test_split_theta_without_and_with_a_learnt_tau() -> None:
    theta = np.array([[2.0, math.log(0.5), 0.0], [1.0, math.log(0.25), 0.0]])
    w, tau = split_theta(theta[:, :2], 2, "monotone", learn_tau=False)
    assert tau is None
    np.testing.assert_allclose(w, [[2.0, 1.5], [1.0, 0.75]], rtol=0, atol=1e-15)
    # the last entry is log tau: inside the bounds as given, outside clipped to them
    inside = np.array([2.0, 1.0, math.log(3.0)])
    w1, tau1 = split_theta(inside, 2, "rbf", learn_tau=True)
    np.testing.assert_array_equal(w1, [2.0, 1.0])
    assert tau1 is not None and tau1 == pytest.approx(3.0, rel=1e-15)
    both = np.array([[0.0, 0.0, math.log(100.0)], [0.0, 0.0, math.log(0.001)]])
    _, tau2 = split_theta(both, 2, "rbf", learn_tau=True)
    np.testing.assert_allclose(tau2, [20.0, 0.01], rtol=1e-15)
    assert math.exp(LOG_TAU_BOUNDS[0]) == pytest.approx(0.01)
    assert math.exp(LOG_TAU_BOUNDS[1]) == pytest.approx(20.0)


def test_start_weights_rbf_is_the_fit_and_monotone_is_decreasing_and_close() -> None:
    base = RBFController.fit_line()
    line = LinearController()
    rbf = start_weights(base, line, "rbf")
    assert np.array_equal(rbf, base.weights_array) and rbf is not base.weights_array
    mono = start_weights(base, line, "monotone")
    assert mono.shape == (base.n,) and mono.dtype == np.float64
    assert np.all(np.diff(mono) <= 0)  # decreasing (non-increasing) weights
    s = np.linspace(0.0, base.centres[-1], 401)
    fit = base.basis(s) @ mono
    free = base.basis(s) @ base.weights_array  # the unconstrained least squares
    err_mono = np.sqrt(np.mean((fit - line.F(s)) ** 2))
    err_free = np.sqrt(np.mean((free - line.F(s)) ** 2))
    # constrained, it cannot beat the free fit; it is the least-squares fit on the same
    # grid among decreasing weights, so no feasible point (the free fit made decreasing)
    # fits better
    assert err_free <= err_mono + 1e-12
    clipped = np.minimum.accumulate(base.weights_array)
    err_clipped = np.sqrt(np.mean((base.basis(s) @ clipped - line.F(s)) ** 2))
    assert err_mono <= err_clipped + 1e-12
    # the optimum itself: no feasible step (w_0 up or down, a decrement up, a positive
    # one down) lowers the squared error on that grid, 401 points on [0, last centre]
    loss = lambda w: float(np.sum((base.basis(s) @ w - line.F(s)) ** 2))  # noqa: E731
    dec = -np.diff(mono)
    eps = 1e-6
    for k in range(base.n):
        for sign in (1.0, -1.0):
            step = np.zeros(base.n)
            if k == 0:
                step[:] = sign * eps  # w_0 moves every weight
            elif sign > 0 or dec[k - 1] > eps:
                step[k:] = -sign * eps  # decrement k - 1 up (or down)
            else:
                continue
            assert loss(mono + step) >= loss(mono) - 1e-9, (k, sign)


def test_episode_sigmas_fixed_spread_and_range() -> None:
    rng = np.random.default_rng(4)
    fixed = episode_sigmas(rng, 5, TrainParams(), 0.07)
    np.testing.assert_array_equal(fixed, np.full(5, 0.07))
    # no draws were taken for a fixed sigma
    assert rng.uniform() == np.random.default_rng(4).uniform()
    spread = episode_sigmas(np.random.default_rng(5), 6, TrainParams(sigma_spread=0.04), 0.06)
    np.testing.assert_array_equal(spread, np.random.default_rng(5).uniform(0.06, 0.10, size=6))
    ranged = TrainParams(sigma_low=0.02, sigma_high=0.09, sigma_spread=0.5)  # range wins
    got = episode_sigmas(np.random.default_rng(6), 7, ranged, 0.06)
    np.testing.assert_array_equal(got, np.random.default_rng(6).uniform(0.02, 0.09, size=7))


def test_episode_starts_fixed_and_drawn_as_start_poses_draws_them() -> None:
    whole = episode_starts(np.random.default_rng(7), 2, TrainParams(start_pose=(-3, 1, 0)), World())
    assert whole.dtype == np.float64  # integers in the settings: float64 poses
    rng = np.random.default_rng(7)
    fixed = episode_starts(rng, 3, TrainParams(start_pose=(-2.8, 1.2, 0.5)), World())
    np.testing.assert_array_equal(fixed, np.tile([-2.8, 1.2, 0.5], (3, 1)))
    assert rng.uniform() == np.random.default_rng(7).uniform()  # no draws taken
    p = TrainParams(start_half_width=1.5, start_r_min=1.0, start_r_max=2.5, heading_spread=0.3)
    got = episode_starts(np.random.default_rng(8), 9, p, World())
    want = start_poses(
        np.random.default_rng(8), 9, World(), half_width=1.5, ring=(1.0, 2.5), heading_spread=0.3
    )
    np.testing.assert_array_equal(got, want)
    square = TrainParams(start_half_width=1.5, heading_spread=0.3)
    got = episode_starts(np.random.default_rng(8), 9, square, World())
    want = start_poses(np.random.default_rng(8), 9, World(), half_width=1.5, heading_spread=0.3)
    np.testing.assert_array_equal(got, want)


#: five episodes (a lost fraction k / 5 is never 1 - k / 5); the last starts aimed away
STARTS = np.array(
    [[-2.8, 0.0, 0.0], [-2.8, 1.2, 0.0], [-1.0, -2.0, 1.0], [2.5, 2.5, -2.4], [2.0, 0.0, 0.0]]
)
SIGMAS = np.array([0.0, 0.05, 0.1, 0.08, 0.1])
E = len(STARTS)


def final_stimulus(duration: float, seed: int, terminate: bool, lost: bool = False) -> np.ndarray:
    """The true stimulus ``(E,)`` of the naive line's vehicles at ``duration`` (or, with
    ``lost``, whether each was lost), by `simulate` itself (the draws of a run of that
    length from ``seed``)."""
    world = World()
    r = simulate(
        world,
        LinearController(),
        STARTS,
        duration,
        0.05,
        np.random.default_rng(seed),
        sigma=SIGMAS,
        terminate=terminate,
        noise_index=np.arange(E),
        record=False,
    )
    if lost:
        return np.asarray(r.lost)
    f = r.final_poses
    return world.stimulus.value(f[:, 0], f[:, 1])


def recorded_stimulus() -> np.ndarray:
    """The true stimulus ``(T + 1, E)`` along the recorded path of the run `returns_of`
    makes (the naive line, 4 s at h = 0.05, seed 3)."""
    world = World()
    r = simulate(
        world, LinearController(), STARTS, 4.0, 0.05, np.random.default_rng(3),
        sigma=SIGMAS, noise_index=np.arange(E),
    )  # fmt: skip
    return world.stimulus.value(r.poses[..., 0], r.poses[..., 1])


def stayed_by_hand(path: np.ndarray, window: float, threshold: float) -> np.ndarray:
    """1 where ``path`` is >= ``threshold`` at every step of the last ``window`` seconds
    (both ends: round(window / h) + 1 steps at h = 0.05), else 0."""
    return np.all(path[-round(window / 0.05) - 1 :] >= threshold, axis=0).astype(float)


def returns_of(**settings: object) -> tuple[np.ndarray, np.ndarray]:
    settings = {"terminate": False, **settings}
    params = TrainParams(t_f=4.0, **settings)  # type: ignore[arg-type]
    return controller_returns(
        World(), LinearController(), 1, STARTS, SIGMAS, np.random.default_rng(3), params, 0.05
    )


def test_the_final_and_success_rewards_are_the_stimulus_simulate_ends_at() -> None:
    s = final_stimulus(4.0, 3, terminate=False)
    got, completed = returns_of(reward="final")
    assert got.shape == (1, E) and completed.shape == (1,)
    np.testing.assert_allclose(got[0], s, rtol=0, atol=1e-12)
    # lost is flagged without terminate too (those vehicles run on): the fraction not lost
    assert completed[0] == 1.0 - final_stimulus(4.0, 3, False, lost=True).mean()
    won, _ = returns_of(reward="success", success_threshold=3.3)
    np.testing.assert_array_equal(won[0], (s >= 3.3).astype(float))
    assert 0 < won[0].sum() < E  # the threshold splits these vehicles


def test_weighted_reward_times_are_the_normalised_sum_in_time_order() -> None:
    # weights given for (4, 2): normalised 3/4 at t = 4 and 1/4 at t = 2, read off one run
    got, _ = returns_of(reward="final", reward_times=(4.0, 2.0), reward_weights=(3.0, 1.0))
    at2, at4 = final_stimulus(2.0, 3, False), final_stimulus(4.0, 3, False)
    np.testing.assert_allclose(got[0], 0.25 * at2 + 0.75 * at4, rtol=0, atol=1e-12)
    plain, _ = returns_of(reward="final", reward_times=(4.0, 2.0))
    np.testing.assert_allclose(plain[0], 0.5 * (at2 + at4), rtol=0, atol=1e-12)


def paper_rollout(m: int, terminate: bool, moving_only: bool) -> Any:
    return simulate(
        World(),
        LinearController(),
        np.tile(STARTS, (m, 1)),
        4.0,
        0.05,
        np.random.default_rng(3),
        sigma=np.tile(SIGMAS, m),
        terminate=terminate,
        noise_index=np.tile(np.arange(E), m),
        reward_moving_only=moving_only,
        record=False,
    )


def test_the_paper_reward_and_the_completed_fraction_are_the_rollouts() -> None:
    params = TrainParams(t_f=4.0)  # terminate: vehicles that leave the stimulus stop
    got, completed = controller_returns(
        World(), LinearController(), 2, STARTS, SIGMAS, np.random.default_rng(3), params, 0.05
    )
    r = paper_rollout(2, terminate=True, moving_only=True)
    np.testing.assert_array_equal(got, r.returns.reshape(2, E))
    frac = (~r.lost).reshape(2, E).mean(axis=1)
    np.testing.assert_array_equal(completed, frac)
    assert 0 < frac[0] < 1  # some are lost, so the fraction is not its complement
    assert np.array_equal(got[0], got[1])  # the two candidates share their episodes
    # the settings reach the run: each pair of terminate and reward_moving_only returns
    # what simulate returns with it, and these episodes tell the pairs apart
    runs = {}
    for terminate in (True, False):
        for moving_only in (True, False):
            mine, _ = controller_returns(
                World(),
                LinearController(),
                2,
                STARTS,
                SIGMAS,
                np.random.default_rng(3),
                TrainParams(t_f=4.0, terminate=terminate, reward_moving_only=moving_only),
                0.05,
            )
            other = paper_rollout(2, terminate, moving_only).returns.reshape(2, E)
            np.testing.assert_array_equal(mine, other)
            runs[terminate, moving_only] = mine
    assert not np.array_equal(runs[True, True], runs[True, False])  # moving_only matters
    # eq. (11) rewards nobody after the loss, so terminate moves the paper reward not at
    # all; it stops a lost vehicle where it was lost, which the final stimulus sees
    stopped, _ = returns_of(reward="final", terminate=True)
    np.testing.assert_allclose(stopped[0], final_stimulus(4.0, 3, True), rtol=0, atol=1e-12)
    assert not np.array_equal(stopped, returns_of(reward="final")[0])


def test_the_stayed_reward_is_success_held_over_the_window_before_each_time() -> None:
    """``stayed``: 1 where the true S is >= the threshold at every step of the last
    ``stay_window`` seconds before the reward time (read off the recorded path), else 0."""
    window = 1.0
    want = stayed_by_hand(recorded_stimulus(), window, 3.3)
    got, _ = returns_of(reward="stayed", stay_window=window)
    np.testing.assert_array_equal(got[0], want)
    plain, _ = returns_of(reward="success")
    assert not np.array_equal(plain[0], want)  # some arrive without staying


def test_a_learnt_tau_filters_each_candidates_rows() -> None:
    """`episode_returns` with ``taus (M,)``: candidate m's E episodes run with the filter
    time constant ``taus[m]``, as that candidate alone with its filter would."""
    from bvphys.learn.objective import episode_returns
    from bvphys.model.controllers import RBFBatch

    base = RBFController.fit_line()
    weights = np.tile(base.weights_array, (2, 1))
    params = TrainParams(t_f=4.0)
    got, _ = episode_returns(
        World(),
        base,
        weights,
        STARTS,
        SIGMAS,
        np.random.default_rng(3),
        params,
        0.05,
        taus=np.array([0.1, 2.0]),
    )
    assert not np.array_equal(got[0], got[1])  # the time constants matter here
    for m, tau in enumerate((0.1, 2.0)):
        alone = RBFBatch.stack(base, weights[:1].repeat(E, axis=0), np.full(E, tau))
        want, _ = controller_returns(
            World(), alone, 1, STARTS, SIGMAS, np.random.default_rng(3), params, 0.05
        )
        np.testing.assert_array_equal(got[m], want[0])


def test_the_monotone_start_of_a_negative_line_splits_w0_by_its_sign() -> None:
    """A line below zero (F = -1 - s, its w_0 < 0): the non-negative least squares needs
    w_0's negative part, and the start is still the decreasing optimum."""
    base = RBFController.fit_line()
    line = LinearController(a=1.0, s0=-1.0)
    mono = start_weights(base, line, "monotone")
    assert mono[0] < 0 and np.all(np.diff(mono) <= 0)
    s = np.linspace(0.0, base.centres[-1], 401)
    err = np.sqrt(np.mean((base.basis(s) @ mono - line.F(s)) ** 2))
    assert err < 0.1, err  # as well as the line 4 - s is fitted (0.057), shifted down


def test_the_rewards_take_the_settings_threshold_and_window() -> None:
    """A threshold and a window other than the defaults (3.3, 2 s) reach the rewards:
    success at 3.6 drops the vehicle that ends at 3.59; staying 0.5 s, not 2 s, keeps
    the two that dipped a second before the end; at 3.8 over 1 s two vehicles stay, over
    2 s none (each against the recorded path, as above)."""
    s = final_stimulus(4.0, 3, terminate=False)
    won, _ = returns_of(reward="success", success_threshold=3.6)
    np.testing.assert_array_equal(won[0], (s >= 3.6).astype(float))
    assert not np.array_equal(won[0], (s >= 3.3).astype(float))
    path = recorded_stimulus()
    for window, threshold in ((0.5, 3.3), (1.0, 3.8)):
        want = stayed_by_hand(path, window, threshold)
        default = stayed_by_hand(path, 2.0, threshold)
        assert not np.array_equal(want, default)  # the window matters here
        got, _ = returns_of(reward="stayed", stay_window=window, success_threshold=threshold)
        np.testing.assert_array_equal(got[0], want)

"""The Bayesian seeker (issue 24, the reference for the information limit).

Its posterior is checked against what is known without it: the true source (no noise),
the Fisher information of the readings along a fixed path (the spread), and a planted
wrong belief (g0), and its success against a shifted source and an off-centre prior.
Each stochastic check states its seed and why its allowance holds.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from bvphys.analysis.evaluate import TABLE2_START, evaluate
from bvphys.errors import BvphysError
from bvphys.io.controllers import build_controller, controller_from_json
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.seeker import BayesSeeker, SeekerState
from bvphys.model.sensors import sensor_positions
from bvphys.model.stimulus import Source, Stimulus
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from tests.starts import start_at

BODY = VehicleParams(v_max=4.0)
H = 0.05


def _world(centre: tuple[float, float] = (0.0, 0.0)) -> World:
    return World(stimulus=Stimulus((Source(centre=centre),)), vehicle=BODY)


def test_without_noise_the_posterior_mean_converges_to_the_source() -> None:
    """sigma = 0: every reading is exact, so the posterior concentrates on the cells
    whose field fits best, next to the source (0.8, -0.6), which lies between cells
    (spacing 0.25 on the 49-cell grid): the mean is within half a cell's diagonal,
    0.18, of it. The planted twin: a seeker that is told another start pose (its dead
    reckoning off by 0.5) is not."""
    world = _world((0.8, -0.6))
    seeker = BayesSeeker.for_world(world, grid=49)
    start = np.tile(TABLE2_START, (4, 1))
    roll = simulate(world, seeker, start, 4.0, H, 0, sigma=0.0)
    mx, my, spread = seeker.estimate(roll.state.ctrl_state)
    assert np.all(np.hypot(mx - 0.8, my + 0.6) <= 0.25 * math.sqrt(2) / 2)
    assert np.all(spread < 0.25)
    mem = seeker.init_start(start_at(start + [0.5, 0, 0], world=world))
    wrong = simulate(world, seeker, None, 4.0, H, 0, sigma=0.0, state=_state(start, mem))
    wx, wy, _ = seeker.estimate(wrong.state.ctrl_state)
    assert np.all(np.hypot(wx - 0.8, wy + 0.6) > 0.25)


def _state(poses: np.ndarray, ctrl_state: SeekerState):  # type: ignore[no-untyped-def]
    from bvphys.sim.state import SimState

    return SimState.start(poses, ctrl_state)


def _fisher_variance(seeker: BayesSeeker, path: np.ndarray, sigma: float, c: np.ndarray) -> float:
    """``trace(I^-1) / 2`` (length^2): the mean variance of the source's coordinates that
    the Fisher information ``I = sum_k sum_i grad_c S_i grad_c S_i^T / var`` of the
    readings along ``path (K, 3)`` allows (constant noise, var = sigma^2 / h)."""
    xl, yl, xr, yr = sensor_positions(path[:, 0], path[:, 1], path[:, 2], seeker.delta)
    info = np.zeros((2, 2))
    for px, py in ((xl, yl), (xr, yr)):
        dx, dy = px - c[0], py - c[1]
        q = dx * dx + dy * dy
        # d S / d c = 2 g0 eta (x - c) / (1 + eta q)^2 (A = I)
        g = 2 * seeker.g0 * seeker.eta / (1 + seeker.eta * q) ** 2
        grad = np.stack([g * dx, g * dy], axis=1)
        info += grad.T @ grad / (sigma**2 / H)
    return float(np.trace(np.linalg.inv(info)) / 2)


def _posterior_on_path(
    seeker: BayesSeeker, path: np.ndarray, sigma: float, belief: float, seed: int, b: int
) -> np.ndarray:
    """The seeker's state after readings along ``path`` from B noise draws, the seeker
    believing the noise ``belief``."""
    rng = np.random.default_rng(seed)
    world = World()
    state = seeker.init_start(start_at(np.zeros((b, 3)), belief))
    for pose in path:
        state.pose[:] = pose
        xl, yl, xr, yr = sensor_positions(*pose, seeker.delta)
        true = np.array([world.stimulus.value(xl, yl), world.stimulus.value(xr, yr)])
        readings = true + sigma * rng.standard_normal((b, 2)) / math.sqrt(H)
        state.log_posterior[:] += seeker.log_likelihood(state, readings, H)
        state.log_posterior[:] -= state.log_posterior.max(axis=1, keepdims=True)
    return state


@pytest.mark.parametrize("planted", [False, True])
def test_the_posterior_spread_is_what_the_fisher_information_allows(planted: bool) -> None:
    """Readings along a fixed arc (radius 2 about (-0.5, 0.3), 4 s; a straight path
    would leave the source's mirror image through it as likely) at sigma = 0.1: the
    posterior's variance, mean over 16 draws (seed 5), against ``trace(I^-1) / 2`` from
    the Fisher information. The fine grid (spacing 0.01 on a box of +-0.6 around the
    source, the posterior sd about 0.07) puts the discretisation error (spacing^2 / 12
    over the variance) near 0.2%; the draw-to-draw spread of the ratio is about 0.074,
    so its mean over 16 has an SE near 0.018; the field's curvature over a posterior sd
    moves a Laplace posterior by a few per cent. Allowance 0.1: 3 SE (0.055) plus 4%.
    The planted twin: a seeker that believes the noise at twice its value has 4 times
    the variance and fails."""
    seeker = BayesSeeker(box=(-0.6, 0.6, -0.6, 0.6), grid=121)
    k = int(4.0 / H)
    a = np.linspace(0.7 * np.pi, 1.4 * np.pi, k)
    path = np.column_stack([-0.5 + 2 * np.cos(a), 0.3 + 2 * np.sin(a), a + np.pi / 2])
    sigma = 0.1
    memory = _posterior_on_path(seeker, path, sigma, 2 * sigma if planted else sigma, 5, 16)
    _, _, spread = seeker.estimate(memory)
    ratio = float(np.mean(spread**2)) / _fisher_variance(seeker, path, sigma, np.zeros(2))
    if planted:
        assert abs(ratio - 1) > 0.1
    else:
        assert abs(ratio - 1) <= 0.1, ratio


def test_a_wrong_g0_biases_the_seeker_and_lowers_its_success() -> None:
    """The planted twin of the belief: a seeker that believes g0 = 3 (the field's is 4)
    places the source where a dimmer field reads as bright as the one it sees, nearer
    its sensors than it is, and settles off it; it succeeds less, on the same draws
    (seed 2, 200 trajectories, sigma 0.1): success drops by more than 0.1 (measured
    0.19; the paired difference's standard error is at most sqrt(0.25 / 200) = 0.035,
    so 0.1 is 2.8 SE below the drop), and the mean final stimulus drops too."""
    world = _world()
    right = BayesSeeker.for_world(world, grid=49)
    wrong = BayesSeeker.for_world(world, grid=49, g0=3.0)
    kw = dict(start=TABLE2_START, trajectories=200, duration=8.0, h=H)
    r = evaluate(world, right, [0.1], rng=np.random.default_rng(2), **kw)[0]  # type: ignore[arg-type]
    w = evaluate(world, wrong, [0.1], rng=np.random.default_rng(2), **kw)[0]  # type: ignore[arg-type]
    assert r["success_rate"] - w["success_rate"] > 0.1
    assert w["mean_final_stimulus"] < r["mean_final_stimulus"] - 0.1


@pytest.mark.parametrize(
    ("centre", "box"),
    [((0.0, 0.0), None), ((0.8, -0.6), None), ((2.0, -1.5), None), ((0.0, 0.0), (-2, 10, -9, 3))],
)
def test_a_shifted_source_is_found_as_well_as_a_centred_one(
    centre: tuple[float, float], box: tuple[float, float, float, float] | None
) -> None:
    """Table II start, sigma = 0.1, 8 s, 200 trajectories (seed 4), a 49-cell grid: at
    least 95% success, the source centred, shifted (MODEL.md's independent model:
    99.0% of 200 at (0.8, -0.6)) or under an off-centre prior (whose mean, (4, -3), is
    not the source). If the true rate is 0.99, 190 or fewer of 200 has probability
    below 1e-4 (binomial, mean 198, sd 1.4). A seeker whose prior excludes the source
    (the planted twin) cannot find it."""
    world = _world(centre)
    over = {} if box is None else {"box": box}
    seeker = BayesSeeker.for_world(world, grid=49, **over)
    row = evaluate(
        world,
        seeker,
        [0.1],
        start=TABLE2_START,
        trajectories=200,
        duration=8.0,
        h=H,
        rng=np.random.default_rng(4),
    )[0]
    assert row["success_rate"] >= 0.95
    if box is not None:
        blind = BayesSeeker.for_world(world, grid=49, box=(2.0, 10.0, -9.0, 3.0))
        out = evaluate(
            world,
            blind,
            [0.1],
            start=TABLE2_START,
            trajectories=50,
            duration=8.0,
            h=H,
            rng=np.random.default_rng(4),
        )[0]
        assert out["success_rate"] < 0.5


def test_dead_reckoning_is_exact_on_the_kinematic_backend() -> None:
    """The pose estimate in the state is the true pose (same unicycle step, same
    clipping), to rounding."""
    world = _world()
    seeker = BayesSeeker.for_world(world, grid=21)
    roll = simulate(world, seeker, np.tile(TABLE2_START, (8, 1)), 3.0, H, 1, sigma=0.1)
    assert np.allclose(roll.state.ctrl_state.pose, roll.final_poses, atol=1e-12)


def test_affine_noise_uses_the_hypothesis_own_variance() -> None:
    """With sigma(s) = sigma (1 + s) the variance of a reading depends on what each
    hypothesis predicts: the log likelihood carries its log, so a hypothesis whose
    prediction equals the reading is not the best one when its variance is larger:
    checked against the Gaussian log density written out."""
    seeker = BayesSeeker(noise=NoiseParams(form="affine", offset=1.0, slope=1.0), grid=5)
    memory = seeker.init_start(start_at(np.array([[-1.0, 0.5, 0.3]]), 0.1))
    readings = np.array([[1.5, 1.2]])
    got = seeker.log_likelihood(memory, readings, H)
    xl, yl, xr, yr = sensor_positions(-1.0, 0.5, 0.3, seeker.delta)
    want = np.zeros(seeker.size)
    gx, gy = seeker.cells()
    for (px, py), s in (((xl, yl), 1.5), ((xr, yr), 1.2)):
        pred = 4.0 / (1 + 0.25 * ((px - gx) ** 2 + (py - gy) ** 2))
        var = (0.1 * (1 + pred)) ** 2 / H + seeker.model_sd**2
        want += -0.5 * (s - pred) ** 2 / var - 0.5 * np.log(var)
    assert np.allclose(got[0], want, rtol=1e-13, atol=1e-12)


def test_the_policy_turns_towards_the_mean_and_stops_on_it() -> None:
    """Mean on the left: the right wheel is faster; mean straight ahead and near, with
    a tight posterior: speed = speed_gain * distance on both wheels; mean behind: no
    forward speed (turning on the spot, one wheel at 0)."""
    s = BayesSeeker()
    pose = np.array([[0.0, 0.0, 0.0]] * 3)
    mx, my = np.array([0.0, 0.2, -1.0]), np.array([1.0, 0.0, 0.0])
    w = s.policy(pose, mx, my, np.array([1.0, 0.1, 0.1]))
    assert w[0, 1] > w[0, 0]
    assert np.allclose(w[1], [0.4, 0.4])
    assert w[2].min() == 0.0 and np.all(w[2] <= s.v_max)


def test_bad_settings_are_refused_and_files_round_trip() -> None:
    for bad in (
        {"grid": 1},
        {"box": (1.0, 0.0, 0.0, 1.0)},
        {"v_max": 0.0},
        {"A": ((1, 2), (0, 1))},
    ):
        with pytest.raises(BvphysError):
            BayesSeeker(**bad)  # type: ignore[arg-type]
    seeker = BayesSeeker.for_world(_world(), grid=31, g0=3.5)
    back = controller_from_json(json.loads(json.dumps(seeker.to_json())), world=_world())
    assert back == seeker
    with pytest.raises(BvphysError, match="unknown key"):
        controller_from_json({"type": "bayes", "sigma_belief": 1})
    with pytest.raises(BvphysError, match="no wiring"):
        build_controller("bayes", wiring="contralateral")
    with pytest.raises(BvphysError, match="start pose"):
        seeker.init(np.zeros((1, 2)), H)
    with pytest.raises(BvphysError, match="sde backend"):
        simulate(_world(), seeker, np.zeros((1, 3)), 1.0, H, 0, backend="sde")

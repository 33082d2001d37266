"""The learnt-memory vehicle (`bvphys.model.recurrent`, issue 36): mirror-symmetric by
construction, a controller like any other (files, the registry, both bodies, the
trainer), and a designed start that reaches the source without noise.

Deterministic except where a seed is named; the symmetry is checked bit for bit on
single steps and to rounding over closed loops."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.io.controllers import controller_from_json
from bvphys.model.params import VehicleParams
from bvphys.model.recurrent import RecurrentController, RecurrentState, theta_size
from bvphys.model.world import World
from bvphys.sim import loop
from bvphys.sim.rollout import simulate

H = 0.05
WORLD = World(vehicle=VehicleParams(v_max=4.0))


def _random(
    seed: int, hidden: int = 4, odd: int = 2, scale: float = 1.5, feedback: bool = False
) -> RecurrentController:
    theta = np.random.default_rng(seed).normal(0.0, scale, theta_size(hidden, odd, feedback))
    return RecurrentController(hidden, odd, tuple(theta), feedback=feedback)


@pytest.mark.parametrize("feedback", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_swapping_the_sensors_swaps_the_wheels_bit_for_bit(seed: int, feedback: bool) -> None:
    """Over 60 steps of random readings and random weights (seeded), with and without
    its own wheels as inputs, the run on the swapped readings commands the swapped
    wheels exactly, and its even memory is the same and its odd memory negated (its
    last wheels swapped), every step."""
    ctrl = _random(seed, feedback=feedback)
    s = np.random.default_rng(100 + seed).uniform(0.0, 4.5, (60, 5, 2))
    a, b = ctrl.init(s[0], H), ctrl.init(s[0, :, ::-1], H)
    for t in range(60):
        wa, a = ctrl.act(a, s[t], H)
        wb, b = ctrl.act(b, s[t, :, ::-1].copy(), H)
        np.testing.assert_array_equal(wb, wa[:, ::-1])
        np.testing.assert_array_equal(b.e, a.e)
        np.testing.assert_array_equal(b.q, -a.q)
        if feedback:
            np.testing.assert_array_equal(b.c, a.c[:, ::-1])


@pytest.mark.parametrize("feedback", [False, True])
def test_a_planted_handedness_is_caught(feedback: bool) -> None:
    """Planted twin: a turn of its own (a bias on the right wheel) breaks the check."""

    class Handed(RecurrentController):
        def act(self, state, readings, h):  # type: ignore[no-untyped-def]
            w, st = super().act(state, readings, h)
            return w + [[0.0, 0.01]], st

    ctrl = _random(0, feedback=feedback)
    hd = Handed(**{f.name: getattr(ctrl, f.name) for f in dataclasses.fields(ctrl)})
    s = np.random.default_rng(5).uniform(0.0, 4.5, (1, 3, 2))
    wa, _ = hd.act(hd.init(s[0], H), s[0], H)
    wb, _ = hd.act(hd.init(s[0], H), s[0, :, ::-1].copy(), H)
    assert not np.array_equal(wb, wa[:, ::-1])


@pytest.mark.parametrize("feedback", [False, True])
def test_the_mirrored_closed_loop_is_the_mirrored_run(feedback: bool) -> None:
    """The mirror image of a run (y -> -y, theta -> -theta, the sensors' noise swapped)
    is the mirrored run, to rounding, over 80 steps of the numpy loop."""
    from bvphys.sim.backends import RunSpec, make_backend

    ctrl = _random(3, scale=1.0, feedback=feedback)
    pose = np.array([[-2.8, 1.2, 0.3], [-1.0, 2.0, -0.4]])
    eps = np.random.default_rng(0).standard_normal((80, 2, 2))

    def run(p, e):  # type: ignore[no-untyped-def]
        be = make_backend("kinematic", RunSpec(WORLD, ctrl, np.full(2, 0.1), H, engine="numpy"))
        state = be.init(p, np.random.default_rng(1))
        poses, memory = state.poses, state.ctrl_state
        move = loop.closed_move(be.body, ctrl, WORLD, H)
        for e_t in e:
            poses, _, _, memory = move(poses, e_t, memory, None)
        return poses

    a = run(pose, eps)
    b = run(pose * [1, -1, -1], eps[..., ::-1].copy())
    assert np.allclose(b, a * [1, -1, -1], atol=1e-12)


def test_the_designed_start_reaches_the_source_without_noise() -> None:
    """sigma = 0: every vehicle from the Table II start ends within S >= 3.3 at 8 s
    (deterministic: all 4 vehicles are the same run)."""
    roll = simulate(WORLD, RecurrentController(), np.tile([-2.8, 1.2, 0.0], (4, 1)), 8.0, H, 0)
    f = roll.final_poses
    assert np.all(WORLD.stimulus.value(f[:, 0], f[:, 1]) >= 3.3)


@pytest.mark.parametrize("feedback", [False, True])
def test_files_round_trip_and_bad_ones_are_refused(feedback: bool) -> None:
    ctrl = _random(4, hidden=3, odd=1, feedback=feedback)
    back = controller_from_json(json.loads(json.dumps(ctrl.to_json())))
    assert back == ctrl and isinstance(back, RecurrentController)
    assert ("feedback" in ctrl.to_json()) is feedback
    assert np.array_equal(back.with_theta(back.theta).theta, ctrl.theta)
    assert ctrl.bounds.shape == (theta_size(3, 1, feedback), 2)
    assert controller_from_json({"type": "recurrent"}) == RecurrentController()
    with pytest.raises(BvphysError, match=f"has {theta_size(4, 2)} weights, got 3"):
        RecurrentController(weights=(1.0, 2.0, 3.0))
    with pytest.raises(BvphysError, match="unknown key 'gain'"):
        controller_from_json({"type": "recurrent", "gain": 1})
    with pytest.raises(BvphysError, match="weights must be finite numbers"):
        RecurrentController(weights=(float("nan"),) * theta_size(4, 2))
    rows = np.zeros((2, theta_size(4, 2)))
    rows[1, 5] = np.inf
    with pytest.raises(BvphysError, match="weights must be finite numbers"):
        RecurrentController().stack(rows, 3)
    with pytest.raises(BvphysError, match=f"with feedback has {theta_size(4, 2, True)} weights"):
        RecurrentController(weights=tuple(RecurrentController.start()), feedback=True)
    with pytest.raises(BvphysError, match="feedback must be true or false, got 1"):
        controller_from_json({"type": "recurrent", "feedback": 1})


def test_the_feedback_sizes_and_its_start_are_the_plain_vehicle() -> None:
    """The sizes written out for H = 4, K = 2: without feedback the GRU 3H(2 + H + 1),
    gates and turn gains 2K(H + 1), the speed H + 2 + 1 (111); with it 4 even inputs and
    the carry K(H + 1) more (147). The designed start gives its own wheels no weight,
    so it drives exactly as the plain start, noise and all (seed 4, 8 s, sigma 0.1)."""
    assert theta_size(4, 2) == 3 * 4 * (2 + 4 + 1) + 2 * 2 * (4 + 1) + 4 + 2 + 1
    assert theta_size(4, 2, True) == 3 * 4 * (4 + 4 + 1) + 3 * 2 * (4 + 1) + 4 + 4 + 1
    start = np.tile([-2.8, 1.2, 0.0], (6, 1))
    plain = simulate(WORLD, RecurrentController(), start, 8.0, H, 4, sigma=0.1)
    fed = simulate(WORLD, RecurrentController(feedback=True), start, 8.0, H, 4, sigma=0.1)
    np.testing.assert_array_equal(fed.poses, plain.poses)


def test_it_drives_both_bodies_and_its_state_is_its_own() -> None:
    """The designed start, noise-free, reaches the source on the physics body too (its
    wheel servos lag the kinematic body, so the paths differ by a few hundredths); its
    state is its own dataclass; the sde backend, which needs an F(s), refuses it."""
    start = np.tile([-2.8, 1.2, 0.0], (2, 1))
    for backend in ("kinematic", "physics"):
        roll = simulate(WORLD, RecurrentController(), start, 8.0, H, 0, backend=backend)
        f = roll.final_poses
        assert np.all(WORLD.stimulus.value(f[:, 0], f[:, 1]) >= 3.3), backend
        assert isinstance(roll.state.ctrl_state, RecurrentState)
    with pytest.raises(BvphysError, match="sde"):
        simulate(WORLD, RecurrentController(), start, 1.0, H, 0, backend="sde")


@pytest.mark.parametrize("feedback", [False, True])
def test_a_stacked_batch_is_each_candidate_on_its_own(feedback: bool) -> None:
    """Three candidates (random weights, seed 9) stacked with 4 repeats each: every row
    of the batch's 40 steps on shared readings commands what its candidate alone does, to
    1e-12 (a per-row product instead of a shared one: rounding only). The planted twin:
    the candidates' order reversed misses by far more."""
    ctrl = _random(0, feedback=feedback)
    thetas = np.random.default_rng(9).normal(0.0, 1.0, (3, len(ctrl.weights)))
    batch = ctrl.stack(thetas, 4)
    s = np.random.default_rng(10).uniform(0.0, 4.5, (40, 12, 2))
    state = batch.init(s[0], H)
    alone = [ctrl.with_theta(t) for t in thetas]
    solo = [c.init(s[0, 4 * m : 4 * m + 4], H) for m, c in enumerate(alone)]
    worst, planted = 0.0, 0.0
    for t in range(40):
        got, state = batch.act(state, s[t], H)
        for m, c in enumerate(alone):
            want, solo[m] = c.act(solo[m], s[t, 4 * m : 4 * m + 4], H)
            worst = max(worst, float(np.max(np.abs(got[4 * m : 4 * m + 4] - want))))
    flipped = ctrl.stack(thetas[::-1], 4)
    w1, _ = flipped.act(flipped.init(s[0], H), s[0], H)
    w0, _ = ctrl.stack(thetas, 4).act(batch.init(s[0], H), s[0], H)
    planted = float(np.max(np.abs(w1 - w0)))
    assert worst <= 1e-12 and planted > 1e-3
    with pytest.raises(BvphysError, match="stacked recurrent parameters must be"):
        ctrl.stack(thetas[:, :5], 2)


def test_for_world_takes_the_body_and_its_top_speed() -> None:
    """The network for a world is written for its delta, wheelbase and v_max (a world
    without one: the class's 4); overrides set the architecture."""
    world = World(vehicle=VehicleParams(delta=0.2, wheelbase=0.05, v_max=3.0))
    ctrl = RecurrentController.for_world(world, hidden=3, feedback=True)
    assert (ctrl.delta, ctrl.wheelbase, ctrl.v_max, ctrl.hidden) == (0.2, 0.05, 3.0, 3)
    assert ctrl.feedback and RecurrentController.for_world(World()).v_max == 4.0

"""Decoupled speed and steering (issue 24's third and fourth rungs).

The commands are checked against MODEL.md's formula written out here, the naive line
as the special case ``V = 4 - s, K = delta / d``, the two-timescale memory against the
filter recursion solved by hand, and the protocol on every backend that can run it.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.io.controllers import controller_from_json
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.filters import SensorFilter
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.protocol import Start
from bvphys.model.steer import SteerBatch, SteerController, SteerState
from bvphys.model.world import World
from bvphys.sim import loop
from bvphys.sim.rollout import simulate

H = 0.05


def _random_steer(seed: int) -> SteerController:
    rng = np.random.default_rng(seed)
    c, w = RBFController.grid()
    return SteerController(tuple(c), w, tuple(rng.normal(2, 1, 11)), tuple(rng.normal(2, 1, 11)))


def test_commands_are_the_formula_written_out() -> None:
    """v = V(s_m), omega = K(s_m) (s_l - s_r) / delta, wheels v -+ omega d / 2."""
    st = _random_steer(0)
    r = np.random.default_rng(1).uniform(0, 4, (50, 2))
    got, memory = st.act(None, r, H)
    sm = r.mean(axis=1)
    v = RBFController(st.centres, st.width, st.v_weights).F(sm)
    k = RBFController(st.centres, st.width, st.k_weights).F(sm)
    omega = k * (r[:, 0] - r[:, 1]) / st.delta
    want = np.stack([v - omega * st.wheelbase / 2, v + omega * st.wheelbase / 2], axis=1)
    assert memory is None
    assert np.allclose(got, want, rtol=1e-13, atol=1e-13)


def test_the_naive_line_is_the_special_case() -> None:
    """``naive()`` fits V = 4 - s and K = delta / d by least squares on [0, 4]: its
    commands equal the naive line's F(s_i) to the fits' own error (computed here, on
    readings inside [0.3, 3.7] where the fits hold), and a source on the left (s_l >
    s_r) turns it left. The planted twin: the gain's sign flipped turns it away."""
    st = SteerController.naive()
    s = np.linspace(0.3, 3.7, 200)
    c = np.asarray(st.centres)
    v_err = np.abs(RBFController(st.centres, st.width, st.v_weights).F(s) - (4 - s)).max()
    k_fit = RBFController(st.centres, st.width, st.k_weights).F(s)
    k_err = np.abs(k_fit - st.delta / st.wheelbase).max()
    r = np.random.default_rng(2).uniform(0.3, 3.7, (400, 2))
    r[:, 1] = np.clip(r[:, 0] + np.random.default_rng(3).normal(0, 0.05, 400), 0.3, 3.7)
    got, _ = st.act(None, r, H)
    bound = v_err + 0.5 * k_err * st.wheelbase / st.delta * np.abs(r[:, 0] - r[:, 1]).max()
    assert np.abs(got - LinearController().F(r)).max() <= bound + 1e-12
    assert c.size == 11
    left = np.array([[2.1, 2.0]])
    wheels, _ = st.act(None, left, H)
    assert wheels[0, 1] > wheels[0, 0]
    flipped = SteerController(st.centres, st.width, st.v_weights, tuple(-np.asarray(st.k_weights)))
    wheels, _ = flipped.act(None, left, H)
    assert wheels[0, 1] < wheels[0, 0]


def test_two_timescales_filter_the_speed_slower() -> None:
    """With filter tau and speed_tau the state is a SteerState: the fast filtered readings
    (B, 2) and the slow mean (B, 1). After n steps of a constant reading r from a start
    m0 the filter is ``r + (m0 - r)(1 - K)^n`` (solved by hand), K = h / tau each."""
    st = SteerController.naive(filter=SensorFilter(0.25), speed_tau=1.0)
    noise = NoiseParams()
    first = np.array([[1.0, 1.0]])
    start = Start(first, first, np.zeros((1, 3)), np.zeros(1), noise, H, lambda: np.zeros((1, 2)))
    memory = st.init_start(start)
    assert isinstance(memory, SteerState) and memory.fast.shape == (1, 2)
    r = np.array([[3.0, 2.0]])
    for _ in range(10):
        _, memory = st.act(memory, r, H)
    fast = r[0] + (1.0 - r[0]) * (1 - H / 0.25) ** 10
    slow = 2.5 + (1.0 - 2.5) * (1 - H / 1.0) ** 10
    assert np.allclose([*memory.fast[0], *memory.slow[0]], [*fast, slow], rtol=1e-12)


def test_batch_rows_equal_single_controllers() -> None:
    singles = [_random_steer(i) for i in range(3)]
    batch = SteerBatch(
        singles[0].centres,
        singles[0].width,
        np.array([s.v_weights for s in singles]),
        np.array([s.k_weights for s in singles]),
    )
    r = np.random.default_rng(4).uniform(0, 4, (3, 2))
    got, _ = batch.act(None, r, H)
    for i, s in enumerate(singles):
        assert np.allclose(got[i], s.act(None, r[i : i + 1], H)[0][0], rtol=1e-14)


def test_runs_on_kinematic_and_physics_not_on_sde() -> None:
    """Same draws on both bodies: with stiff servos the physics trajectory stays near
    the kinematic one over 2 s (their known agreement for F(s) classes, MODEL.md)."""
    world = World(vehicle=VehicleParams(v_max=4.0))
    st = SteerController.naive(filter=SensorFilter(0.4))
    start = np.tile([-2.8, 1.2, 0.0], (4, 1))
    kin = simulate(world, st, start, 2.0, H, 5, sigma=0.05, record=False)
    phys = simulate(world, st, start, 2.0, H, 5, sigma=0.05, record=False, backend="physics")
    assert np.abs(kin.final_poses[:, :2] - phys.final_poses[:, :2]).max() < 0.05
    with pytest.raises(BvphysError, match="sde backend"):
        simulate(world, st, start, 1.0, H, 0, backend="sde")


def test_files_round_trip_and_bad_ones_are_refused() -> None:
    st = SteerController.naive(filter=SensorFilter(0.6), speed_tau=2.0)
    back = controller_from_json(json.loads(json.dumps(st.to_json())))
    assert back == st
    with pytest.raises(BvphysError, match="k_weights"):
        SteerController(st.centres, st.width, st.v_weights, (1.0, 2.0))
    with pytest.raises(BvphysError, match="needs"):
        controller_from_json({"type": "steer", "centres": [0, 1], "width": 1.0})
    with pytest.raises(BvphysError, match="tau"):
        SteerController.naive(speed_tau=-1.0)


@pytest.mark.parametrize("trend", [False, True])
def test_every_steering_class_is_mirror_symmetric(trend: bool) -> None:
    """The mirror image of a run (y -> -y, theta -> -theta, the two sensors' noise and
    memories swapped) is the mirrored run, to rounding: no class can learn a handedness.
    The planted twin: a turn of its own on the trend (not a multiple of s~l - s~r), as a
    first version had, breaks it."""
    from bvphys.sim.backends import RunSpec, make_backend

    world = World(vehicle=VehicleParams(v_max=4.0))
    st = SteerController.naive(filter=SensorFilter(0.3), speed_tau=0.8)
    if trend:
        st = dataclasses.replace(st, trend_gain=1.0, trend_turn=1.5)
    pose = np.array([[-2.8, 1.2, 0.3], [-1.0, 2.0, -0.4]])
    mirror = pose * [1, -1, -1]
    eps = np.random.default_rng(0).standard_normal((80, 2, 2))
    sig = np.full(2, 0.1)

    def run(ctrl, p, e, swap):  # type: ignore[no-untyped-def]
        be = make_backend("kinematic", RunSpec(world, ctrl, sig, H, engine="numpy"))
        state = be.init(pose, np.random.default_rng(1))
        poses, memory = state.poses, state.ctrl_state
        if swap:
            poses = p
            memory = SteerState(memory.fast[:, ::-1].copy(), memory.slow.copy())
        move = loop.closed_move(be.body, ctrl, world, H)
        for e_t in e:  # the model's step with the given (swapped) sensor noise
            poses, _, _, memory = move(poses, e_t, memory, None)
        return poses

    a = run(st, pose, eps, False)
    b = run(st, mirror, eps[..., ::-1].copy(), True)
    assert np.allclose(b, a * [1, -1, -1], atol=1e-12)

    class Handed(SteerController):  # the planted twin: turns left on its own
        def act(self, memory, readings, h):  # type: ignore[no-untyped-def]
            c, m = super().act(memory, readings, h)
            return c + [[0.0, 0.05]], m

    hd = Handed(**{f.name: getattr(st, f.name) for f in dataclasses.fields(st)})
    a = run(hd, pose, eps, False)
    b = run(hd, mirror, eps[..., ::-1].copy(), True)
    assert not np.allclose(b, a * [1, -1, -1], atol=1e-3)

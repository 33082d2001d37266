"""Imitation of the seeker (`bvphys.learn.imitation`, issue 36's third recipe): the
student's step run on torch arrays is its numpy run, the loss is zero exactly where the
body's clip makes the student's wheel the teacher's, the episodes are driven by whom the
coins say, and the same seed gives the same student. Needs torch (the ``rl`` extra).

Deterministic: every random input is drawn from a named seed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from bvphys.errors import BvphysError  # noqa: E402
from bvphys.learn.imitation import (  # noqa: E402
    ImitationRecipe,
    clip_loss,
    gather,
    imitate,
    torch_commands,
)
from bvphys.model.drive import unicycle_step  # noqa: E402
from bvphys.model.params import VehicleParams  # noqa: E402
from bvphys.model.protocol import Start  # noqa: E402
from bvphys.model.recurrent import RecurrentController, theta_size  # noqa: E402
from bvphys.model.seeker import BayesSeeker  # noqa: E402
from bvphys.model.sensors import noisy_readings  # noqa: E402
from bvphys.model.world import World  # noqa: E402

H = 0.05
WORLD = World(vehicle=VehicleParams(v_max=4.0))


def _student(
    seed: int, feedback: bool = False, hidden: int = 5, odd: int = 3
) -> RecurrentController:
    theta = np.random.default_rng(seed).normal(0.0, 1.5, theta_size(hidden, odd, feedback))
    return RecurrentController(hidden, odd, tuple(theta), feedback=feedback)


def _numpy_commands(ctrl: RecurrentController, readings: np.ndarray) -> np.ndarray:
    state = ctrl.init(readings[0], H)
    out = []
    for s in readings:
        w, state = ctrl.act(state, s, H)
        out.append(w)
    return np.stack(out)


@pytest.mark.parametrize("feedback", [False, True])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_torch_copy_is_the_numpy_student(seed: int, feedback: bool) -> None:
    """Random weights (seed), 80 steps of random readings for 6 vehicles, with and
    without feedback: the step on torch arrays commands what `RecurrentController.act`
    does to 1e-9 (both float64; they differ only by the libraries' tanh rounding)."""
    ctrl = _student(seed, feedback)
    s = np.random.default_rng(50 + seed).uniform(0.0, 4.5, (80, 6, 2))
    got = torch_commands(ctrl, torch.tensor(ctrl.theta), torch.from_numpy(s), H).numpy()
    np.testing.assert_allclose(got, _numpy_commands(ctrl, s), rtol=0, atol=1e-9)


@pytest.mark.parametrize("feedback", [False, True])
def test_a_misordered_torch_copy_is_caught(feedback: bool) -> None:
    """Planted twin: the torch pass on the weights rolled by one (a parameter order of
    its own) misses the reference by far more than 1e-9."""
    ctrl = _student(0, feedback)
    s = np.random.default_rng(50).uniform(0.0, 4.5, (80, 6, 2))
    theta = np.roll(ctrl.theta, 1)
    got = torch_commands(ctrl, torch.tensor(theta), torch.from_numpy(s), H).numpy()
    assert np.max(np.abs(got - _numpy_commands(ctrl, s))) > 1e-3


def test_the_clip_loss_is_zero_exactly_where_the_clip_gives_the_label() -> None:
    """Labels 0, inside and v_max = 4: a command beyond the clip on the label's side
    costs nothing, one on the other side its distance squared; the mean over the 6."""
    u = torch.tensor([[-1.0, 0.5], [2.5, 2.0], [6.0, 3.0]], dtype=torch.float64)
    y = torch.tensor([[0.0, 0.0], [2.0, 2.0], [4.0, 4.0]], dtype=torch.float64)
    want = (0.0 + 0.25 + 0.25 + 0.0 + 0.0 + 1.0) / 6
    assert float(clip_loss(u, y, 4.0)) == pytest.approx(want, rel=1e-15)
    clipped = torch.clamp(u, 0.0, 4.0)
    exact = torch.where(clipped == y, 0.0, 1.0)
    assert float(clip_loss(torch.where(exact == 0, u, y), y, 4.0)) == 0.0


def _by_hand(ctrl, teacher, poses, drives, seed, steps, sigma):
    """gather written out: one reading per step from the seed's normals, the teacher's
    belief updated at the true pose, the driver's clipped wheels moving the unicycle."""
    rng = np.random.default_rng(seed)
    b = poses.shape[0]
    sig = np.full(b, sigma)
    state = teacher.init_start(
        Start(np.zeros((b, 2)), np.zeros((b, 2)), poses, sig, WORLD.noise, H, lambda: None)
    )
    own = ctrl.init(np.zeros((b, 2)), H)
    labels = []
    for _ in range(steps):
        s = noisy_readings(
            WORLD.stimulus, WORLD.vehicle, WORLD.noise, sig, poses, rng.standard_normal((b, 2)), H
        )
        lab, state = teacher.act(state, s, H)
        mine, own = ctrl.act(own, s, H)
        wheels = np.where(drives[:, None], lab, np.clip(mine, 0.0, 4.0))
        labels.append(lab)
        poses = unicycle_step(poses, wheels, WORLD.vehicle.wheelbase, H)
        state = dataclasses.replace(state, pose=poses)  # a no-op where the teacher drove
    return np.stack(labels), poses


def test_gather_labels_with_the_teacher_and_drives_by_the_coins() -> None:
    """Four episodes (seed 7), two driven by the teacher and two by the student: the
    labels and the final poses equal the loop written out (the teacher's pose reset to
    the true one each step), bit for bit."""
    ctrl = RecurrentController(v_max=4.0)
    teacher = BayesSeeker.for_world(WORLD, grid=21)
    poses = np.array([[-2.8, 1.2, 0.0], [0.0, -3.0, 1.5], [2.0, 2.0, 3.0], [-1.0, 2.5, -1.0]])
    drives = np.array([True, False, True, False])
    _, labels, final = gather(
        WORLD, ctrl, teacher, 0.1, poses, drives, np.random.default_rng(7), 40, H
    )
    want_labels, want_final = _by_hand(ctrl, teacher, poses, drives, 7, 40, 0.1)
    np.testing.assert_array_equal(labels, want_labels)
    np.testing.assert_array_equal(final, want_final)
    # who drives matters: the student's episodes end elsewhere than the teacher's would
    _, _, teacher_only = gather(
        WORLD, ctrl, teacher, 0.1, poses, np.ones(4, bool), np.random.default_rng(7), 40, H
    )
    assert np.all(np.abs(teacher_only[~drives] - final[~drives]) > 1e-6)
    np.testing.assert_array_equal(teacher_only[drives], final[drives])


def test_imitation_fits_the_teacher_and_repeats_bit_for_bit() -> None:
    """A small run without noise (seed 3: 2 rounds of 16 episodes of 3 s, 25 Adam
    steps): the fitted student's loss on fresh teacher-driven data falls below its start's, and a
    second run with the same seed gives the same weights bit for bit."""
    recipe = ImitationRecipe(
        sigma=0.0, rounds=2, episodes=16, duration=3.0, steps=25, batch=16, grid=31, hidden=4
    )
    a = imitate(WORLD, recipe, 3)
    b = imitate(WORLD, recipe, 3)
    assert a.student.weights == b.student.weights
    assert a.teacher_share[0] == 1.0 and len(a.loss) == 2
    start = RecurrentController(4, 2, v_max=4.0)
    teacher = BayesSeeker.for_world(WORLD, grid=31)
    poses = np.tile([-2.8, 1.2, 0.0], (8, 1))
    r, y, _ = gather(
        WORLD, start, teacher, 0.0, poses, np.ones(8, bool), np.random.default_rng(0), 60, H
    )
    r_t, y_t = torch.from_numpy(r), torch.from_numpy(y)
    before = float(clip_loss(torch_commands(start, torch.tensor(start.theta), r_t, H), y_t, 4.0))
    after = float(
        clip_loss(torch_commands(a.student, torch.tensor(a.student.theta), r_t, H), y_t, 4.0)
    )
    assert after < before


@pytest.mark.parametrize(
    ("field", "value", "line"),
    [
        ("rounds", 0, "imitation rounds must be an integer >= 1, got 0"),
        ("beta", 1.5, "imitation beta must be in [0, 1], got 1.5"),
        ("sigma", -0.1, "imitation sigma must be >= 0, got -0.1"),
        ("ring", (3.0, 2.0), "imitation ring must be 0 <= r_min <= r_max"),
    ],
)
def test_a_bad_recipe_is_refused_with_its_line(field: str, value: object, line: str) -> None:
    with pytest.raises(BvphysError, match=line.replace("[", r"\[").replace("]", r"\]")):
        ImitationRecipe(**{field: value})

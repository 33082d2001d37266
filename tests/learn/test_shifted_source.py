"""Training places and aims its episode starts at the stimulus' centre, wherever it is.

The light field is translation invariant: a source moved to ``c`` with every start moved
by ``c`` is the same problem. So a training run on a shifted source must see, episode
for episode, what the centred run sees (same seed: same start offsets, same noise), and
its controller must reach the shifted source as well as the centred one reaches the
origin. The planted-error twin trains with the starts of the old code (around and aimed
at the origin) and must be caught.
"""

from __future__ import annotations

import numpy as np
import pytest

import bvphys.learn.objective as objective_mod
from bvphys.io.scenario import parse_scenario
from bvphys.learn.objective import episode_starts
from bvphys.learn.trainer import Trainer
from bvphys.model.world import World
from bvphys.sim.episodes import start_poses
from bvphys.sim.rollout import simulate

CENTRE = (1.0, 1.0)
#: A short success-objective run (the `best` recipe's objective, shortened).
TRAIN = {
    "iterations": 15,
    "episodes": 48,
    "spsa": {"perturbations": 4, "c0": 0.1, "alpha": 0.02},
    "t_f": 8.0,
    "reward": "success",
    "terminate": False,
    "start_r_min": 2.5,
    "start_r_max": 3.2,
    "heading_spread": 0.785,
    "init_slope": 0.3,
}
#: Allowed false-alarm rate: 4 paired standard errors (two-sided, about 6e-5 under a
#: normal approximation).
Z = 4.0


def _scenario(centre: tuple[float, float]):
    return parse_scenario(
        {"stimulus": {"centre": list(centre)}, "noise": {"sigma": 0.08}, "training": TRAIN}
    )


def test_starts_surround_and_face_the_shifted_centre() -> None:
    world = _scenario(CENTRE).world
    for ring in (None, (2.0, 3.0)):
        s = start_poses(np.random.default_rng(0), 4000, world, half_width=3.0, ring=ring)
        dx, dy = s[:, 0] - CENTRE[0], s[:, 1] - CENTRE[1]
        if ring is None:
            assert np.all(np.abs(dx) <= 3.0) and np.all(np.abs(dy) <= 3.0)
            # centred on the source, not on the origin: the mean offset is ~0 (SE 3/sqrt(3n))
            assert abs(dx.mean()) < Z * 3.0 / np.sqrt(3 * 4000)
        else:
            r = np.hypot(dx, dy)
            assert r.min() >= 2.0 and r.max() <= 3.0
        off = np.angle(np.exp(1j * (s[:, 2] - np.arctan2(-dy, -dx))))
        assert np.all(np.abs(off) <= np.pi / 2 + 1e-12)
    # the same draws give the same offsets as around the origin
    p = _scenario(CENTRE).training
    a = episode_starts(np.random.default_rng(3), 100, p, world)
    b = episode_starts(np.random.default_rng(3), 100, p, World())
    np.testing.assert_allclose(a[:, :2] - CENTRE, b[:, :2], atol=1e-12)
    np.testing.assert_allclose(a[:, 2], b[:, 2], atol=1e-12)


def _train(centre, tmp_path, name):
    sc = _scenario(centre)
    t = Trainer(sc, sc.training, 11, tmp_path / name)
    ctrl = t.run()
    return sc, t.history, ctrl


def _success(sc, ctrl, seed=5, n=2000):
    """Per-trajectory success ``(n,)`` from the Table II start placed relative to the source."""
    start = np.tile([sc.world.centre[0] - 2.8, sc.world.centre[1] + 1.2, 0.0], (n, 1))
    rng = np.random.default_rng(seed)
    roll = simulate(sc.world, ctrl, start, 8.0, 0.05, rng, sigma=0.08, record=False)
    final = roll.final_poses
    return (sc.world.stimulus.value(final[:, 0], final[:, 1]) >= 3.3).astype(float)


def _check(tmp_path):
    ref_sc, ref_hist, ref_ctrl = _train((0.0, 0.0), tmp_path, "centred")
    sc, hist, ctrl = _train(CENTRE, tmp_path, "shifted")
    # (1) the first iteration sees the same episodes: the same return, up to outcomes that
    # rounding of the shifted coordinates flips (none expected; one episode allowed)
    n_out = 2 * TRAIN["spsa"]["perturbations"] * TRAIN["episodes"]
    first_gap = abs(hist[0]["return"] - ref_hist[0]["return"])
    # (2) the controllers do as well at their own source (paired: same noise draws)
    d = _success(sc, ctrl) - _success(ref_sc, ref_ctrl)
    se = max(d.std(ddof=1) / np.sqrt(d.size), 1.0 / d.size)
    return first_gap <= 1.0 / n_out, abs(d.mean()) <= Z * se, first_gap, d.mean(), se


def test_training_on_a_shifted_source_matches_the_centred_one(tmp_path) -> None:
    same_first, same_success, gap, diff, se = _check(tmp_path)
    assert same_first, gap
    assert same_success, (diff, se)


def test_origin_centred_starts_are_caught(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Planted error: the old starts, placed around and aimed at the origin."""

    def origin_starts(rng, n, world, **kw):
        return start_poses(rng, n, World(), **kw)

    monkeypatch.setattr(objective_mod, "start_poses", origin_starts)
    same_first, same_success, *_ = _check(tmp_path)
    assert not (same_first and same_success)

"""CMA-ES as the second optimiser: it learns, resumes bit for bit, refuses foreign or
edited checkpoints; the monotone parametrisation; the arrived-and-stayed objective."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from bvphys.analysis.evaluate import arrivals, evaluate
from bvphys.cli import main
from bvphys.errors import BvphysError
from bvphys.io.scenario import parse_scenario
from bvphys.io.training import train_params
from bvphys.learn.objective import episode_returns, start_weights, theta_of, weights_of
from bvphys.learn.trainer import Trainer
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

CMA = {
    "optimizer": "cmaes",
    "cmaes": {"population": 8},
    "iterations": 12,
    "episodes": 64,
    "t_f": 8.0,
    "reward": "success",
    "terminate": False,
    "start_pose": [-2.8, 1.2, 0.0],
    "init_slope": 0.3,
    "checkpoint_every": 2,
}
#: Paired comparisons fail at 4 standard errors (two-sided false alarm ~6e-5).
Z = 4.0


def _scenario(training=CMA, sigma=0.1):
    return parse_scenario({"noise": {"sigma": sigma}, "training": training})


def test_cmaes_improves_the_objective_beyond_its_noise(tmp_path: Path) -> None:
    """25 generations of 8 candidates on 200 episodes, small steps: the learnt F beats
    the start (the fit of 0.3 (4 - s)) at 8 s on fresh, paired trajectories."""
    sc = _scenario(
        CMA | {"episodes": 200, "iterations": 25, "cmaes": {"population": 8, "sigma0": 0.1}}
    )
    t = Trainer(sc, sc.training, 1, tmp_path)
    learnt = t.run()
    start = np.tile([-2.8, 1.2, 0.0], (3000, 1))

    def success(ctrl):
        roll = simulate(sc.world, ctrl, start, 8.0, 0.05, np.random.default_rng(9), sigma=0.1)
        f = roll.final_poses
        return (sc.world.stimulus.value(f[:, 0], f[:, 1]) >= 3.3).astype(float)

    d = success(learnt) - success(t.family.base)  # same noise: paired
    se = d.std(ddof=1) / np.sqrt(d.size)
    assert d.mean() > Z * se, (d.mean(), se)


def test_cmaes_resume_after_an_interrupt_is_bit_identical(tmp_path: Path, monkeypatch) -> None:
    sc = _scenario()
    full = Trainer(sc, sc.training, 2, tmp_path / "full").run()
    real = Trainer.iteration

    def interrupted(self, state):
        if state.k == 5:  # checkpoint of generation 4 on disk, generation 5 lost
            raise KeyboardInterrupt
        real(self, state)

    monkeypatch.setattr(Trainer, "iteration", interrupted)
    with pytest.raises(KeyboardInterrupt):
        Trainer(sc, sc.training, 2, tmp_path / "part").run()
    monkeypatch.setattr(Trainer, "iteration", real)
    out = Trainer(sc, sc.training, 2, tmp_path / "part").run(resume=True)
    assert out.weights == full.weights
    assert (tmp_path / "part" / "history.csv").read_text() == (
        tmp_path / "full" / "history.csv"
    ).read_text()


def test_foreign_and_edited_checkpoints_are_refused(tmp_path: Path) -> None:
    sc = _scenario()
    spsa = replace(sc.training, optimizer="spsa", iterations=2)  # an SPSA run, same dir
    Trainer(sc, spsa, 3, tmp_path).run()
    with pytest.raises(BvphysError, match="optimizer 'spsa'"):
        Trainer(sc, sc.training, 3, tmp_path).load()
    Trainer(sc, sc.training, 3, tmp_path / "c").run()
    ck = tmp_path / "c" / "checkpoint.json"
    doc = json.loads(ck.read_text())
    # one generation's best and worst candidates swapped: CMA-ES ranks its candidates, so
    # an edit that kept their order would replay to the same mean (a small nudge did with
    # cmaes 0.13's draws); this one changes which candidates the mean moves to
    fit = doc["history"][3]["fitness"]
    lo, hi = fit.index(min(fit)), fit.index(max(fit))
    fit[lo], fit[hi] = fit[hi], fit[lo]
    ck.write_text(json.dumps(doc))
    with pytest.raises(BvphysError, match="does not replay"):
        Trainer(sc, sc.training, 3, tmp_path / "c").load()


def test_cli_optimizer_choices_and_bad_settings(tmp_path: Path, capsys) -> None:
    toml = tmp_path / "t.toml"
    toml.write_text("[noise]\nsigma = 0.1\n[training]\niterations = 2\nepisodes = 8\n")
    code = main(["train", str(toml), "--optimizer", "genetic", "--out", str(tmp_path / "o")])
    assert code == 2 and "choose from 'spsa', 'cmaes'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    for table, msg in (
        ({"optimizer": "genetic"}, "unknown training.optimizer 'genetic'; choose one of"),
        ({"parametrisation": "spline"}, "unknown training.parametrisation 'spline'"),
        ({"optimizer": "cmaes", "cmaes": {"population": 1}}, "population must be in 2..10000"),
        ({"reward": "arrive"}, "unknown training.reward"),
        ({"reward": "success", "reward_times": [8.0], "reward_weights": [1, 2]}, "one weight"),
    ):
        with pytest.raises(BvphysError, match=msg):
            train_params(table)
    out = tmp_path / "cma"
    assert main(["train", str(toml), "--optimizer", "cmaes", "--out", str(out), "--quiet"]) == 0
    ctrl = json.loads((out / "controller.json").read_text())
    assert ctrl["optimizer"] == "cmaes"
    assert "cma_sigma" in (out / "history.csv").read_text().splitlines()[0]


def test_monotone_parametrisation_gives_decreasing_weights() -> None:
    rng = np.random.default_rng(0)
    theta = rng.normal(0, 2, size=(50, 11))
    w = weights_of(theta, "monotone")
    assert np.all(np.diff(w, axis=1) < 0)
    line = LinearController(0.3, 4.0)
    base = RBFController.fit_line(11, 4.0, line)
    w = start_weights(base, line, "monotone")  # the best decreasing fit of the line
    assert np.all(np.diff(w) <= 0)
    s = np.linspace(0.0, 4.0, 81)

    def rms(weights):
        return float(np.sqrt(np.mean((base.with_weights(weights).F(s) - line.F(s)) ** 2)))

    clamped = weights_of(theta_of(base.weights_array, "monotone"), "monotone")
    assert rms(w) < rms(clamped)  # least squares under the constraint beats clamping
    assert base.with_weights(w).F(np.array([4.0]))[0] < base.with_weights(w).F(np.array([0.0]))[0]
    back = weights_of(theta_of(w, "monotone"), "monotone")
    np.testing.assert_allclose(back, w, atol=1e-4)  # decrements under 1e-6 are raised
    assert np.array_equal(weights_of(theta, "rbf"), theta)


def test_monotone_cmaes_trains(tmp_path: Path) -> None:
    sc = _scenario(CMA | {"parametrisation": "monotone", "iterations": 4})
    ctrl = Trainer(sc, sc.training, 4, tmp_path).run()
    assert np.all(np.diff(ctrl.weights_array) < 0)


def test_stayed_is_success_that_lasts() -> None:
    """Per episode, arrived-and-stayed implies success at that time; weights of the
    reward times are honoured."""
    world = World()
    base = RBFController.fit_line(11, 4.0, LinearController(0.3, 4.0))
    starts = np.tile([-2.8, 1.2, 0.0], (400, 1))
    sig = np.full(400, 0.1)
    common = {"t_f": 20.0, "terminate": False, "reward_times": [8.0, 20.0]}
    rets = {}
    for reward in ("success", "stayed"):
        p = train_params(common | {"reward": reward})
        r, _ = episode_returns(
            world, base, base.weights_array[None], starts, sig, np.random.default_rng(5), p, 0.05
        )
        rets[reward] = r[0]
    assert np.all(rets["stayed"] <= rets["success"])
    assert rets["stayed"].mean() < rets["success"].mean()  # some pass through
    w8 = train_params(common | {"reward": "success", "reward_weights": [1.0, 0.0]})
    r8, _ = episode_returns(
        world, base, base.weights_array[None], starts, sig, np.random.default_rng(5), w8, 0.05
    )
    assert set(np.unique(r8[0])) <= {0.0, 1.0}


def test_the_kept_window_is_the_same_run() -> None:
    """Keeping only the last window (arrivals) draws what one recorded run draws: the
    final poses equal those of one run, bit for bit, and the window's least stimulus
    is that of the recorded path."""
    world = World()
    p0 = np.tile([-2.8, 1.2, 0.0], (500, 1))
    kw = {"sigma": 0.1}
    one = simulate(world, LinearController(), p0, 8.0, 0.05, np.random.default_rng(3), **kw)
    got = arrivals(
        world, LinearController(), p0, (8.0,), 0.05, np.random.default_rng(3), window=2.0, **kw
    )
    final, lost, low = got.poses[0], got.lost[0], got.low[0]
    assert np.array_equal(final, one.final_poses) and np.array_equal(lost, one.lost)
    s_path = world.stimulus.value(one.poses[120:, :, 0], one.poses[120:, :, 1])
    np.testing.assert_array_equal(low, s_path.min(axis=0))
    row = evaluate(
        world,
        LinearController(),
        [0.1],
        start=(-2.8, 1.2, 0.0),
        trajectories=500,
        duration=8.0,
        h=0.05,
        rng=np.random.default_rng(3),
    )[0]
    assert row["stayed_rate"] <= row["success_rate"]

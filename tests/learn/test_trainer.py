"""The trainer: episodes, common random numbers, files, checkpoints and resume."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from bvphys.cli import main
from bvphys.io.scenario import parse_scenario
from bvphys.io.training import TrainParams, train_params
from bvphys.learn.objective import episode_returns, episode_starts
from bvphys.learn.trainer import Trainer
from bvphys.model.controllers import RBFController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

QUICK = {"iterations": 6, "episodes": 16, "spsa": {"perturbations": 2}, "checkpoint_every": 2}


def test_episode_starts():
    p = TrainParams()
    s = episode_starts(np.random.default_rng(0), 5000, p, World())
    assert np.all(np.abs(s[:, :2]) <= 3.0)
    off = np.angle(np.exp(1j * (s[:, 2] - np.arctan2(-s[:, 1], -s[:, 0]))))
    assert np.all(np.abs(off) <= np.pi / 2 + 1e-12)
    ring = episode_starts(
        np.random.default_rng(0), 5000, TrainParams(start_r_min=2.0, start_r_max=3.0), World()
    )
    r = np.hypot(ring[:, 0], ring[:, 1])
    assert r.min() >= 2.0 and r.max() <= 3.0


def test_plus_and_minus_share_starts_and_noise():
    base = RBFController.fit_line()
    w = np.stack([base.weights_array, base.weights_array, base.weights_array + 0.1])
    starts = episode_starts(np.random.default_rng(1), 40, TrainParams(), World())
    ret, _ = episode_returns(
        parse_scenario({}).world,
        base,
        w,
        starts,
        np.full(40, 0.08),
        np.random.default_rng(2),
        TrainParams(),
        0.05,
    )
    np.testing.assert_array_equal(ret[0], ret[1])
    assert not np.array_equal(ret[0], ret[2])


def test_training_run_writes_its_files(tmp_path):
    sc = parse_scenario({"noise": {"sigma": 0.05}})
    ctrl = Trainer(sc, train_params(QUICK), 3, tmp_path).run()
    assert (tmp_path / "controller.json").exists()
    doc = json.loads((tmp_path / "controller.json").read_text())
    assert doc["type"] == "rbf" and doc["seed"] == 3 and doc["scenario"] == sc.name
    lines = (tmp_path / "history.csv").read_text().splitlines()
    assert len(lines) == 1 + QUICK["iterations"]
    ck = json.loads((tmp_path / "checkpoint.json").read_text())
    assert ck["k"] == QUICK["iterations"]
    np.testing.assert_array_equal(ck["phi"], ctrl.weights)


def test_resume_after_an_interrupt_is_bit_identical(tmp_path, monkeypatch):
    sc = parse_scenario({"noise": {"sigma": 0.05}})
    full = Trainer(sc, train_params(QUICK), 3, tmp_path / "full").run()
    real = Trainer.iteration

    def interrupted(self, state):
        if state.k == 5:  # the checkpoint of iteration 4 is on disk, 5 is lost
            raise KeyboardInterrupt
        real(self, state)

    monkeypatch.setattr(Trainer, "iteration", interrupted)
    with pytest.raises(KeyboardInterrupt):
        Trainer(sc, train_params(QUICK), 3, tmp_path / "part").run()
    monkeypatch.setattr(Trainer, "iteration", real)
    assert json.loads((tmp_path / "part" / "checkpoint.json").read_text())["k"] == 4
    out = Trainer(sc, train_params(QUICK), 3, tmp_path / "part").run(resume=True)
    assert out.weights == full.weights
    full_hist = (tmp_path / "full" / "history.csv").read_text()
    assert (tmp_path / "part" / "history.csv").read_text() == full_hist


TRAIN_TOML = """
[noise]
sigma = 0.05
[training]
iterations = 80
episodes = 64
checkpoint_every = 5
[training.spsa]
perturbations = 4
"""


def test_killed_cli_run_resumes_to_the_same_weights(tmp_path):
    """Kill a real `bvphys train` with SIGKILL after a checkpoint, resume it, and compare
    with an uninterrupted run of the same seed: bit-identical weights."""
    sc = tmp_path / "t.toml"
    sc.write_text(TRAIN_TOML)
    env = dict(os.environ)
    ref = tmp_path / "ref"
    assert main(["train", str(sc), "--out", str(ref), "--seed", "5", "--quiet"]) == 0
    run = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "bvphys",
            "train",
            str(sc),
            "--out",
            str(run),
            "--seed",
            "5",
            "--quiet",
        ],
        env=env,
    )
    ck = run / "checkpoint.json"
    deadline = time.time() + 120
    k = 0
    while time.time() < deadline and proc.poll() is None:
        try:
            k = json.loads(ck.read_text())["k"]
        except (OSError, ValueError, KeyError):
            k = 0
        if 5 <= k < 80:
            break
        time.sleep(0.005)
    if proc.poll() is not None:
        pytest.skip("the run finished before it could be killed (machine too fast)")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (run / "controller.json").exists()
    killed_at = json.loads(ck.read_text())["k"]
    assert 0 < killed_at < 80
    code = main(["train", str(sc), "--out", str(run), "--resume", "--seed", "5", "--quiet"])
    assert code == 0
    a = json.loads((ref / "controller.json").read_text())
    b = json.loads((run / "controller.json").read_text())
    assert a["weights"] == b["weights"]
    assert (run / "history.csv").read_text() == (ref / "history.csv").read_text()


def test_bad_training_input(tmp_path, capsys):
    sc = tmp_path / "t.toml"
    sc.write_text(TRAIN_TOML)
    assert main(["train", str(sc), "--preset", "fastest", "--out", str(tmp_path / "x")]) == 2
    assert "unknown preset" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
    # a checkpoint from another scenario is refused and left untouched
    other = tmp_path / "other.toml"
    other.write_text(TRAIN_TOML.replace("0.05", "0.07").replace("80", "2"))
    run = tmp_path / "run"
    assert main(["train", str(other), "--out", str(run), "--quiet"]) == 0
    before = (run / "checkpoint.json").read_bytes()
    assert main(["train", str(sc), "--out", str(run), "--resume", "--quiet"]) == 2
    assert "different run" in capsys.readouterr().err
    assert (run / "checkpoint.json").read_bytes() == before
    # and an existing run is not overwritten by a fresh one
    assert main(["train", str(other), "--out", str(run), "--quiet"]) == 2
    assert "already holds a training run" in capsys.readouterr().err
    # a weights file of the wrong shape
    w = tmp_path / "w.json"
    w.write_text(json.dumps({"type": "rbf", "centres": [0, 1, 2], "width": 0.4, "weights": [1]}))
    assert main(["evaluate", "--controller", "rbf", "--weights", str(w), "--sigma", "0.1"]) == 2
    assert "one entry per centre" in capsys.readouterr().err


@pytest.mark.parametrize("backend", ["sde", "physics"])
def test_training_runs_on_every_backend(tmp_path, backend):
    sc = parse_scenario({"noise": {"sigma": 0.05}})
    params = train_params({"iterations": 2, "episodes": 8, "backend": backend})
    ctrl = Trainer(sc, params, 1, tmp_path).run()
    assert ctrl.weights != RBFController.fit_line().weights
    assert (tmp_path / "controller.json").exists()


@pytest.mark.parametrize("backend", ["sde", "physics"])
def test_training_on_sde_and_physics_improves_beyond_noise(tmp_path, backend):
    """Not just weights that moved: 25 CMA-ES generations on the backend's own episodes
    (Table II start, sigma = 0.1, success at 8 s) give a controller that beats its start
    on fresh paired trajectories of that backend by more than 4 paired SE."""
    training = {
        "optimizer": "cmaes",
        "cmaes": {"population": 8, "sigma0": 0.1},
        "iterations": 25,
        "episodes": 200,
        "t_f": 8.0,
        "reward": "success",
        "terminate": False,
        "start_pose": [-2.8, 1.2, 0.0],
        "init_slope": 0.3,
        "backend": backend,
    }
    sc = parse_scenario({"noise": {"sigma": 0.1}, "training": training})
    t = Trainer(sc, sc.training, 1, tmp_path)
    learnt = t.run()
    start = np.tile([-2.8, 1.2, 0.0], (3000, 1))

    def success(ctrl):
        roll = simulate(
            sc.world, ctrl, start, 8.0, 0.05, np.random.default_rng(9), sigma=0.1, backend=backend
        )
        f = roll.final_poses
        return (sc.world.stimulus.value(f[:, 0], f[:, 1]) >= 3.3).astype(float)

    d = success(learnt) - success(t.family.base)
    assert d.mean() > 4 * d.std(ddof=1) / np.sqrt(d.size), d.mean()


def test_a_seed_sequence_seeds_a_run_as_its_integer_and_a_generator_is_refused(tmp_path):
    """Issue 26: seeds came in four forms. A Trainer takes an int or a SeedSequence (the
    integer it stands for, so the run resumes from its checkpoint); a Generator, whose
    state no checkpoint can hold, is refused with one line."""
    from bvphys.errors import BvphysError
    from bvphys.model.seeding import seed_of

    sc = parse_scenario({"noise": {"sigma": 0.05}, "training": QUICK})
    ss = np.random.SeedSequence(12)
    a = Trainer(sc, train_params(QUICK), ss, tmp_path / "a")
    assert a.seed == seed_of(np.random.SeedSequence(12))
    with pytest.raises(BvphysError, match="cannot be checkpointed"):
        Trainer(sc, train_params(QUICK), np.random.default_rng(0), tmp_path / "b")

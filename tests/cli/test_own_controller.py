"""A controller written outside bvphys (``tests.vehicles``: no bvphys base class, only
``init`` and ``act``) runs unchanged through every door (issue 33): ``bvphys evaluate
--controller mod:Class``, ``bvphys render --compare naive,mod:Class``, a scenario's
``[controllers.X]``, and, since it declares ``theta``, ``bvphys train`` with CMA-ES."""

from __future__ import annotations

import json

import numpy as np

from bvphys.cli import main
from bvphys.io.controllers import load_controller
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from tests.vehicles import Smoothed

OWN = "tests.vehicles:Smoothed"


def test_evaluate_runs_a_class_by_its_path(tmp_path, capsys):
    """The JSON names the class and its fields, and its numbers are the controller's
    own: the success count equals a simulate run of the same draws by hand."""
    out = tmp_path / "e.json"
    args = ["evaluate", "--controller", OWN, "--sigma", "0.05", "--vehicles", "40"]
    assert main([*args, "--start", "-2.8", "1.2", "0", "--out", str(out), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert doc["controller"] == {"type": OWN, "a": 1.0, "s0": 4.0, "k": 0.2}
    rng = np.random.default_rng(np.random.SeedSequence(0))
    p0 = np.tile([-2.8, 1.2, 0.0], (40, 1))
    roll = simulate(World(), Smoothed(), p0, 8.0, 0.05, rng, sigma=0.05, record=False)
    s = World().stimulus.value(roll.final_poses[:, 0], roll.final_poses[:, 1])
    assert doc["results"][0]["successes"] == int(np.sum(s >= 3.3))
    capsys.readouterr()


def test_a_weights_file_of_ones_own(tmp_path, capsys):
    """A controller file with the class's path as its type is read back as it."""
    f = tmp_path / "mine.json"
    f.write_text(json.dumps({"type": OWN, "a": 0.7, "k": 0.5}))
    assert load_controller(f) == Smoothed(a=0.7, k=0.5)
    args = ["evaluate", "--weights", str(f), "--sigma", "0.05", "--vehicles", "10"]
    assert main([*args, "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["controller"]["a"] == 0.7


def test_render_compares_it_with_the_naive_line(tmp_path, capsys):
    out = tmp_path / "cmp.gif"
    args = ["render", "paper/fig5", "--compare", f"naive,{OWN}", "--out", str(out)]
    assert main([*args, "--vehicles", "4", "--duration", "1", "--quiet"]) == 0
    assert out.is_file() and out.stat().st_size > 1000
    capsys.readouterr()


def test_a_scenario_table_names_it_with_its_arguments(tmp_path, capsys):
    """``type = "tests.vehicles:Smoothed"`` and its constructor's keywords in
    ``[controllers.mine]``; the table's rows beside the naive line's."""
    sc = tmp_path / "mine.toml"
    sc.write_text(
        "name = 'mine'\n"
        "[controllers.mine]\ntype = 'tests.vehicles:Smoothed'\na = 0.6\nk = 0.3\n"
        "[experiment]\nkind = 'table2'\nsigmas = [0.05]\ncontrollers = ['naive', 'mine']\n"
        "trials = 20\ntrials_large = 40\ndurations = [4.0]\n"
    )
    out = tmp_path / "out"
    assert main(["run", str(sc), "--out", str(out), "--quiet"]) == 0
    data = json.loads((out / "results.json").read_text())
    assert set(data["data"]["evaluations"]) == {"naive@4s", "mine@4s"}
    capsys.readouterr()


def test_train_runs_cmaes_on_its_theta(tmp_path, capsys):
    """Three CMA-ES generations over (a, s0) in its bounds; the trained file is the
    class with new parameters, read back by the registry, and a resume of the finished
    run rewrites it unchanged."""
    out = tmp_path / "run"
    args = ["train", "train/sigma_0.1_cmaes", "--controller", OWN, "--optimizer", "cmaes"]
    assert main([*args, "--iterations", "3", "--episodes", "16", "--out", str(out)]) == 0
    trained = load_controller(out / "controller.json")
    assert isinstance(trained, Smoothed) and trained.k == 0.2
    assert (trained.a, trained.s0) != (1.0, 4.0)
    assert 0.05 <= trained.a <= 5.0 and 2.0 <= trained.s0 <= 6.0
    header = (out / "history.csv").read_text().splitlines()[0]
    assert header.endswith("theta0,theta1")
    assert main(["train", "--out", str(out), "--resume", "--quiet"]) == 0
    assert load_controller(out / "controller.json") == trained
    capsys.readouterr()

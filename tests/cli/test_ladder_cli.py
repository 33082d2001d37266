"""The ladder classes on the command line (issue 24): train a rung, evaluate it and the
seeker, refuse what does not fit, creating nothing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bvphys.cli import main

TINY = """
format_version = 1
name = "tiny_ladder"
[vehicle]
v_max = 4.0
[noise]
sigma = 0.1
[ladder]
generations = 2
population = 4
episodes = 8
[experiment]
kind = "ladder"
sigmas = [0.1]
"""


def test_train_a_rung_then_evaluate_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sc = tmp_path / "s.toml"
    sc.write_text(TINY)
    out = tmp_path / "run"
    assert main(["train", str(sc), "--rung", "steer2", "--out", str(out), "--seed", "1"]) == 0
    ctrl = json.loads((out / "controller.json").read_text())
    assert ctrl["type"] == "steer" and "speed_tau" in ctrl and ctrl["filter"]["tau"] > 0
    assert (out / "history.csv").read_text().count("\n") == 3  # header + 2 generations
    capsys.readouterr()
    args = ["evaluate", "--sigma", "0.1", "--vehicles", "20", "--scenario", str(sc)]
    assert main([*args, "--controller", "steer", "--weights", str(out / "controller.json")]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["controller"]["type"] == "steer"
    assert main([*args, "--controller", "bayes"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["controller"]["type"] == "bayes" and doc["results"][0]["trajectories"] == 20


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--rung", "steer", "--preset", "paper"], "drop --preset"),
        (["--rung", "steer", "--resume"], "drop --resume"),
        (["--rung", "memory"], "invalid choice"),
    ],
)
def test_bad_rung_options_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    sc = tmp_path / "s.toml"
    sc.write_text(TINY)
    assert main(["train", str(sc), "--out", str(tmp_path / "o"), *extra]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_evaluate_steer_needs_weights(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--controller", "steer", "--sigma", "0.1"]) == 2
    assert "needs a weights file (--weights" in capsys.readouterr().err


def test_a_scenario_holds_the_seeker_and_refuses_a_steer_without_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sc = tmp_path / "s.toml"
    body = """
format_version = 1
name = "seeker_table"
[vehicle]
v_max = 4.0
[controllers.seeker]
type = "bayes"
[experiment]
kind = "table2"
sigmas = [0.1]
trials = 10
trials_large = 20
durations = [8.0]
controllers = ["naive", "seeker"]
"""
    sc.write_text(body)
    out = tmp_path / "o"
    assert main(["run", str(sc), "--out", str(out), "--quiet"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert any("seeker" in t["title"] for t in doc["tables"])
    sc.write_text(body.replace('type = "bayes"', 'type = "steer"'))
    assert main(["run", str(sc), "--out", str(tmp_path / "p")]) == 2
    assert "needs file" in capsys.readouterr().err
    assert not (tmp_path / "p").exists()


def test_render_compares_the_naive_line_with_the_seeker(tmp_path: Path) -> None:
    out = tmp_path / "c.gif"
    args = ["render", "paper/fig5", "--compare", "naive,bayes", "--duration", "0.5"]
    assert main([*args, "--out", str(out)]) == 0
    assert out.stat().st_size > 1000


def test_a_ladder_file_is_the_whole_vehicle_it_was_trained_as(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 33: a rung trained on the ladder's body (wheels clipped to v_max = 4)
    carries that body in its file: the plain ``bvphys evaluate`` (the default world, no
    top speed) drives it on v_max = 4, giving the ladder world's figure to the count. The
    planted twin: the same file without its ``v_max`` runs unclipped and gives another
    figure (the old bug: 63% instead of 97%). A world that contradicts the file's body
    is refused with one line."""
    import numpy as np

    from bvphys.analysis.evaluate import evaluate
    from bvphys.io.controllers import load_controller
    from bvphys.io.scenario import parse_scenario

    sc = tmp_path / "s.toml"
    sc.write_text(TINY)
    out = tmp_path / "run"
    assert main(["train", str(sc), "--rung", "trend", "--out", str(out), "--seed", "2"]) == 0
    doc = json.loads((out / "controller.json").read_text())
    assert doc["v_max"] == 4.0
    capsys.readouterr()
    args = ["evaluate", "--sigma", "0.2", "--vehicles", "300", "--start", "-2.8", "1.2", "0"]
    assert main([*args, "--weights", str(out / "controller.json"), "--quiet"]) == 0
    plain = json.loads(capsys.readouterr().out)["results"][0]
    ladder_world = parse_scenario({"vehicle": {"v_max": 4.0}}).world
    rng = np.random.default_rng(np.random.SeedSequence(0))
    kw = dict(start=(-2.8, 1.2, 0.0), trajectories=300, rng=rng)
    want = evaluate(ladder_world, load_controller(out / "controller.json"), [0.2], **kw)[0]
    assert plain["successes"] == want.successes
    bare = tmp_path / "bare.json"
    bare.write_text(json.dumps({k: v for k, v in doc.items() if k != "v_max"}))
    assert main([*args, "--weights", str(bare), "--quiet"]) == 0
    unclipped = json.loads(capsys.readouterr().out)["results"][0]
    assert unclipped["mean_final_pose"] != plain["mean_final_pose"]
    fast = tmp_path / "fast.toml"
    fast.write_text('name = "fast"\n[vehicle]\nv_max = 5.0\n')
    code = main([*args, "--weights", str(out / "controller.json"), "--scenario", str(fast)])
    assert code == 2
    err = capsys.readouterr().err
    assert "made for a body with vehicle.v_max = 4" in err and err.count("\n") == 1


def test_render_compares_three_with_their_own_files(tmp_path: Path) -> None:
    """Issue 36: ``--compare trend,recurrent,bayes`` with each kind's own file
    (``KIND=FILE``): three panels, each controller the file's (the recurrent file's
    weights, not the designed start)."""
    from bvphys.cli.showing import compared
    from bvphys.model.recurrent import RecurrentController, theta_size

    theta = tuple(0.01 * i for i in range(theta_size(4, 2)))
    rec = tmp_path / "student.json"
    rec.write_text(json.dumps(RecurrentController(weights=theta).to_json()))
    names, files = compared(f"naive, recurrent={rec} ,bayes")
    assert names == ["naive", "recurrent", "bayes"] and files == [None, rec, None]
    from bvphys.cli.parser import build_parser
    from bvphys.cli.showing import setup_from
    from bvphys.io.scenario import load_scenario

    ns = build_parser().parse_args(
        ["view", "paper/fig5", "--compare", f"naive,recurrent={rec},bayes"]
    )
    panels = setup_from(ns, load_scenario("paper/fig5"), 0, tmp_path).panels
    assert [p.controller.name for p in panels] == ["naive", "recurrent", "bayes"]
    assert panels[1].controller.weights == theta
    out = tmp_path / "three.gif"
    args = ["render", "paper/fig5", "--compare", f"naive,recurrent={rec},bayes"]
    assert main([*args, "--duration", "0.5", "--out", str(out)]) == 0
    assert out.stat().st_size > 1000


def test_train_the_recurrent_rung(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--rung recurrent`` (issue 36): CMA-ES on the ladder's recipe, every candidate of
    a generation in one run (the stacked batch); the file is the recurrent vehicle on
    the ladder's body, not its designed start; a ladder that names the class runs it."""
    from bvphys.model.recurrent import RecurrentController

    sc = tmp_path / "s.toml"
    sc.write_text(TINY)
    out = tmp_path / "rec"
    assert main(["train", str(sc), "--rung", "recurrent", "--out", str(out), "--seed", "1"]) == 0
    ctrl = json.loads((out / "controller.json").read_text())
    assert ctrl["type"] == "recurrent" and ctrl["v_max"] == 4.0
    assert ctrl["weights"] != list(RecurrentController.start())
    assert (out / "history.csv").read_text().count("\n") == 3
    capsys.readouterr()
    named = TINY.replace("[ladder]", '[ladder]\nclasses = ["naive", "trend", "recurrent"]')
    named = named.replace("episodes = 8", "episodes = 8\nseeds = 1\nbodies_trajectories = 0")
    sc.write_text(named)
    assert main(["run", str(sc), "--out", str(tmp_path / "lad"), "--quiet"]) == 0
    res = json.loads((tmp_path / "lad" / "results.json").read_text())
    assert "recurrent" in json.dumps(res)

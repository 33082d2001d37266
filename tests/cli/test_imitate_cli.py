"""``bvphys imitate`` (issue 36's third recipe): a small run writes its controller and
history inside --out, which ``evaluate`` then drives; bad options are refused with one
line, creating nothing. Needs torch (the ``rl`` extra)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

pytest.importorskip("torch")

from bvphys.cli import main  # noqa: E402

SMALL = ["--rounds", "2", "--episodes", "6", "--steps", "3", "--batch", "6", "--grid", "21"]


def test_imitate_then_evaluate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    args = ["imitate", "--sigma", "0.1", "--duration", "1", *SMALL, "--out", str(out)]
    assert main([*args, "--seed", "2", "--quiet"]) == 0
    ctrl = json.loads((out / "controller.json").read_text())
    assert ctrl["type"] == "recurrent" and ctrl["hidden"] == 8 and "feedback" not in ctrl
    assert ctrl["meta"] == {
        "sigma": 0.1,
        "seed": 2,
        "meta": {"teacher": "bayes", "recipe": "dagger"},
    }
    rows = list(csv.DictReader((out / "history.csv").open()))
    assert [r["round"] for r in rows] == ["1", "2"] and float(rows[0]["teacher_share"]) == 1.0
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
        "controller.json",
        "history.csv",
        "manifest.json",  # the run directory's digests and owner (bvphys.io.rundir)
        "run.json",
    ]
    capsys.readouterr()
    ev = ["evaluate", "--weights", str(out / "controller.json"), "--sigma", "0.1"]
    assert main([*ev, "--vehicles", "10", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["controller"]["type"] == "recurrent"


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--rounds", "0"], "--rounds must be >= 1, got 0"),
        (["--sigma", "-1"], "--sigma"),
        (["--grid", "1"], "bayes grid must be an integer in 2..1001, got 1"),
        (["--duration", "0"], "imitation duration must be a positive number, got 0.0"),
        (["no/such/scenario"], "no/such/scenario"),
    ],
)
def test_bad_imitation_options_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    assert main(["imitate", "--out", str(tmp_path / "o"), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.startswith("bvphys: error: ") and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_imitate_with_feedback_writes_a_feedback_student(tmp_path: Path) -> None:
    out = tmp_path / "fed"
    args = ["imitate", "--duration", "1", *SMALL, "--feedback", "--out", str(out), "--quiet"]
    assert main(args) == 0
    ctrl = json.loads((out / "controller.json").read_text())
    assert ctrl["feedback"] is True and ctrl["meta"]["sigma"] == 0.0  # paper/ladder's sigma

"""The command line: outputs, and one-line errors with exit code 2 for bad input."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from bvphys.cli import main
from bvphys.model.world import World


def run_cli(*args, cwd=None):
    """Run ``python -m bvphys`` in a subprocess; returns (code, stdout, stderr)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.run(
        [sys.executable, "-m", "bvphys", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=300,
    )
    return p.returncode, p.stdout, p.stderr


def test_evaluate_json(tmp_path, capsys):
    out = tmp_path / "e.json"
    code = main(
        [
            "evaluate",
            "--controller",
            "naive",
            "--sigma",
            "0",
            "0.05",
            "--vehicles",
            "50",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0
    doc = json.loads(out.read_text())
    assert json.loads(capsys.readouterr().out) == doc
    assert [r["sigma"] for r in doc["results"]] == [0.0, 0.05]
    for key in (
        "stimulus_at_mean_final_position",
        "mean_final_stimulus",
        "success_rate",
        "success_ci95",
        "mean_final_pose",
        "lost_fraction",
    ):
        assert key in doc["results"][0]


def test_evaluate_with_weights_file(tmp_path):
    from bvphys.io.files import write_json
    from bvphys.model.controllers import RBFController

    w = tmp_path / "c.json"
    write_json(w, RBFController.fit_line().to_json())
    args = [
        "evaluate",
        "--controller",
        "rbf",
        "--weights",
        str(w),
        "--sigma",
        "0.1",
        "--vehicles",
        "20",
        "--out",
        str(tmp_path / "o.json"),
        "--quiet",
    ]
    code = main(args)
    assert code == 0
    doc = json.loads((tmp_path / "o.json").read_text())
    assert doc["controller"]["weights"] == RBFController.fit_line().to_json()["weights"]
    (row,) = doc["results"]
    # the same numbers as the library call with the CLI's seed (SeedSequence(0)), start
    # (-2.8, 0, 0), duration 8 and h 0.05
    from bvphys.analysis.evaluate import evaluate

    ref = evaluate(
        World(),
        RBFController.fit_line(),
        [0.1],
        start=(-2.8, 0.0, 0.0),
        trajectories=20,
        duration=8.0,
        h=0.05,
        rng=np.random.default_rng(np.random.SeedSequence(0)),
    )[0]
    assert row["success_rate"] == ref["success_rate"]
    assert row["mean_final_pose"] == ref["mean_final_pose"]


def test_evaluate_without_json_writes_nothing(tmp_path):
    code, out, err = run_cli(
        "evaluate", "--sigma", "0.05", "--vehicles", "10", "--quiet", cwd=tmp_path
    )
    assert code == 0, err
    assert json.loads(out)["results"][0]["trajectories"] == 10
    assert list(tmp_path.iterdir()) == []


def test_run_writes_results(tmp_path, capsys):
    sc = tmp_path / "t.toml"
    sc.write_text(
        '[experiment]\nkind = "table1"\nsigmas = [0.0, 0.1]\ntrajectories = 30\n'
        "durations = [2.0]\n[paper]\nnaive = [3.979, 2.415]\n"
    )
    code = main(["run", str(sc), "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 0
    doc = json.loads((tmp_path / "out" / "results.json").read_text())
    assert doc["tables"][0]["rows"][0][1] == 3.979
    assert doc["provenance"]["bvphys"] and doc["tables"][0]["id"].startswith("table-i")
    assert (tmp_path / "out" / "results.csv").exists()
    # issue 38: a summary, not the tables (those with --tables); it says where the numbers are
    printed = capsys.readouterr().out.splitlines()
    assert len(printed) <= 40 and not any("---" in line for line in printed)
    assert printed[0] == "bvphys run t (seed 0): 1 table"
    assert str(tmp_path / "out" / "results.csv") in printed[-1]
    again = ["run", str(sc), "--out", str(tmp_path / "out"), "--resume", "--tables", "--quiet"]
    assert main(again) == 0
    assert any("---" in line for line in capsys.readouterr().out.splitlines())


BAD = [
    (["run", "nonexistent.toml"], "scenario file not found"),
    (["evaluate", "--sigma", "-0.1"], "--sigma must be >= 0"),
    (["evaluate", "--sigma", "0.1", "--start", "1", "2"], "--start: expected 3 arguments"),
    (["evaluate", "--sigma", "0.1", "--start", "a", "b", "c"], "invalid float value"),
    (["evaluate", "--sigma", "0.1", "--dt", "0"], "--dt must be > 0"),
    (
        ["evaluate", "--controller", "rbf", "--weights", "missing.json", "--sigma", "0.1"],
        "not found",
    ),
    (["evaluate", "--sigma", "0.1", "--bogus"], "unrecognized arguments"),
    (["evaluate"], "required: --sigma"),
]


@pytest.mark.parametrize("args, fragment", BAD)
def test_bad_input_one_line_exit_2(tmp_path, args, fragment):
    code, out, err = run_cli(*args, cwd=tmp_path)
    assert code == 2
    assert fragment in err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing written


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("bogus_key = 1\n", "unknown key 'bogus_key'"),
        ("[noise]\nsigma = -0.5\n", "noise.sigma must be >= 0"),
        ("[sim]\nh = -0.05\n", "sim.h must be a positive"),
        ("format_version = 7\n", "newer than this bvphys"),
        ('[[obstacles]]\ntype = "circle"\ncentre = [0, 0]\nradius = 0\n', "degenerate circle"),
        ("[physics]\nmass = -1.0\n", "physics.mass must be a positive"),
        (
            '[sim]\nbackend = "physics"\n[[obstacles]]\ntype = "circle"\ncentre = [-2.8, 0]\n'
            'radius = 0.3\n[experiment]\nkind = "table1"\nsigmas = [0.0]\ntrajectories = 2\n'
            "durations = [1.0]\n",
            "inside an obstacle",
        ),
    ],
)
def test_bad_scenario_one_line_exit_2(tmp_path, text, fragment):
    sc = tmp_path / "bad.toml"
    sc.write_text(text)
    code, out, err = run_cli("run", str(sc), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert code == 2
    assert fragment in err and "bad.toml" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_unwritable_output_directory(tmp_path):
    if os.geteuid() == 0:
        target = "/proc/bvphys-not-writable"  # even root cannot create files in /proc
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        target = str(ro / "out")
    code, out, err = run_cli("run", "paper/table1_naive", "--out", target, cwd=tmp_path)
    assert code == 2
    assert "not writable" in err
    assert len(err.strip().splitlines()) == 1


def test_bench_prints_rates(capsys, tmp_path, monkeypatch):
    import bvphys.experiments.speed as speed

    # the layout is under test, not the rates: 100x less work per timed run, 2 repeats
    monkeypatch.setattr(speed, "WORK", speed.WORK // 100)
    monkeypatch.setattr(speed, "REPEATS", 2)
    js = tmp_path / "bench.json"
    assert main(["bench", "--batch", "200", "--threads", "2", "--quiet", "--out", str(js)]) == 0
    rows = json.loads(js.read_text())["rows"]  # --json on every command that measures
    assert [(r["backend"], r["batch"]) for r in rows] == [("kinematic", 200), ("sde", 200)]
    out = capsys.readouterr().out.splitlines()
    for backend in ("kinematic", "sde"):
        at = out.index(f"{backend}:")
        assert out[at + 1].split()[:2] == ["B", "ceiling"]
        values = [float(v) for v in out[at + 2].split()]
        assert values[0] == 200 and len(values) == 10 and all(v > 0 for v in values)


def test_list_names_every_builtin_scenario_and_controller(capsys):
    """Issue 26: no command listed the built-in scenarios."""
    from bvphys.io.controllers import KINDS
    from bvphys.io.scenario import builtin_names

    assert main(["list"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    for name in builtin_names():
        assert any(ln.split()[:1] == [name] for ln in lines), name
    for kind in KINDS:
        assert any(ln.split()[:1] == [kind] for ln in lines), kind
    assert main(["list", "controllers"]) == 0
    assert "paper/table1" not in capsys.readouterr().out


def test_baseline_takes_several_sigmas(tmp_path):
    js = tmp_path / "b.json"
    argv = ["baseline", "--sigma", "0.05", "0.1", "--a", "0.5", "1.0", "--duration", "8"]
    assert main([*argv, "--vehicles", "50", "--table2-vehicles", "50", "--out", str(js)]) == 0
    res = json.loads(js.read_text())["results"]
    assert [r["sigma"] for r in res] == [0.05, 0.1] and all(len(r["rows"]) == 2 for r in res)


def test_every_option_of_every_command_has_help():
    """Issue 26: many options had no help text or default shown."""
    import argparse

    from bvphys.cli.parser import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = [
        f"{name} {'/'.join(act.option_strings) or act.dest}"
        for name, p in sub.choices.items()
        for act in p._actions
        if not isinstance(act, argparse._HelpAction) and not (act.help or "").strip()
    ]
    assert not missing, missing

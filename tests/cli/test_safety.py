"""Nothing lost, nothing escapes (issue 34): each case the issue lists, on the command
line. Every one of them failed on c02481f (main before the issue): it wrote outside
--out, replaced another run or a device, printed a traceback, or accepted the work."""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path

import pytest

from bvphys.cli import main

TINY = "[experiment]\nkind = 'table1'\nsigmas = [0.0]\ntrajectories = 10\ndurations = [1.0]\n"


def _one_line(capsys: pytest.CaptureFixture[str], fragment: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("bvphys: error: "), err
    assert fragment in err, err
    assert "Traceback" not in err
    return err


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.mark.parametrize("name", ["../../somewhere", "/tmp/absolute", "", "..", "a/b"])
def test_a_scenario_name_is_a_name(tmp_path, capsys, monkeypatch, name):
    """c02481f used ``name`` as a path: it wrote results/NAME outside the output."""
    sc = tmp_path / "s.toml"
    sc.write_text(f"name = {json.dumps(name)}\n" + TINY)
    before = _tree(tmp_path)
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(sc), "--quiet"]) == 2
    _one_line(capsys, "plain name")
    assert _tree(tmp_path) == before


def test_a_run_never_replaces_another(tmp_path, capsys):
    """c02481f: a second run on one --out replaced the first's results, exit 0."""
    out = tmp_path / "out"
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text("name = 'a'\n" + TINY)
    b.write_text("name = 'b'\n" + TINY)
    assert main(["run", str(a), "--out", str(out), "--quiet"]) == 0
    first = (out / "results.json").read_text()
    capsys.readouterr()
    assert main(["run", str(b), "--out", str(out), "--quiet"]) == 2
    _one_line(capsys, "holds another run")
    assert main(["run", str(a), "--out", str(out), "--quiet"]) == 2
    _one_line(capsys, "--resume")
    assert (out / "results.json").read_text() == first
    assert main(["run", str(a), "--out", str(out), "--resume", "--quiet"]) == 0


def test_a_training_of_other_settings_is_not_replaced(tmp_path):
    """c02481f: a training scenario named after an existing run directory replaced that
    run's checkpoint, controller and history (exit 0)."""
    from bvphys.errors import BvphysError
    from bvphys.io.scenario import parse_scenario
    from bvphys.learn.trainer import train_or_load

    out = tmp_path / "controllers" / "mine"
    kw = {"iterations": 2, "episodes": 8}
    first = parse_scenario({"name": "mine", "noise": {"sigma": 0.05}})
    train_or_load(first, out, 1, "quick", **kw)
    checkpoint = (out / "checkpoint.json").read_bytes()
    other = parse_scenario({"name": "mine", "noise": {"sigma": 0.1}})
    with pytest.raises(BvphysError, match="training of other settings"):
        train_or_load(other, out, 1, "quick", **kw)
    assert (out / "checkpoint.json").read_bytes() == checkpoint


def test_a_device_is_not_replaced(tmp_path, capsys):
    """c02481f replaced ``--json /dev/full`` (as root) with a JSON file, exit 0 (run on
    that code as root, this test replaces the machine's /dev/full: restore it with
    ``mknod -m 666 /dev/full c 1 7``)."""
    if not Path("/dev/full").is_char_device():
        pytest.skip("/dev/full is not a device on this machine")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for target in ("/dev/full", str(fifo)):
        args = ["evaluate", "--sigma", "0.1", "--vehicles", "5", "--out", target]
        assert main(args) == 2
        _one_line(capsys, "not a regular file")
    assert Path("/dev/full").exists() and not Path("/dev/full").is_file()


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (b"\xff\xfe\x00b\x00a\x00d", "not UTF-8"),
        ("[" * 200_000 + "]" * 200_000, "nests too deeply"),
        (b"\x89PNG\r\n\x1a\n\x00\x00", "not UTF-8"),
    ],
)
def test_a_file_that_is_no_text_is_one_line(tmp_path, capsys, content, fragment):
    """c02481f: UnicodeDecodeError or RecursionError tracebacks (exit 1)."""
    f = tmp_path / "x.json"
    f.write_bytes(content if isinstance(content, bytes) else content.encode())
    for args in (
        ["evaluate", "--weights", str(f), "--sigma", "0.1"],
        ["train", "--out", str(tmp_path), "--resume"],
    ):
        if args[0] == "train":
            (tmp_path / "checkpoint.json").write_bytes(f.read_bytes())
        assert main(args) == 2
        _one_line(capsys, fragment)
    sc = tmp_path / "s.toml"
    sc.write_bytes(f.read_bytes())
    assert main(["run", str(sc)]) == 2
    _one_line(capsys, "")


def test_inputs_that_are_not_regular_files_are_refused_before_reading(tmp_path, capsys):
    """c02481f read ``--weights /dev/zero`` until MemoryError and blocked for ever on a
    FIFO named as a controller file."""
    fifo = tmp_path / "ctrl.json"
    os.mkfifo(fifo)
    for weights in ("/dev/zero", str(fifo)):
        assert main(["evaluate", "--weights", weights, "--sigma", "0.1"]) == 2
        _one_line(capsys, "not a regular file")
    sc = tmp_path / "s.toml"
    sc.write_text(
        "[controllers.x]\ntype = 'rbf'\nfile = '/dev/zero'\n"
        + TINY.replace("trajectories = 10", "trajectories = 10\ncontrollers = ['x']")
    )
    assert main(["run", str(sc), "--out", str(tmp_path / "o")]) == 2
    _one_line(capsys, "not a regular file")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (
            ["evaluate", "--controller", "bayes", "--sigma", "0.1", "--vehicles", "1000000"],
            "GiB of memory",
        ),
        (
            [
                "evaluate",
                "--sigma",
                *["0.1"] * 10,
                "--vehicles",
                "100000",
                "--duration",
                "100000",
            ],
            "vehicle-steps",
        ),
        (
            ["render", "paper/fig5", "--out", "{tmp}/r.gif", "--size", "100000x100000"],
            "--size must be between",
        ),
        (
            [
                "render",
                "paper/fig5",
                "--out",
                "{tmp}/r.gif",
                "--duration",
                "100000",
                "--every",
                "1",
                "--size",
                "8000x8000",
            ],
            "GiB of memory",
        ),
        (
            ["train", "train/sigma_0.08", "--iterations", "1000000000000", "--out", "{tmp}/t"],
            "iterations must be at most",
        ),
        (["sweep", "paper/fig2", "--scheduler", "not a url", "--out", "{tmp}/s"], "Dask"),
    ],
)
def test_work_nobody_means_is_refused_up_front(tmp_path, capsys, args, fragment):
    """c02481f started allocating 14.9 GiB for a seeker of 1001^2 cells, tried 224 GiB for
    10,000 sigmas x 1e6 trajectories, held 2e6 frames, accepted 1e12 iterations and
    tracebacked on a bad scheduler address."""
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    before = _tree(tmp_path)
    assert main(args) == 2
    _one_line(capsys, fragment)
    assert _tree(tmp_path) == before


def test_the_work_limit_is_passed_on_purpose(tmp_path, capsys, monkeypatch):
    """Past the vehicle-step limit with --allow-large (here the limit is lowered to 1e4
    so that the run stays small)."""
    import bvphys.io.budget as budget

    monkeypatch.setattr(budget, "MAX_VEHICLE_STEPS", 1e4)
    args = ["evaluate", "--sigma", "0.1", "--vehicles", "1000", "--duration", "1"]
    assert main(args) == 2
    _one_line(capsys, "--allow-large")
    assert main([*args, "--allow-large"]) == 0
    monkeypatch.setenv("BVPHYS_ALLOW_LARGE", "1")
    assert main(args) == 0


@pytest.mark.parametrize(
    "table", ["[physics]\nsubsteps = 1000000000000\n", "[physics]\nradius = 1e300\n"]
)
def test_physics_bounds(tmp_path, capsys, table):
    sc = tmp_path / "s.toml"
    sc.write_text(table + TINY)
    assert main(["run", str(sc), "--out", str(tmp_path / "o")]) == 2
    _one_line(capsys, "physics.")


def test_a_full_disk_is_one_line_and_leaves_no_empty_output(tmp_path, capsys, monkeypatch):
    """c02481f: OSError [Errno 28] tracebacks in run, evaluate --json and render, and an
    empty --out left behind."""
    real = os.fsync

    def full(fd):  # type: ignore[no-untyped-def]
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    sc = tmp_path / "s.toml"
    sc.write_text("name = 's'\n" + TINY)
    out = tmp_path / "out"
    assert main(["run", str(sc), "--out", str(out), "--quiet"]) == 1
    _one_line(capsys, "No space left on device")
    assert not out.exists()
    js = tmp_path / "e.json"
    assert main(["evaluate", "--sigma", "0.1", "--vehicles", "5", "--out", str(js)]) == 1
    _one_line(capsys, "No space left on device")
    assert not js.exists()
    gif = tmp_path / "r.gif"
    args = ["render", "paper/fig5", "--out", str(gif), "--vehicles", "2", "--duration", "0.5"]
    assert main([*args, "--quiet"]) == 1
    _one_line(capsys, "No space left on device")
    assert not gif.exists() and not list(tmp_path.glob(".*.tmp"))
    monkeypatch.setattr(os, "fsync", real)


def test_a_bad_sweep_result_is_run_again_and_never_kept(tmp_path, capsys):
    """c02481f: one run's result.json holding ``{}`` gave ``KeyError: 'sigma'``, and
    sweep.json was rewritten with the bad entry, so every rerun failed."""
    sc = tmp_path / "sw.toml"
    sc.write_text(
        "name = 'sw'\n[training]\npreset = 'quick'\niterations = 2\nepisodes = 8\n"
        "[experiment]\nkind = 'sweep'\nsigmas = [0.05]\nruns = 2\n"
    )
    out = tmp_path / "out"
    args = ["sweep", str(sc), "--out", str(out), "--workers", "1", "--quiet"]
    assert main(args) == 0
    bad = next(out.rglob("result.json"))
    bad.write_text("{}")
    assert main([*args, "--resume"]) == 0
    doc = json.loads((out / "sweep.json").read_text())
    assert len(doc["results"]) == 2 and all("sigma" in r for r in doc["results"])
    assert json.loads(bad.read_text())["sigma"] == 0.05

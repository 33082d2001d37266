"""Resume after any kill: `bvphys train` killed with SIGKILL at three random points ends
bit-identical to an uninterrupted run; a half-trained run is continued by
`train_or_load` (the branch `run`, `reproduce` and `sweep` use); a truncated or edited
checkpoint is refused with a clear line, never silently restarted from zero."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bvphys.cli import main
from bvphys.errors import BvphysError
from bvphys.io.scenario import parse_scenario
from bvphys.learn.trainer import Trainer, train_or_load

TRAIN_TOML = """
[noise]
sigma = 0.05
[training]
iterations = 240
episodes = 48
checkpoint_every = 1
[training.spsa]
perturbations = 4
"""
QUICK = {"iterations": 8, "episodes": 16, "spsa": {"perturbations": 2}, "checkpoint_every": 2}


def _k(ck: Path) -> int:
    try:
        return int(json.loads(ck.read_text())["k"])
    except (OSError, ValueError, KeyError):
        return 0


def _train_cmd(sc: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "bvphys", "train", str(sc), "--seed", "5", "--quiet", *extra]


def test_sigkill_at_three_random_points_then_resume_is_bit_identical(tmp_path: Path) -> None:
    sc = tmp_path / "t.toml"
    sc.write_text(TRAIN_TOML)
    ref = tmp_path / "ref"
    assert main(["train", str(sc), "--out", str(ref), "--seed", "5", "--quiet"]) == 0
    run = tmp_path / "run"
    ck = run / "checkpoint.json"
    # three kill points (iterations reached), drawn at random, seed stated
    targets = sorted(np.random.default_rng(2026).choice(np.arange(5, 200), 3, replace=False))
    killed = []
    for i, target in enumerate(targets):
        extra = ("--out", str(run)) if i == 0 else ("--out", str(run), "--resume")
        proc = subprocess.Popen(_train_cmd(sc, *extra))
        deadline = time.time() + 240
        while proc.poll() is None and _k(ck) < target and time.time() < deadline:
            time.sleep(0.002)
        assert proc.poll() is None, "the run ended before its kill point"
        os.kill(proc.pid, signal.SIGKILL)  # anywhere: mid-iteration or mid-write
        proc.wait()
        killed.append(_k(ck))
    assert not (run / "controller.json").exists()
    assert all(0 < k < 240 for k in killed) and killed == sorted(killed)
    assert subprocess.run(_train_cmd(sc, "--out", str(run), "--resume")).returncode == 0
    a = json.loads((run / "controller.json").read_text())
    b = json.loads((ref / "controller.json").read_text())
    assert a["weights"] == b["weights"]
    assert (run / "history.csv").read_text() == (ref / "history.csv").read_text()


def _interrupt_at(monkeypatch: pytest.MonkeyPatch, k_stop: int) -> None:
    real = Trainer.iteration

    def interrupted(self: Trainer, state) -> None:  # type: ignore[no-untyped-def]
        if state.k == k_stop:
            raise KeyboardInterrupt
        real(self, state)

    monkeypatch.setattr(Trainer, "iteration", interrupted)


def test_train_or_load_continues_a_half_trained_run(tmp_path: Path, monkeypatch) -> None:
    sc = parse_scenario({"noise": {"sigma": 0.05}, "training": QUICK})
    full = train_or_load(sc, tmp_path / "full", seed=3)
    with monkeypatch.context() as mp:
        _interrupt_at(mp, 5)
        with pytest.raises(KeyboardInterrupt):
            train_or_load(sc, tmp_path / "half", seed=3)
    assert _k(tmp_path / "half" / "checkpoint.json") == 4
    again = train_or_load(sc, tmp_path / "half", seed=3)
    assert again.weights == full.weights
    # a finished run is reused: no iteration runs
    with monkeypatch.context() as mp:
        _interrupt_at(mp, 0)
        mp.setattr(Trainer, "iteration", lambda self, state: pytest.fail("re-trained"))
        assert train_or_load(sc, tmp_path / "half", seed=3).weights == full.weights


def _inline(v: object) -> str:
    """A TOML value: a dict as an inline table."""
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {x}" for k, x in v.items()) + " }"
    return str(v)


def test_bvphys_run_reuses_a_half_trained_controller(tmp_path: Path, monkeypatch) -> None:
    """`bvphys run` of a train experiment goes through train_or_load: an interrupted run
    in its output directory is continued, to the uninterrupted run's weights."""
    toml = tmp_path / "train_exp.toml"
    toml.write_text(
        '[experiment]\nkind = "train"\nsigmas = [0.05]\ntrajectories = 20\n'
        "trials_large = 20\ndurations = [8.0]\n[noise]\nsigma = 0.05\n[training]\n"
        + "".join(f"{k} = {_inline(v)}\n" for k, v in QUICK.items())
    )
    assert main(["run", str(toml), "--out", str(tmp_path / "ref"), "--quiet"]) == 0
    with monkeypatch.context() as mp:
        _interrupt_at(mp, 3)
        # the CLI turns the interrupt into exit code 130
        assert main(["run", str(toml), "--out", str(tmp_path / "half"), "--quiet"]) == 130
    assert 0 < _k(tmp_path / "half" / "checkpoint.json") < QUICK["iterations"]
    assert main(["run", str(toml), "--out", str(tmp_path / "half"), "--resume", "--quiet"]) == 0
    ref = json.loads((tmp_path / "ref" / "results.json").read_text())
    half = json.loads((tmp_path / "half" / "results.json").read_text())
    assert half["data"]["controller"] == ref["data"]["controller"]
    assert half["tables"] == ref["tables"]


@pytest.mark.parametrize(
    ("edit", "fragment"),
    [
        (lambda t: t[: len(t) // 2], "not valid JSON"),  # truncated
        (lambda t: "", "not valid JSON"),  # empty
        (lambda t: t.replace('"k": 4', '"k": 5'), "corrupt"),  # k without its history
        (lambda t: t.replace('"phi": [', '"phi": [NaN, '), "corrupt"),  # a NaN, a weight more
        (lambda t: t.replace('"format": 1', '"format": 2'), "upgrade bvphys"),  # newer format
        (lambda t: "[1, 2, 3]", "not a bvphys training checkpoint"),
    ],
)
def test_a_damaged_checkpoint_is_refused(tmp_path: Path, monkeypatch, edit, fragment) -> None:
    sc = parse_scenario({"noise": {"sigma": 0.05}, "training": QUICK})
    out = tmp_path / "run"
    with monkeypatch.context() as mp:
        _interrupt_at(mp, 5)
        with pytest.raises(KeyboardInterrupt):
            train_or_load(sc, out, seed=3)
    ck = out / "checkpoint.json"
    text = ck.read_text()
    ck.write_text(edit(text))
    assert ck.read_text() != text
    with pytest.raises(BvphysError, match=fragment):
        train_or_load(sc, out, seed=3)
    with pytest.raises(BvphysError, match=fragment):
        Trainer(sc, sc.training, 3, out).load()
    assert ck.read_text() == edit(text)  # left as it was, not restarted over


def test_resume_dir_alone_continues_with_the_checkpoints_own_options(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 26: ``bvphys train --resume DIR`` refused unless every option of the original
    run was typed again. The checkpoint records the scenario, settings and seed: the run
    resumed from it alone (the scenario file deleted, even) ends bit-identical to the
    uninterrupted one; an option that differs from the run's is refused."""
    sc = tmp_path / "t.toml"
    sc.write_text(TRAIN_TOML)
    opts = ["--iterations", "8", "--episodes", "16", "--seed", "5", "--quiet"]
    ref = tmp_path / "ref"
    assert main(["train", str(sc), "--out", str(ref), *opts]) == 0
    run = tmp_path / "run"
    with monkeypatch.context() as mp:
        _interrupt_at(mp, 3)
        assert main(["train", str(sc), "--out", str(run), *opts]) == 130  # interrupted
    assert _k(run / "checkpoint.json") == 3
    sc.unlink()  # the checkpoint alone must be enough
    capsys.readouterr()
    assert main(["train", "--out", str(run), "--resume", "--iterations", "9"]) == 2
    err = capsys.readouterr().err
    assert "--iterations 9 (the run has 8)" in err and len(err.strip().splitlines()) == 1
    assert main(["train", "--out", str(run), "--resume", "--seed", "6"]) == 2
    assert "--seed 6 (the run has 5)" in capsys.readouterr().err
    assert main(["train", "--out", str(run), "--resume", "--seed", "5", "--quiet"]) == 0
    a = json.loads((run / "controller.json").read_text())
    b = json.loads((ref / "controller.json").read_text())
    assert a["weights"] == b["weights"]
    assert (run / "history.csv").read_text() == (ref / "history.csv").read_text()
    assert main(["train"]) == 2
    assert "or --out DIR --resume" in capsys.readouterr().err


@pytest.mark.parametrize("optimizer", ["spsa", "cmaes"])
def test_checkpoint_text_is_the_plain_encoding_of_the_state(
    tmp_path: Path, monkeypatch, optimizer
) -> None:
    """The checkpoint splices in its history encoded row by row (each row once per run):
    at every checkpoint the file is byte for byte ``json.dumps`` of the whole state, and a
    resumed run (whose cache starts empty) writes the same bytes as the uninterrupted one."""
    training = dict(QUICK, checkpoint_every=1, optimizer=optimizer)
    if optimizer == "cmaes":
        training = {k: v for k, v in training.items() if k != "spsa"}
        training["cmaes"] = {"population": 4}
    sc = parse_scenario({"noise": {"sigma": 0.05}, "training": training})
    trainer = Trainer(sc, sc.training_for(None), 3, tmp_path / "a")
    seen: list[str] = []
    save = Trainer.save

    def checked(self: Trainer, state) -> None:  # noqa: ANN001 - the trainer's own state
        save(self, state)
        text = (self.out / "checkpoint.json").read_text()
        data = json.loads(text)
        assert data["history"] == json.loads(json.dumps(state.history))
        assert len(data["history"]) == state.k
        whole = {**data, "history": state.history}
        assert text == json.dumps(whole) + "\n"
        seen.append(text)

    monkeypatch.setattr(Trainer, "save", checked)
    trainer.run()
    assert len(seen) == QUICK["iterations"] + 1
    # resumed from the checkpoint at k = 4: the cache is rebuilt, the bytes are the same
    again = Trainer(sc, sc.training_for(None), 3, tmp_path / "b")
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "checkpoint.json").write_text(seen[4])
    seen.clear()
    again.run(resume=True)
    assert seen[-1] == (tmp_path / "a" / "checkpoint.json").read_text()

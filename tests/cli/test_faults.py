"""Injected faults (issue 34): an ``OSError`` at every write bvphys makes, and a corrupt
file at every site bvphys reads, on the command line.

Writes: every file bvphys writes is synced (``os.fsync``) and renamed into place
(``os.replace``), and a single file's temporary comes from ``tempfile.mkstemp``; a
successful command's calls of these are counted, then the command is run again with the
k-th call failing (EIO), for every k, once (a transient fault) and from k on (the disk
gone). Each time: one line, exit 1, no temporary left anywhere but those a commit
journal still names, the output directory either absent or holding one verified set;
and the next start finishes with results bit-identical to an undisturbed run.

Reads: each file a command reads from a run directory or the user (checkpoint, run
record, commit journal, controller file, sweep result) is replaced by each of a set of
corruptions (empty, truncated, not UTF-8, other JSON types, each top-level value swapped
for values of other types). Each time: exit 0 or 2, never a traceback or an internal
error, one line on 2, the corrupt file itself left as it was (bvphys never deletes what
it cannot read), and nothing moved into or out of the run from elsewhere.

Deterministic: the points are enumerated, not drawn; no false alarms. The default run
swaps each value of a checkpoint and a sweep result for one other type (they retrain on
each), ``pytest -m slow`` for all of them.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from bvphys.cli import main
from bvphys.io.rundir import JOURNAL, MANIFEST, OWNER, stale_temporaries, verify

TABLE = (
    "name = 'f'\n[experiment]\nkind = 'table1'\nsigmas = [0.0, 0.1]\ntrajectories = 10\n"
    "durations = [1.0]\n"
)
TRAIN = "name = 't'\n[training]\npreset = 'quick'\niterations = 3\nepisodes = 8\n"


class _Faults:
    """Counts the write primitives' calls; fails the ``at``-th (and, with ``stay``,
    every later one) with EIO."""

    def __init__(self, at: int | None = None, stay: bool = False) -> None:
        self.calls, self.at, self.stay = 0, at, stay

    def wrap(self, fn: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any, **kwargs: Any) -> Any:
            self.calls += 1
            if self.at is not None and (
                self.calls == self.at or (self.stay and self.calls > self.at)
            ):
                raise OSError(errno.EIO, os.strerror(errno.EIO))
            return fn(*args, **kwargs)

        return call


@pytest.fixture
def faults(monkeypatch: pytest.MonkeyPatch) -> Iterator[Callable[..., _Faults]]:
    def install(at: int | None = None, stay: bool = False) -> _Faults:
        f = _Faults(at, stay)
        monkeypatch.setattr(os, "fsync", f.wrap(os.fsync))
        monkeypatch.setattr(os, "replace", f.wrap(os.replace))
        monkeypatch.setattr(tempfile, "mkstemp", f.wrap(tempfile.mkstemp))
        return f

    yield install
    monkeypatch.undo()


def _one_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("bvphys: error: "), err
    assert "Traceback" not in err and "internal error" not in err, err
    return err


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != ".bvphys.lock"
    }


def _pending(out: Path) -> set[Path]:
    """The temporaries a commit journal names: a commit past its commit point that the
    disk stopped; they stay for the next start to roll forward, the others never do."""
    if not (out / JOURNAL).is_file():
        return set()
    entries = json.loads((out / JOURNAL).read_text())["files"]
    return {out / item["tmp"] for item in entries.values() if (out / item["tmp"]).is_file()}


def _reference(tmp, monkeypatch, faults, command, scenario):
    """``(scenario file, reference output, n)``: an undisturbed ``command`` on
    ``scenario`` in ``tmp``, with the ``n`` write calls it made counted (the working
    directory ``tmp`` again after, the counters removed)."""
    monkeypatch.chdir(tmp)
    sc = tmp / f"{command}.toml"
    sc.write_text(scenario)
    ref = tmp / "ref"
    counter = faults()
    assert main([command, str(sc), "--out", str(ref), "--quiet"]) == 0
    monkeypatch.undo()
    monkeypatch.chdir(tmp)
    return sc, ref, counter.calls


@pytest.mark.parametrize("stay", [False, True], ids=["once", "from-then-on"])
def test_every_write_of_a_run_fails_cleanly(tmp_path, capsys, monkeypatch, faults, stay):
    sc, ref, n = _reference(tmp_path, monkeypatch, faults, "run", TABLE)
    expected = _files(ref)
    assert n >= 10 and MANIFEST in expected  # run.json, the results, the journal, ...
    for k in range(1, n + 1):
        out = tmp_path / f"out{k}"
        faults(k, stay)
        code = main(["run", str(sc), "--out", str(out), "--quiet"])
        monkeypatch.undo()
        monkeypatch.chdir(tmp_path)
        if code == 0:  # a fault in a call whose failure cannot matter (none so far)
            pytest.fail(f"write {k} of {n} failed and the run said it succeeded")
        assert code == 1, k  # the disk failed: the environment, not the input
        assert "Input/output error" in _one_line(capsys), k
        assert set(stale_temporaries(tmp_path)) == _pending(out), k
        if out.exists() and (out / MANIFEST).exists():
            verify(out)  # the whole new set: the fault came after the commit point
        again = ["run", str(sc), "--out", str(out), "--quiet"]
        if out.exists():
            again.append("--resume")
        assert main(again) == 0, (k, capsys.readouterr().err)
        verify(out)
        assert not stale_temporaries(tmp_path) and not (out / JOURNAL).exists(), k
        got = _files(out)
        assert got.keys() == expected.keys(), k
        for name in expected:
            if name not in (OWNER, MANIFEST):
                assert got[name] == expected[name], (k, name)


def test_every_write_of_a_training_fails_cleanly(tmp_path, capsys, monkeypatch, faults):
    sc, ref, n = _reference(tmp_path, monkeypatch, faults, "train", TRAIN)
    controller = (ref / "controller.json").read_bytes()
    for k in range(1, n + 1):
        out = tmp_path / f"out{k}"
        faults(k, stay=True)
        code = main(["train", str(sc), "--out", str(out), "--quiet"])
        monkeypatch.undo()
        monkeypatch.chdir(tmp_path)
        assert code == 1, k  # the disk failed: the environment, not the input
        assert "Input/output error" in _one_line(capsys), k
        assert not stale_temporaries(tmp_path), k
        ckpt = (out / "checkpoint.json").exists()
        again = ["train", "--out", str(out), "--resume"] if ckpt else None
        again = again or ["train", str(sc), "--out", str(out)]
        assert main([*again, "--quiet"]) == 0, (k, capsys.readouterr().err)
        assert (out / "controller.json").read_bytes() == controller, k


# -- reads ------------------------------------------------------------------------------
OTHER_TYPES: tuple[Any, ...] = (None, "x", [], {}, -1, 1e308, True)


def _corruptions(good: bytes, full: bool = True) -> Iterator[tuple[str, bytes]]:
    """Corrupt versions of the JSON file ``good``: every top-level value swapped for
    each of :data:`OTHER_TYPES` (``full``), or for one of them in turn."""
    yield "empty", b""
    yield "truncated", good[: len(good) // 2]
    yield "not UTF-8", b"\xff\xfe" + good
    yield "nested", b"[" * 100_000 + b"]" * 100_000
    for other in ("[]", "5", "null", '"text"'):
        yield other, other.encode()
    doc = json.loads(good)
    if isinstance(doc, dict):
        for i, key in enumerate(doc):
            others = [v for v in OTHER_TYPES if type(v) is not type(doc[key])]
            for value in others if full else others[i % len(others) :][:1]:
                yield f"{key}={value!r}", json.dumps(doc | {key: value}).encode()


def _check_read(
    capsys: pytest.CaptureFixture[str],
    site: Path,
    argv: list[str],
    good: bytes,
    full: bool = True,
) -> None:
    for what, bad in _corruptions(good, full):
        site.write_bytes(bad)
        code = main([*argv, "--quiet"])
        err = capsys.readouterr().err
        assert code in (0, 2), (what, code, err)
        assert "Traceback" not in err and "internal error" not in err, (what, err)
        if code == 2:
            assert err.count("\n") == 1 and err.startswith("bvphys: error: "), (what, err)
            assert site.read_bytes() == bad, what  # never deleted, never rewritten
        site.write_bytes(good)


FULL = [pytest.param(False, id="some"), pytest.param(True, id="all", marks=pytest.mark.slow)]


@pytest.mark.parametrize("full", FULL)
def test_a_corrupt_checkpoint_is_one_line(tmp_path, capsys, monkeypatch, full):
    monkeypatch.chdir(tmp_path)
    sc = tmp_path / "t.toml"
    sc.write_text(TRAIN)
    out = tmp_path / "out"
    assert main(["train", str(sc), "--out", str(out), "--quiet"]) == 0
    site = out / "checkpoint.json"
    _check_read(capsys, site, ["train", "--out", str(out), "--resume"], site.read_bytes(), full)


def test_a_corrupt_run_record_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sc = tmp_path / "s.toml"
    sc.write_text(TABLE)
    out = tmp_path / "out"
    argv = ["run", str(sc), "--out", str(out)]
    assert main([*argv, "--quiet"]) == 0
    site = out / OWNER
    _check_read(capsys, site, [*argv, "--resume"], site.read_bytes())


def test_a_corrupt_controller_file_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sc = tmp_path / "t.toml"
    sc.write_text(TRAIN)
    assert main(["train", str(sc), "--out", str(tmp_path / "c"), "--quiet"]) == 0
    site = tmp_path / "c" / "controller.json"
    argv = ["evaluate", "--weights", str(site), "--sigma", "0.1", "--vehicles", "4"]
    _check_read(capsys, site, argv, site.read_bytes())


@pytest.mark.parametrize("full", FULL)
def test_a_corrupt_sweep_result_is_run_again(tmp_path, capsys, monkeypatch, full):
    monkeypatch.chdir(tmp_path)
    sc = tmp_path / "sw.toml"
    sc.write_text(
        "name = 'sw'\n[training]\npreset = 'quick'\niterations = 2\nepisodes = 8\n"
        "[experiment]\nkind = 'sweep'\nsigmas = [0.05]\nruns = 1\n"
    )
    out = tmp_path / "out"
    argv = ["sweep", str(sc), "--out", str(out), "--workers", "1", "--quiet"]
    assert main(argv) == 0
    site = next(out.rglob("result.json"))
    good = site.read_bytes()
    summary = (out / "sweep.json").read_bytes()
    for what, bad in _corruptions(good, full):
        if what == "equilibrium=None":
            continue  # a valid result: a run whose training found no equilibrium
        site.write_bytes(bad)
        assert main([*argv, "--resume"]) == 0, what
        err = capsys.readouterr().err
        assert "Traceback" not in err and "warning" in err, (what, err)
        assert site.read_bytes() == good, what  # run again: the same result
        assert (out / "sweep.json").read_bytes() == summary, what


def test_a_corrupt_journal_never_moves_files_from_elsewhere(tmp_path, capsys, monkeypatch):
    """A commit journal is written atomically, so a torn one is never bvphys's: it is
    dropped (the old set stays), and one naming files outside the run moves nothing."""
    monkeypatch.chdir(tmp_path)
    sc = tmp_path / "s.toml"
    sc.write_text(TABLE)
    out = tmp_path / "out"
    argv = ["run", str(sc), "--out", str(out), "--quiet"]
    assert main(argv) == 0
    results = out / "results.json"
    outside = tmp_path / "precious.json"
    outside.write_bytes(results.read_bytes())
    sha = hashlib.sha256(outside.read_bytes()).hexdigest()
    good = json.dumps({"files": {"results.json": {"tmp": "results.json", "sha256": sha}}})
    escapes = [
        {"files": {"results.json": {"tmp": "../precious.json", "sha256": sha}}},
        {"files": {"results.json": {"tmp": str(outside), "sha256": sha}}},
        {"files": {"../moved.json": {"tmp": "results.json", "sha256": sha}}},
        {"files": {"results.json": 5}},
        {"files": {"results.json": {"tmp": 5, "sha256": None}}},
        {"files": {"results.json": {}}},
        {"files": []},
    ]
    cases = [
        *_corruptions(good.encode()),
        *((json.dumps(e), json.dumps(e).encode()) for e in escapes),
    ]
    for what, bad in cases:
        (out / JOURNAL).write_bytes(bad)
        code = main([*argv, "--resume"])
        err = capsys.readouterr().err
        assert code in (0, 2), (what, err)
        assert "Traceback" not in err and "internal error" not in err, (what, err)
        assert outside.is_file() and not (tmp_path / "moved.json").exists(), what
        if code == 0:
            verify(out)
            assert not (out / JOURNAL).exists(), what

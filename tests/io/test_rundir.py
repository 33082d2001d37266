"""The run directory (issue 34): confined paths, plain names, one run per directory, one
writer, results committed as one unit, stale temporaries removed, nothing left by a
failed start. Each test names what c02481f (main before the issue) did instead."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from bvphys.errors import BvphysError
from bvphys.io import rundir
from bvphys.io.files import atomic_open, confined, read_json, write_json
from bvphys.io.rundir import MANIFEST, RunDir, check_name, recover, verify

OWNER = {"command": "run", "scenario": "s", "seed": 0}


def test_names_are_plain_names() -> None:
    """c02481f used a scenario's name as a path unchecked: ``../../somewhere``, an
    absolute name and ``""`` wrote outside the output directory or into its parent."""
    for good in ("table1", "sigma_0.08", "a-b.c"):
        assert check_name(good) == good
    for bad in ("", ".", "..", "../x", "/etc", "a/b", "a b", "ä", None, 3):
        with pytest.raises(BvphysError, match="plain name"):
            check_name(bad)


def test_confinement_follows_links(tmp_path: Path) -> None:
    root = tmp_path / "out"
    root.mkdir()
    (root / "sub").mkdir()
    assert confined(root, root / "sub" / "f.json") == root / "sub" / "f.json"
    for escape in (root / ".." / "x", tmp_path / "elsewhere", Path("/tmp/x")):
        with pytest.raises(BvphysError, match="outside"):
            confined(root, escape)
    (root / "link").symlink_to(tmp_path)  # a link inside that points outside
    with pytest.raises(BvphysError, match="outside"):
        confined(root, root / "link" / "f.json")


def test_a_run_writes_only_inside_its_directory(tmp_path: Path) -> None:
    """Inside a run every write is checked (``atomic_open``); outside it, not."""
    with RunDir(tmp_path / "out", OWNER):
        write_json(tmp_path / "out" / "ok.json", {})
        with pytest.raises(BvphysError, match="outside"):
            write_json(tmp_path / "stray.json", {})
    assert not (tmp_path / "stray.json").exists()
    write_json(tmp_path / "free.json", {})  # no run in progress: the caller's file


def test_only_regular_files_are_replaced(tmp_path: Path) -> None:
    """c02481f's ``atomic_open`` ended in ``os.replace`` whatever the target was: as root,
    ``--json /dev/full`` replaced the device node with a JSON file."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    (tmp_path / "dir").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "target")
    for target in (fifo, tmp_path / "dir", tmp_path / "link"):
        with pytest.raises(BvphysError, match="not a regular file"):
            with atomic_open(target) as fh:
                fh.write("x")
    assert fifo.exists() and not fifo.is_file()
    assert not (tmp_path / "target").exists()


def test_one_run_per_directory(tmp_path: Path) -> None:
    """Another run is refused; the same run only with resume; a directory of other files
    is refused. c02481f: two runs on one --out both exited 0, the last writer winning."""
    out = tmp_path / "out"
    with RunDir(out, OWNER) as rd:
        rd.commit({"results.json": "{}"})
    with pytest.raises(BvphysError, match="already holds this run's results; run the same"):
        RunDir(out, OWNER).__enter__()
    with pytest.raises(BvphysError, match="holds another run"):
        RunDir(out, OWNER | {"seed": 1}, resume=True).__enter__()
    with RunDir(out, OWNER, resume=True) as rd:
        rd.commit({"results.json": '{"again": 1}'})
    assert json.loads((out / "results.json").read_text()) == {"again": 1}
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(BvphysError, match="not empty and holds no bvphys run"):
        RunDir(other, OWNER).__enter__()
    with pytest.raises(BvphysError, match="no run to resume"):
        RunDir(tmp_path / "new", OWNER, resume=True).__enter__()
    assert not (tmp_path / "new").exists()


def test_a_second_writer_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with RunDir(out, OWNER):
        with pytest.raises(BvphysError, match="another bvphys run is writing"):
            RunDir(out, OWNER, resume=True).__enter__()
    with RunDir(out, OWNER, resume=True):  # the lock went with the first
        pass


def test_a_failed_start_leaves_nothing(tmp_path: Path) -> None:
    """A run that fails before it produced anything removes the directory it made (and
    the parents it made); c02481f left an empty --out behind on a full disk."""
    out = tmp_path / "a" / "b" / "out"
    with pytest.raises(RuntimeError):
        with RunDir(out, OWNER):
            raise RuntimeError("disk full")
    assert not (tmp_path / "a").exists()
    keep = tmp_path / "keep"
    with pytest.raises(RuntimeError):
        with RunDir(keep, OWNER):
            (keep / "checkpoint.json").write_text("{}")  # something of value
            raise RuntimeError("killed")
    assert (keep / "checkpoint.json").is_file()


def _crash_after(n_renames: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """Make the ``n_renames``-th ``os.replace`` of the commit raise (a kill there)."""
    real = os.replace
    calls = {"n": 0}

    def replace(a, b):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        if calls["n"] == n_renames:
            raise KeyboardInterrupt("killed")
        return real(a, b)

    monkeypatch.setattr(rundir.os, "replace", replace)


@pytest.mark.parametrize("crash_at", [1, 2, 3, 4, 5])
def test_results_are_one_unit_whenever_the_run_dies(
    tmp_path: Path, crash_at: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A commit killed at each of its renames (the journal's, each result's, the
    manifest's) leaves, after the next start's recovery, the old set or the new set,
    never a mix, and no temporary. c02481f: a kill between the two renames left
    ``results.json`` of one seed beside ``results.csv`` of another."""
    out = tmp_path / "out"
    old = {"results.json": '{"seed": 1}', "results.csv": "seed,1\n"}
    new = {"results.json": '{"seed": 2}', "results.csv": "seed,2\n"}
    with RunDir(out, OWNER) as rd:
        rd.commit(old)
    with monkeypatch.context() as m:
        _crash_after(crash_at, m)
        with pytest.raises(KeyboardInterrupt):
            with RunDir(out, OWNER, resume=True) as rd:
                rd.commit(new)
    recover(out)
    got = {name: (out / name).read_text() for name in old}
    assert got in (old, new), got
    assert verify(out).keys() == old.keys()
    assert not list(out.rglob("*.tmp"))


def test_a_changed_result_fails_the_manifest(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with RunDir(out, OWNER) as rd:
        rd.commit({"results.json": "{}"})
    verify(out)
    (out / "results.json").write_text('{"edited": true}')
    with pytest.raises(BvphysError, match="does not match"):
        verify(out)
    assert read_json(out / MANIFEST, "results manifest")["files"]


def test_stale_temporaries_are_removed_at_the_next_start(tmp_path: Path) -> None:
    """c02481f left ``.checkpoint.json.*.tmp`` and ``.history.pdf.*.tmp`` after a kill,
    even after a successful resume."""
    out = tmp_path / "out"
    with RunDir(out, OWNER):
        pass
    for name in (".checkpoint.json.ab12cd.tmp", "figures/.history.pdf.x9y8.tmp"):
        (out / name).parent.mkdir(exist_ok=True)
        (out / name).write_text("half")
    (out / "user.tmp").write_text("not ours")  # not bvphys's pattern: kept
    with RunDir(out, OWNER, resume=True):
        pass
    assert not list(out.rglob(".*.tmp")) and (out / "user.tmp").is_file()

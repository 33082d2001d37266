"""Atomic writes keep the user's umask (issue 26: results were written 0600, unreadable
to collaborators and Dask workers on a shared file system)."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from bvphys.cli import main
from bvphys.io.files import atomic_open, write_json


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_files_get_the_mode_open_would_give(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        write_json(tmp_path / "a.json", {"x": 1})
        with atomic_open(tmp_path / "b.bin", "wb") as fh:
            fh.write(b"1")
        with open(tmp_path / "plain", "w") as fh:  # the reference: what open gives
            fh.write("1")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "plain") == mode
    assert _mode(tmp_path / "a.json") == mode and _mode(tmp_path / "b.bin") == mode


def test_a_failed_write_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError), atomic_open(tmp_path / "c.json") as fh:
        fh.write("half")
        raise RuntimeError("killed")
    assert list(tmp_path.iterdir()) == []


def test_a_runs_outputs_are_readable_by_others(tmp_path):
    old = os.umask(0o022)
    try:
        out = tmp_path / "run"
        assert main(["run", "paper/table2_naive", "--out", str(out), "--quiet"]) == 0
    finally:
        os.umask(old)
    files = [p for p in out.rglob("*") if p.is_file()]
    assert files and all(_mode(p) == 0o644 for p in files), {
        str(p.relative_to(out)): oct(_mode(p)) for p in files
    }

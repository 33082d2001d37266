"""The kernels compiled once, up front, with one line saying so (issue 38)."""

from __future__ import annotations

from pathlib import Path

import pytest

from bvphys.sim import warm


def test_compiled_once_then_at_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("BVPHYS_CACHE", str(tmp_path))
    calls: list[tuple[str, ...]] = []
    monkeypatch.setattr(warm, "compile_all", lambda parts: calls.append(parts))
    said: list[str] = []
    assert warm.ensure_compiled(said.append) is not None
    assert calls == [warm.PARTS] and len(said) == 2 and "compiling" in said[0]
    assert warm.marker().is_file()
    assert warm.ensure_compiled(said.append) is None  # the marker: nothing to do
    assert calls == [warm.PARTS] and len(said) == 2
    assert warm.ensure_compiled(said.append, ("sde",)) is not None  # another part, its own
    assert calls[-1] == ("sde",) and "sde backend" in said[2]


def test_a_lost_cache_is_compiled_again(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Planted twin of the marker: a numba cache deleted after it was written (fewer
    index files than it recorded) makes the next call compile again."""
    monkeypatch.setenv("BVPHYS_CACHE", str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    calls: list[tuple[str, ...]] = []
    monkeypatch.setattr(warm, "compile_all", lambda parts: calls.append(parts))
    warm.ensure_compiled(None)
    recorded = warm._recorded(warm.marker())
    monkeypatch.setattr(warm, "_cached", lambda: recorded - 1)
    assert warm.ensure_compiled(None) is not None and len(calls) == 2

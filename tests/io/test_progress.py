"""Progress when stderr is not a terminal: periodic lines, none when quiet (issue 38)."""

from __future__ import annotations

import pytest

from bvphys.io import progress


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> list[float]:
    now = [0.0]
    monkeypatch.setattr("time.monotonic", lambda: now[0])
    return now


def _run(clock: list[float], n: int, step: float) -> list[int]:
    out = []
    for i in progress.bar(range(n), "work", total=n):
        out.append(i)
        clock[0] += step
    return out


def test_piped_progress_prints_a_line_every_period(
    clock: list[float], capsys: pytest.CaptureFixture[str]
) -> None:
    progress.set_quiet(False)
    assert _run(clock, 10, progress.EVERY / 2) == list(range(10))  # every item passes
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 4  # 10 items of half a period: a line after items 2, 4, 6, 8
    assert lines[0].startswith("work: 2/10 (20%), 15 s, about 60 s left")


def test_quiet_progress_prints_nothing(
    clock: list[float], capsys: pytest.CaptureFixture[str]
) -> None:
    progress.set_quiet(True)
    try:
        _run(clock, 10, progress.EVERY)
    finally:
        progress.set_quiet(False)
    assert capsys.readouterr().err == ""

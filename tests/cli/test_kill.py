"""Fault injection (issue 34): commands killed with SIGKILL at random points, then run
again. Whatever the point, nothing is lost: the results are the old set or the new set,
never a mix (the manifest verifies), no temporary is left after the next start, the run
resumes, and a sweep's workers die with it.

Each trial kills after a delay drawn from a seeded generator (seed 34), so the points
differ between trials and the suite is reproducible in what it asks; the default run
kills each command ``KILLS`` times, ``pytest -m slow`` 10 times.
"""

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

from bvphys.io.rundir import MANIFEST, OWNER, stale_temporaries, verify

KILLS = 2
TABLE = (
    "name = 'k'\n[experiment]\nkind = 'table2'\nsigmas = [0.05, 0.1]\ntrials = 50\n"
    "trials_large = 2000\ndurations = [8.0, 20.0]\n"
)
SWEEP = (
    "name = 'ks'\n[training]\npreset = 'quick'\niterations = 60\nepisodes = 40\n"
    "[experiment]\nkind = 'sweep'\nsigmas = [0.05, 0.1]\nruns = 2\n"
)


def _cli(*args: str, cwd: Path) -> subprocess.Popen[bytes]:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, "-m", "bvphys", *args, "--quiet"]
    return subprocess.Popen(cmd, cwd=cwd, env=env, stderr=subprocess.PIPE)


def _kill_after(p: subprocess.Popen[bytes], delay: float) -> None:
    try:
        p.wait(timeout=delay)
    except subprocess.TimeoutExpired:
        p.send_signal(signal.SIGKILL)
        p.wait()


def _finish(*args: str, cwd: Path) -> None:
    p = _cli(*args, cwd=cwd)
    _, err = p.communicate(timeout=600)
    assert p.returncode == 0, err.decode()


def _delays(n: int, low: float, high: float) -> list[float]:
    return list(np.random.default_rng(34).uniform(low, high, n))


def _consistent(out: Path) -> None:
    """A run directory after a kill and the next start: one set, verified, no temps."""
    assert (out / MANIFEST).is_file()
    verify(out)
    assert not stale_temporaries(out)


@pytest.mark.parametrize("delay", _delays(KILLS, 0.3, 6.0))
def test_a_killed_run_resumes_with_one_set_of_results(tmp_path: Path, delay: float) -> None:
    (tmp_path / "s.toml").write_text(TABLE)
    out = tmp_path / "out"
    _finish("run", "s.toml", "--out", "out", cwd=tmp_path)  # the old set
    old = (out / "results.json").read_bytes()
    _kill_after(_cli("run", "s.toml", "--out", "out", "--resume", cwd=tmp_path), delay)
    got = (out / "results.json").read_bytes()
    assert got == old  # the same run, the same numbers: old and new sets are equal
    _finish("run", "s.toml", "--out", "out", "--resume", cwd=tmp_path)
    _consistent(out)


@pytest.mark.parametrize("delay", _delays(KILLS, 0.3, 4.0))
def test_a_killed_first_run_leaves_a_directory_that_resumes(tmp_path: Path, delay: float):
    (tmp_path / "s.toml").write_text(TABLE)
    out = tmp_path / "out"
    _kill_after(_cli("run", "s.toml", "--out", "out", cwd=tmp_path), delay)
    if (out / OWNER).is_file():
        _finish("run", "s.toml", "--out", "out", "--resume", cwd=tmp_path)
    else:
        _finish("run", "s.toml", "--out", "out", cwd=tmp_path)
    _consistent(out)


@pytest.mark.parametrize("delay", _delays(KILLS, 1.0, 8.0))
def test_a_killed_training_resumes_and_leaves_no_temporaries(tmp_path: Path, delay: float):
    args = ("train", "train/sigma_0.08", "--preset", "quick", "--iterations", "40")
    _kill_after(_cli(*args, "--out", "t", cwd=tmp_path), delay)
    out = tmp_path / "t"
    if (out / "checkpoint.json").is_file():
        _finish("train", "--out", "t", "--resume", cwd=tmp_path)
    else:
        _finish(*args, "--out", "t2", cwd=tmp_path)
        out = tmp_path / "t2"
    assert (out / "controller.json").is_file() and not stale_temporaries(out)


def _children(pid: int) -> list[int]:
    """The live processes whose parent is ``pid`` (Linux /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2 :].split()
            if int(fields[1]) == pid and fields[0] != "Z":
                out.append(int(d.name))
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_a_killed_sweep_takes_its_workers_with_it_and_resumes(tmp_path: Path) -> None:
    """c02481f: killing a sweep's main process left its workers running (re-parented,
    ~180 MB each), still training queued runs a minute later."""
    (tmp_path / "sw.toml").write_text(SWEEP)
    p = _cli("sweep", "sw.toml", "--out", "out", "--workers", "2", cwd=tmp_path)
    workers: list[int] = []
    deadline = time.time() + 120
    while time.time() < deadline and len(workers) < 2 and p.poll() is None:
        workers = _children(p.pid)
        time.sleep(0.2)
    assert workers, "the sweep started no workers"
    time.sleep(1.0)
    p.send_signal(signal.SIGKILL)
    p.wait()
    deadline = time.time() + 20
    alive = workers
    while alive and time.time() < deadline:
        alive = [w for w in workers if Path(f"/proc/{w}").exists() and _state(w) != "Z"]
        time.sleep(0.2)
    assert not alive, f"workers {alive} outlived their sweep"
    _finish("sweep", "sw.toml", "--out", "out", "--workers", "2", "--resume", cwd=tmp_path)
    _consistent(tmp_path / "out")


def _state(pid: int) -> str:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return "Z"
    return stat[stat.rindex(")") + 2]


@pytest.mark.parametrize("delay", _delays(KILLS, 0.5, 4.0))
def test_a_killed_render_leaves_the_old_file_or_the_new_one(tmp_path: Path, delay: float):
    args = ("render", "paper/fig5", "--out", "r.gif", "--vehicles", "5", "--size", "160x120")
    _finish(*args, "--duration", "2", cwd=tmp_path)
    old = (tmp_path / "r.gif").read_bytes()
    _kill_after(_cli(*args, "--duration", "8", cwd=tmp_path), delay)
    got = (tmp_path / "r.gif").read_bytes()
    assert got[:6] == b"GIF89a" and (got == old or len(got) > 1000)
    _finish(*args, "--duration", "1", cwd=tmp_path)  # the next start removes a dead one's temp
    assert not list(tmp_path.glob(".r.gif.*.tmp"))


def test_two_writers_at_once(tmp_path: Path) -> None:
    """A second command on a directory another is writing (a long training) is refused
    with one line (exit 2), leaves the first's run record as it was, and the first goes
    on."""
    args = ("train", "train/sigma_0.08", "--preset", "quick", "--iterations", "100000")
    first = _cli(*args, "--out", "t", cwd=tmp_path)
    ck = tmp_path / "t" / "checkpoint.json"
    deadline = time.monotonic() + 120
    while not ck.is_file() and time.monotonic() < deadline:
        time.sleep(0.05)
    try:
        assert first.poll() is None, "the first training ended"
        for argv, says in (
            (("train", "--out", "t", "--resume"), "another bvphys run is writing"),
            ((*args, "--out", "t"), "--resume"),
        ):
            record = (tmp_path / "t" / OWNER).read_bytes()
            second = _cli(*argv, cwd=tmp_path)
            _, err = second.communicate(timeout=120)
            lines = err.decode().splitlines()
            assert second.returncode == 2, lines
            assert len(lines) == 1 and says in lines[0], lines
            assert (tmp_path / "t" / OWNER).read_bytes() == record  # the first's, kept
            assert first.poll() is None
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    json.loads(ck.read_text())  # the first writer's checkpoint, whole


@pytest.mark.slow
@pytest.mark.parametrize("delay", _delays(10, 0.2, 8.0))
def test_many_kills_of_a_run(tmp_path: Path, delay: float) -> None:
    test_a_killed_first_run_leaves_a_directory_that_resumes(tmp_path, delay)

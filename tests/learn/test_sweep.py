"""Sweeps on local processes and on a Dask LocalCluster."""

import concurrent.futures as cf
import functools
import json
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from bvphys.cli import main
from bvphys.errors import BvphysError
from bvphys.learn.sweep import equilibrium_table, local_pool, make_executor, run_one, sweep

RAW = {"training": {"iterations": 3, "episodes": 8, "spsa": {"perturbations": 1}}}


def test_local_sweep_restart_skips_done_runs(tmp_path):
    with cf.ProcessPoolExecutor(2) as ex:
        s = sweep(RAW, [0.0, 0.05], 2, tmp_path, 1, ex)
    assert len(s["results"]) == 4 and not s["failed"]
    done = tmp_path / "runs" / "sigma_0.050" / "seed_01" / "result.json"
    stamp = done.stat().st_mtime_ns
    with cf.ProcessPoolExecutor(2) as ex:
        again = sweep(RAW, [0.0, 0.05], 2, tmp_path, 1, ex)
    assert done.stat().st_mtime_ns == stamp  # not re-run
    assert again["results"] == s["results"]
    rows = equilibrium_table(s)
    assert [r["runs"] for r in rows] == [2, 2]


def test_failing_run_is_retried_once_then_reported(tmp_path):
    """A run that fails every time (a bad key) is tried twice, then reported."""
    bad = {"training": {"iterations": 2, "episodes": 4, "bogus": 1}}
    with cf.ThreadPoolExecutor(2) as ex:
        s = sweep(bad, [0.0], 1, tmp_path, 1, ex)
    assert list(s["failed"]) == ["sigma_0.000/seed_00"]
    assert "bogus" in s["failed"]["sigma_0.000/seed_00"]
    assert json.loads((tmp_path / "sweep.json").read_text())["failed"]


def test_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        pool = make_executor(cluster.scheduler_address, None)
        try:
            s = sweep(RAW, [0.0, 0.05], 1, tmp_path, 2, pool)
        finally:
            pool.close()
    assert len(s["results"]) == 2 and not s["failed"]
    with cf.ThreadPoolExecutor(1) as local:
        ref = sweep(RAW, [0.0, 0.05], 1, tmp_path / "local", 2, local)
    assert [r["controller"] for r in s["results"]] == [r["controller"] for r in ref["results"]]


def test_unreachable_scheduler():
    with pytest.raises(BvphysError, match="cannot reach the Dask scheduler"):
        make_executor("tcp://127.0.0.1:9", None, timeout=2.0)


def test_a_refused_scheduler_is_refused_before_dask_waits(monkeypatch):
    """Nothing listens on port 9: the probe says so at once, without the Client (which
    would retry for the whole timeout)."""
    import distributed

    def never(*args, **kwargs):
        raise AssertionError("Client must not be reached")

    monkeypatch.setattr(distributed, "Client", never)
    with pytest.raises(BvphysError, match="cannot reach the Dask scheduler"):
        make_executor("tcp://127.0.0.1:9", None, timeout=60.0)
    with pytest.raises(BvphysError, match="cannot reach the Dask scheduler"):
        make_executor("127.0.0.1:9", None, timeout=60.0)  # Dask's scheme-less form


def test_sweep_cli_bad_scheduler(tmp_path, capsys, monkeypatch):
    # the CLI waits 10 s for a scheduler; 1 s here gives the same refusal
    import bvphys.learn.sweep as sweep_module

    monkeypatch.setattr(
        sweep_module, "make_executor", functools.partial(sweep_module.make_executor, timeout=1.0)
    )
    sc = tmp_path / "s.toml"
    sc.write_text('[experiment]\nkind = "fig2"\nsigmas = [0.0]\nruns = 1\n')
    code = main(
        [
            "sweep",
            str(sc),
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--out",
            str(tmp_path / "o"),
            "--quiet",
        ]
    )
    assert code == 2
    assert "cannot reach" in capsys.readouterr().err


# -- workers that die --------------------------------------------------------------
SLOW = {"training": {"iterations": 40, "episodes": 32, "spsa": {"perturbations": 2}}}


def _reference(tmp_path, raw, sigmas, runs, seed):
    with cf.ThreadPoolExecutor(1) as ex:
        return sweep(raw, sigmas, runs, tmp_path / "reference", seed, ex)


def _controllers(summary):
    return [(r["sigma"], r["index"], r["controller"]["weights"]) for r in summary["results"]]


def _wait_for_a_started_run(out, deadline_s=120.0):
    deadline = time.time() + deadline_s
    while time.time() < deadline:
        if list(out.glob("runs/*/*/checkpoint.json")):
            return
        time.sleep(0.01)
    raise AssertionError("no run started")


def test_local_worker_killed_mid_sweep_is_rebuilt_and_retried(tmp_path):
    """SIGKILL one worker of the local pool while runs are in flight: the pool is rebuilt,
    the lost runs run again, and every result equals the undisturbed sweep's."""
    sigmas, runs = [0.0, 0.05], 2
    pool = local_pool(2)
    box = {}
    t = threading.Thread(
        target=lambda: box.update(s=sweep(SLOW, sigmas, runs, tmp_path / "s", 4, pool))
    )
    t.start()
    _wait_for_a_started_run(tmp_path / "s")
    victims = [p for p in multiprocessing.active_children() if p.pid and p.is_alive()]
    assert victims, "no worker process to kill"
    os.kill(victims[0].pid, signal.SIGKILL)
    t.join(timeout=300)
    pool.close()
    assert not t.is_alive()
    s = box["s"]
    assert not s["failed"] and len(s["results"]) == 4
    assert _controllers(s) == _controllers(_reference(tmp_path, SLOW, sigmas, runs, 4))


def _exit_on_first_run(spec):
    """A run function that kills its worker for run sigma 0 / seed 0 (os._exit)."""
    if spec.sigma == 0.0 and spec.index == 0:
        os._exit(1)
    return run_one(spec)


def test_a_run_that_always_kills_its_worker_is_reported_and_the_rest_finish(tmp_path, monkeypatch):
    import bvphys.learn.sweep as sweep_mod

    monkeypatch.setattr(sweep_mod, "run_one", _exit_on_first_run)  # forked workers see it
    pool = local_pool(2)
    try:
        s = sweep(RAW, [0.0, 0.05], 2, tmp_path, 1, pool)
    finally:
        pool.close()
    assert list(s["failed"]) == ["sigma_0.000/seed_00"]
    assert "worker process died" in s["failed"]["sigma_0.000/seed_00"]
    assert len(s["results"]) == 3


def _fail_once(spec):
    """Raises the first time each run is tried (a marker file per run), then runs it."""
    mark = Path(spec.out).parent / (Path(spec.out).name + ".tried")
    if not mark.exists():
        mark.parent.mkdir(parents=True, exist_ok=True)
        mark.write_text("1")
        raise RuntimeError("transient failure")
    return run_one(spec)


def test_a_run_that_fails_once_is_retried_and_succeeds(tmp_path, monkeypatch):
    import bvphys.learn.sweep as sweep_mod

    monkeypatch.setattr(sweep_mod, "run_one", _fail_once)
    with cf.ThreadPoolExecutor(2) as ex:
        s = sweep(RAW, [0.0, 0.05], 1, tmp_path, 1, ex)
    assert not s["failed"] and len(s["results"]) == 2
    assert len(list(tmp_path.glob("runs/*/*.tried"))) == 2  # each did fail once


def test_dask_worker_killed_mid_sweep(tmp_path):
    """SIGKILL a worker process of a real `distributed` cluster on the loopback interface
    mid-sweep: Dask reschedules its task and the sweep ends with every result, equal to
    the undisturbed sweep's."""
    distributed = pytest.importorskip("distributed")
    sigmas, runs = [0.0, 0.05], 2
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        host="127.0.0.1",
    ) as cluster:
        pool = make_executor(cluster.scheduler_address, None)
        box = {}
        t = threading.Thread(
            target=lambda: box.update(s=sweep(SLOW, sigmas, runs, tmp_path / "s", 4, pool))
        )
        t.start()
        try:
            _wait_for_a_started_run(tmp_path / "s")
            pids = pool.client.run(os.getpid)
            os.kill(next(iter(pids.values())), signal.SIGKILL)
            t.join(timeout=300)
        finally:
            pool.close()
    assert not t.is_alive()
    s = box["s"]
    assert not s["failed"] and len(s["results"]) == 4
    assert _controllers(s) == _controllers(_reference(tmp_path, SLOW, sigmas, runs, 4))


def test_killed_sweep_restarts_to_the_same_results(tmp_path):
    """SIGKILL a whole `bvphys sweep` part-way, run the same command again: it finishes
    the missing runs (resuming their checkpoints) and matches an undisturbed sweep."""
    sc = tmp_path / "sw.toml"
    sc.write_text(
        '[experiment]\nkind = "fig2"\nsigmas = [0.0, 0.05]\nruns = 2\n'
        "[training]\niterations = 40\nepisodes = 32\ncheckpoint_every = 2\n"
        "[training.spsa]\nperturbations = 2\n"
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "bvphys", "sweep", str(sc), "--workers", "2", "--quiet"]
    proc = subprocess.Popen([*cmd, "--out", str(out)], start_new_session=True)
    _wait_for_a_started_run(out)
    deadline = time.time() + 120
    while time.time() < deadline and not list(out.glob("runs/*/*/result.json")):
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers
    proc.wait()
    assert not (out / "sweep.json").exists()
    assert (
        subprocess.run([*cmd, "--out", str(out), "--resume"], capture_output=True).returncode == 0
    )
    ref = tmp_path / "ref"
    assert subprocess.run([*cmd, "--out", str(ref)], capture_output=True).returncode == 0
    a = json.loads((out / "sweep.json").read_text())
    b = json.loads((ref / "sweep.json").read_text())
    assert _controllers(a) == _controllers(b) and not a["failed"]

"""Sweeps on local processes and on a Dask LocalCluster."""

import concurrent.futures as cf
import json

import pytest

from bvphys.cli import main
from bvphys.errors import BvphysError
from bvphys.learn.sweep import equilibrium_table, make_executor, sweep

RAW = {"training": {"iterations": 3, "episodes": 8, "perturbations": 1}}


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
        ex, client = make_executor(cluster.scheduler_address, None)
        try:
            s = sweep(RAW, [0.0, 0.05], 1, tmp_path, 2, ex)
        finally:
            client.close()
    assert len(s["results"]) == 2 and not s["failed"]
    with cf.ThreadPoolExecutor(1) as local:
        ref = sweep(RAW, [0.0, 0.05], 1, tmp_path / "local", 2, local)
    assert [r["controller"] for r in s["results"]] == [r["controller"] for r in ref["results"]]


def test_unreachable_scheduler():
    with pytest.raises(BvphysError, match="cannot reach the Dask scheduler"):
        make_executor("tcp://127.0.0.1:9", None, timeout=2.0)


def test_sweep_cli_bad_scheduler(tmp_path, capsys):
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

"""The frontier experiment: its verdict arithmetic, its claim, a reduced run end to end."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from bvphys.experiments import run_experiment
from bvphys.experiments.claims import frontier_attainable
from bvphys.experiments.common import RunContext
from bvphys.experiments.frontier import VERDICT_Z, verdicts
from bvphys.io.scenario import load_scenario
from tests.viz.test_plots import check_png


def _points(sigma, s8, s20):
    return [{"sigma": sigma, "success@8": a, "success@20": b} for a, b in zip(s8, s20)]


def test_verdicts_use_the_best_point_and_the_combined_error() -> None:
    n = 4000
    pts = _points(0.1, [0.70, 0.79, 0.60], [0.90, 0.30, 0.85])
    (row,) = verdicts(pts, {0.1: 88.0}, n)
    assert row["best@8"] == 79.0 and row["best@20"] == 90.0
    margin = VERDICT_Z * math.hypot(math.sqrt(0.88 * 0.12 / 50), math.sqrt(0.79 * 0.21 / n))
    assert math.isclose(row["margin@8"], 100 * margin)
    assert row["verdict@8"] == ("beyond" if 0.88 - 0.79 > margin else "within")
    # planted: a paper value far above the best is beyond; one at the best is within
    far, near = verdicts(pts, {0.1: 99.0}, n), verdicts(pts, {0.1: 79.0}, n)
    assert far[0]["verdict@8"] == "beyond" and near[0]["verdict@8"] == "within"
    assert verdicts(pts, {0.2: 50.0}, n) == []  # no points at that sigma: no verdict


def test_the_claim_follows_the_verdicts() -> None:
    within = {"sigma": 0.1, "paper": 88.0, "best@8": 86.0, "margin@8": 9.0, "verdict@8": "within"}
    beyond = within | {"best@8": 70.0, "verdict@8": "beyond"}
    ok = frontier_attainable({"frontier": {"verdicts": [within]}})
    bad = frontier_attainable({"frontier": {"verdicts": [within, beyond]}})
    assert ok["verdict"] == "supported" and bad["verdict"] == "not supported"
    assert "70.0%" in bad["evidence"]
    assert frontier_attainable({})["verdict"] == "not run"


def test_reduced_frontier_runs_end_to_end(tmp_path: Path) -> None:
    sc = load_scenario("paper/frontier")
    ex = replace(sc.experiment, sigmas=(0.06, 0.1), controllers=("naive",), trials_large=300)
    sc = replace(sc, experiment=ex)
    ctx = RunContext(0, tmp_path / "controllers", quick=True, workers=2)
    r = run_experiment(sc, 0, tmp_path, ctx)
    pts = r.data["points"]
    assert {p["sigma"] for p in pts} == {0.06, 0.1}
    assert len(pts) == 2 * 3  # sigmas x the quick weights (1 restart)
    for p in pts:
        assert 0 <= p["stayed@20"] <= p["success@20"] <= 1
    assert [v["sigma"] for v in r.data["verdicts"]] == [0.1]  # the only paper sigma run
    assert [t.title.split(":")[0] for t in r.tables][:2] == [
        "Frontier",
        "References at sigma = 0.1",
    ]
    png = [f for f in r.figures if f.endswith(".png")]
    assert png
    check_png(Path(png[0]))
    # the lines are a curve: success at 20 s falls as a grows past the slow lines
    s20 = [ln["success@20"] for ln in r.data["lines"]]
    assert s20[0] > s20[-1]
    assert np.isfinite([p["success@8"] for p in pts]).all()

"""The beyond-the-paper experiment (issue 17): verdict arithmetic and a reduced run."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from bvphys.analysis.stats import VERDICT_Z
from bvphys.experiments import run_experiment
from bvphys.experiments.beyond import _verdicts
from bvphys.experiments.common import RunContext
from bvphys.io.beyond import BeyondParams
from bvphys.io.scenario import parse_scenario
from tests.viz.test_plots import check_png

BP = BeyondParams(unfiltered="u", filtered="f")


def _ok(rate: float, n: int) -> np.ndarray:
    """``(n,)`` outcomes with ``rate`` successes, the first ones (so two of them nest:
    the pairing of controllers on the same draws)."""
    return np.arange(n) < round(rate * n)


def test_verdicts_compare_with_the_combined_or_paired_error_and_name_the_direction() -> None:
    """Against the paper's 50 trials the combined SE; against ours on the same draws the
    paired SE of the per-trajectory outcomes (here nested: the filtered controller
    succeeds wherever the unfiltered one does)."""
    n = 4000
    t2 = {"u": [0.5, 0.76], "f": [0.5, 0.85]}
    ok = {"u": _ok(0.76, n), "f": _ok(0.85, n)}
    paper, unf = _verdicts(t2, ok, BP, n, 88.0)
    margin = VERDICT_Z * math.hypot(math.sqrt(0.85 * 0.15 / n), math.sqrt(0.88 * 0.12 / 50))
    assert math.isclose(paper["margin"], round(100 * margin, 2)) and not paper["paired"]
    assert paper["verdict"] == "within"  # 3 points below 88, inside 2 combined SE
    d = ok["f"].astype(float) - ok["u"].astype(float)
    paired = VERDICT_Z * d.std(ddof=1) / math.sqrt(n)
    assert math.isclose(unf["margin"], round(100 * paired, 2)) and unf["paired"]
    assert unf["verdict"] == "beyond"  # 9 points above ours, far outside
    # planted: contradicting data flips each verdict
    low = _verdicts(
        {"u": [0.9, 0.9], "f": [0.5, 0.5]}, {"u": _ok(0.9, n), "f": _ok(0.5, n)}, BP, n, 88.0
    )
    assert [v["verdict"] for v in low] == ["below", "below"]
    high = {"u": [0.5, 0.5], "f": [0.99, 0.99]}
    high_v = _verdicts(high, {"u": _ok(0.5, n), "f": _ok(0.99, n)}, BP, n, 60.0)
    assert [v["verdict"] for v in high_v] == ["beyond", "beyond"]
    assert len(_verdicts(t2, ok, BP, n, None)) == 1  # no paper value: one verdict


SCENARIO = {
    "name": "beyond_tiny",
    "noise": {"sigma": 0.1},
    "training": {"preset": "cmaes"},
    "beyond": {
        "taus": [0.0, 0.8],
        "lines": [0.3],
        "tau_sigmas": [0.1],
        "select_trajectories": 40,
        "frontier_sigmas": [0.1],
        "generations": 2,
        "episodes": 8,
        "population": 4,
        "unfiltered": "u",
        "filtered": "f",
    },
    "controllers": {
        "u": {"type": "line", "a": 0.3},
        "f": {"type": "line", "a": 0.3, "filter_tau": 0.8},
    },
    "experiment": {
        "kind": "beyond",
        "sigmas": [0.0, 0.1],
        "trajectories": 40,
        "trials_large": 40,
        "durations": [8.0],
        "controllers": ["naive", "u", "f"],
    },
    "paper": {"table2_rbf": [100.0, 88.0]},
}


def test_reduced_beyond_runs_end_to_end(tmp_path: Path) -> None:
    sc = parse_scenario(SCENARIO)
    res = run_experiment(sc, 0, tmp_path, RunContext(0, tmp_path / "c", workers=1))
    titles = [t.title for t in res.tables]
    assert any(t.startswith("Table I ") for t in titles) and any("Table II" in t for t in titles)
    assert res.data["table2"]["f"][0] == 1.0  # at sigma = 0 the filtered line arrives
    assert {v["verdict"] for v in res.data["verdicts"]} <= {"beyond", "within", "below"}
    names = {r["name"] for r in res.data["frontier"]}
    assert {"CMA-ES, F(s)", "CMA-ES, F(s~) and tau", "naive"} <= names
    learnt = [r for r in res.data["frontier"] if r["name"] == "CMA-ES, F(s~) and tau"]
    assert learnt and learnt[0]["tau"] is not None
    pngs = [f for f in res.figures if f.endswith(".png")]
    assert len(pngs) == 3
    for f in pngs:
        check_png(f)

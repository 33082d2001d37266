"""The swarm studies (issue 37): the crowd on one source and the mutual-light patterns.

The Clark-Evans ratio is held to what is known of it: 2 exactly on a square lattice
with A = N a^2; about 1 for points placed at random (Donnelly's edge correction puts the
expected mean nearest-neighbour distance of N = 2000 uniform points in the unit square
0.9 % above 0.5 sqrt(A / N); its SE, 0.26136 / sqrt(N^2 / A), is 1.2 %: we allow 3 SE
around 1.009, a false-alarm rate of 0.3 %, seed 0); a clustered twin is caught (R < 0.8).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.experiments import run_experiment
from bvphys.experiments.common import RunContext
from bvphys.experiments.crowd import _share, _verdicts
from bvphys.experiments.mutual import clark_evans
from bvphys.io.scenario import load_scenario, parse_scenario
from tests.viz.test_plots import check_png


def test_clark_evans_knows_lattices_and_random_points() -> None:
    a, k = 0.3, 10
    g = np.stack(np.meshgrid(np.arange(k) * a, np.arange(k) * a), -1).reshape(-1, 2)
    lattice = np.column_stack([g, np.zeros(k * k)])[None]  # (1, N, 3): one world
    assert clark_evans(lattice, k * k, k * k * a * a)[0] == pytest.approx(2.0, abs=1e-12)
    rng = np.random.default_rng(0)
    n = 2000
    pts = np.column_stack([rng.random((n, 2)), np.zeros(n)])[None]
    r = clark_evans(pts, n, 1.0)[0]
    se = 0.26136 / math.sqrt(n * n) / (0.5 * math.sqrt(1.0 / n))
    assert abs(r - 1.009) < 3 * se
    clustered = pts.copy()
    clustered[..., :2] *= 0.5  # the twin: every point in a quarter of the area
    assert clark_evans(clustered, n, 1.0)[0] < 0.8


def test_world_shares_and_their_standard_error() -> None:
    """A share's SE is over worlds: two worlds of 4 at 1/2 and 1 give SE 1/4 (the
    binomial SE of the 8 vehicles, 0.158, would understate it); one world, or worlds
    that all agree, fall back to the binomial SE at (k + 1/2) / (n + 1), never 0."""
    ok = np.array([1, 1, 0, 0, 1, 1, 1, 1], dtype=bool)
    p, se = _share(ok, 4)
    assert (p, se) == (0.75, pytest.approx(0.25))
    one = _share(ok, 8)
    assert one[1] == pytest.approx(math.sqrt(6.5 / 9 * 2.5 / 9 / 8))
    full = _share(np.ones(400, dtype=bool), 10)
    assert full[0] == 1.0 and full[1] == pytest.approx(math.sqrt(400.5 / 401 * 0.5 / 401 / 400))
    # three seeds' mean: the floor counts their 1200 runs
    seeds = _share(np.ones(400), 10, 3)
    assert seeds[1] == pytest.approx(math.sqrt(1200.5 / 1201 * 0.5 / 1201 / 1200))


def test_crowding_verdicts_name_the_direction() -> None:
    rows = [
        {"class": "naive", "sigma": 0.1, "N": 1, "success20": 0.8, "se20": 0.02},
        {"class": "naive", "sigma": 0.1, "N": 30, "success20": 0.5, "se20": 0.05},
        {"class": "naive", "sigma": 0.1, "N": 100, "success20": 0.82, "se20": 0.05},
    ]
    v = {r["N"]: r for r in _verdicts(rows, 20.0)}
    assert v[30]["verdict"] == "crowding lowers it"
    assert v[100]["verdict"] == "no change resolved"
    assert v[30]["se"] == pytest.approx(math.hypot(0.02, 0.05))
    rows[1]["success20"] = 0.95  # planted: the twin that rose
    assert _verdicts(rows, 20.0)[0]["verdict"] == "crowding raises it"


CROWD = {
    "name": "crowd_tiny",
    "vehicle": {"v_max": 4.0},
    "sim": {"h": 0.05, "duration": 20.0, "backend": "physics"},
    "physics": {"substeps": 20},
    "experiment": {"kind": "crowd", "sigmas": [0.0, 0.1], "durations": [8.0, 20.0]},
    "swarm": {"classes": ["naive", "steer", "bayes"], "sizes": [1, 4], "vehicles": 8},
    "ladder": {"seeds": 2, "generations": 2, "population": 4, "episodes": 10, "grid": 21},
}


def test_reduced_crowd_runs_end_to_end(tmp_path: Path) -> None:
    sc = parse_scenario(CROWD)
    res = run_experiment(sc, 0, tmp_path, RunContext(0, tmp_path / "c", workers=1))
    rows = {(r["class"], r["sigma"], r["N"]): r for r in res.data["rows"]}
    assert set(rows) == {(c, s, n) for c in ("naive", "steer", "bayes") for s in (0.0, 0.1)
                         for n in (1, 4)}  # fmt: skip
    alone = rows[("naive", 0.0, 1)]
    assert alone["success8"] == 1.0 and alone["worlds"] == 8  # no noise: the line arrives
    assert rows[("naive", 0.0, 4)]["worlds"] == 2 and rows[("steer", 0.1, 4)]["seeds"] == 2
    assert rows[("naive", 0.0, 1)]["touched"] == 0.0  # nobody to touch
    assert 0 < rows[("bayes", 0.0, 1)]["arrive_median"] < 8.0
    assert {v["verdict"] for v in res.data["verdicts"]} <= {
        "crowding raises it", "crowding lowers it", "no change resolved"
    }  # fmt: skip
    png = [f for f in res.figures if f.endswith(".png")]
    check_png(Path(png[0]))
    assert any(f.endswith(".gif") and Path(f).stat().st_size > 0 for f in res.figures)
    assert len(list((tmp_path / "controllers").glob("steer_*.json"))) == 4


def test_reduced_mutual_runs_end_to_end(tmp_path: Path) -> None:
    sc = load_scenario("swarm/mutual")
    raw = dict(sc.raw)
    raw["swarm"] = dict(raw["swarm"], sizes=[6], vehicles=12, times=[0.0, 2.0, 4.0])
    raw["physics"] = {"substeps": 20}
    res = run_experiment(parse_scenario(raw), 0, tmp_path, RunContext(0, tmp_path / "c"))
    rows = {r["class"]: r for r in res.data["rows"]}
    assert set(rows) == {"fear_2a", "aggression_2b", "love_3a", "explorer_3b"}
    for r in rows.values():
        assert len(r["R"]) == 3 and r["pattern"] in ("cluster", "spread", "no change resolved")
        assert r["R"][0] == pytest.approx(rows["fear_2a"]["R"][0])  # the same starts
    assert res.data["worlds"] == 2
    assert sum(f.endswith(".gif") for f in res.figures) == 4


def test_bad_swarm_scenarios_are_refused(tmp_path: Path) -> None:
    bad = dict(CROWD, swarm={"classes": ["naive", "nobody"]})
    with pytest.raises(BvphysError, match="neither a ladder class"):
        parse_scenario(bad)
    with pytest.raises(BvphysError, match="one entry per class"):
        parse_scenario(dict(CROWD, swarm={"classes": ["naive"], "expect": ["cluster", "spread"]}))
    with pytest.raises(BvphysError, match="needs swarm.light"):
        parse_scenario(dict(CROWD, swarm={"fixed_light": False}))
    kin = parse_scenario(dict(CROWD, sim={"h": 0.05, "duration": 20.0}))
    with pytest.raises(BvphysError, match='sim.backend = "physics"'):
        run_experiment(kin, 0, tmp_path, RunContext(0, tmp_path / "c", workers=1))

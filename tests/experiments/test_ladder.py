"""The ladder experiment (issue 24): verdict arithmetic and a reduced run that resumes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from bvphys.analysis.stats import VERDICT_Z
from bvphys.analysis.stats import paired_se as _pair_se
from bvphys.experiments import run_experiment
from bvphys.experiments.common import RunContext
from bvphys.experiments.ladder import _verdicts
from bvphys.io.ladder import LadderParams
from bvphys.io.scenario import load_scenario, parse_scenario
from tests.viz.test_plots import check_png


def _row(c: str, ok: np.ndarray) -> dict:
    return {"class": c, "sigma": 0.1, "_traj8": ok.astype(float), "_traj20": ok.astype(float)}


def test_verdicts_pair_shared_draws_and_name_the_direction() -> None:
    """Shared draws: the paired SE of the difference, which is 0 where the two classes
    succeed on the same trajectories; planted: the classes swapped flips the verdict."""
    rng = np.random.default_rng(0)
    low = rng.random(400) < 0.5
    high = low | (rng.random(400) < 0.3)
    lp = LadderParams(classes=("naive", "steer"))
    (v,) = _verdicts([_row("naive", low), _row("steer", high)], [0.1], lp)
    d = high.astype(float) - low.astype(float)
    assert math.isclose(v["margin"], round(100 * VERDICT_Z * d.std(ddof=1) / 20, 2))
    assert v["verdict"] == "above" and v["paired"]
    (w,) = _verdicts([_row("naive", high), _row("steer", low)], [0.1], lp)
    assert w["verdict"] == "below"
    (same,) = _verdicts([_row("naive", low), _row("steer", low)], [0.1], lp)
    assert same["verdict"] == "within" and same["margin"] == 0.0
    assert _pair_se(np.ones(10), np.r_[np.ones(5), np.zeros(15)]) > 0  # unpaired


TINY = {
    "name": "ladder_tiny",
    "vehicle": {"v_max": 4.0},
    "ladder": {
        "classes": ["naive", "steer", "bayes"],
        "seeds": 2,
        "generations": 2,
        "population": 4,
        "episodes": 10,
        "grid": 21,
        "seeker_trajectories": 30,
        "bodies_trajectories": 6,
        "other_trajectories": 12,
    },
    "experiment": {"kind": "ladder", "sigmas": [0.0, 0.1], "trajectories": 30},
}


def test_reduced_ladder_runs_end_to_end_and_resumes(tmp_path: Path) -> None:
    sc = parse_scenario(TINY)
    ctx = RunContext(0, tmp_path / "c", workers=1)
    res = run_experiment(sc, 0, tmp_path, ctx)
    rows = {(r["class"], r["sigma"]): r for r in res.data["rows"]}
    assert set(rows) == {(c, s) for c in ("naive", "steer", "bayes") for s in (0.0, 0.1)}
    assert rows[("naive", 0.0)]["success8"] == 1.0  # no noise: the naive line arrives
    assert rows[("bayes", 0.1)]["success8"] >= rows[("naive", 0.1)]["success8"]
    assert len(rows[("steer", 0.1)]["seeds8"]) == 2
    assert rows[("bayes", 0.1)]["share8"] == 1.0
    # no noise: every naive vehicle arrives on the one noise-free path, at one time
    assert 0.0 < rows[("naive", 0.0)]["arrive"] <= 8.0
    assert "time to arrive s" in res.tables[0].columns
    # the other starts: every class, five cases, beside its Table II success
    others = {o["class"]: o for o in res.data["others"]}
    assert set(others) == {"naive", "steer", "bayes"}
    assert all(len(o["success8"]) == 5 and o["n"] == 12 for o in others.values())
    (table,) = [t for t in res.tables if t.title.startswith("Other starts")]
    assert len(table.rows) == 3 and table.columns[-1] == "largest gap"
    assert {v["verdict"] for v in res.data["verdicts"]} <= {"above", "within", "below"}
    files = sorted((tmp_path / "controllers").glob("*.json"))
    assert len(files) == 4  # steer x 2 sigmas x 2 seeds
    stamps = [f.stat().st_mtime_ns for f in files]
    again = run_experiment(sc, 0, tmp_path, ctx)  # resumes: nothing retrained
    assert [f.stat().st_mtime_ns for f in files] == stamps
    assert again.data["rows"] == res.data["rows"]
    files[0].unlink()  # a run killed before this training: only it is run again
    third = run_experiment(sc, 0, tmp_path, ctx)
    assert [f.stat().st_mtime_ns for f in files[1:]] == stamps[1:] and files[0].is_file()
    assert third.data["rows"] == res.data["rows"]
    bodies = {(b["world"], b["class"]): b for b in res.data["bodies"]}
    worlds = {"physics, open", "physics, wall"}
    assert set(bodies) == {(w, c) for w in worlds for c in ("naive", "steer", "bayes")}
    assert bodies[("physics, open", "bayes")]["drift8"] >= 0.0
    assert bodies[("physics, open", "naive")]["drift8"] is None
    assert bodies[("physics, open", "naive")]["contacts"] == 0.0
    pngs = [f for f in res.figures if f.endswith(".png")]
    assert len(pngs) == 2
    for f in pngs:
        check_png(f)


def test_the_shipped_scenario_loads_with_the_issue_settings() -> None:
    sc = load_scenario("paper/ladder")
    assert sc.world.vehicle.v_max == 4.0
    assert sc.ladder.seeds >= 5
    assert sc.experiment.sigmas == (0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4)
    assert sc.experiment.trajectories == 4000


def test_the_ladder_targets_hold_only_beyond_the_monte_carlo_error() -> None:
    """A target holds when the mean success less 2 SE reaches it: 99.6% of 4000 (SE
    0.1%) meets 99%; 99.2% of 4000 (2 SE = 0.28%) does not; no row: not run."""
    from bvphys.experiments.claims import ladder_claims

    def row(c: str, s: float, p: float, n: int = 4000) -> dict:
        return {
            "class": c,
            "sigma": s,
            "success8": p,
            "se8": math.sqrt(p * (1 - p) / n),
            "n": n,
            "seeds8": [p],
            "worst8": p,
        }

    good = {"ladder": {"rows": [row("bayes", 0.1, 0.996), row("steer", 0.1, 0.9)]}}
    verdicts = {c["claim"]: c["verdict"] for c in ladder_claims(good)}
    assert [v for k, v in verdicts.items() if "Bayesian seeker reaches >= 99%" in k] == [
        "supported"
    ]
    assert [v for k, v in verdicts.items() if "decoupled" in k] == ["supported"]
    assert [v for k, v in verdicts.items() if ">= 93%" in k] == ["not run"]
    low = {"ladder": {"rows": [row("bayes", 0.1, 0.992)]}}
    assert ladder_claims(low)[0]["verdict"] == "not supported"


def test_the_other_starts_are_what_they_say() -> None:
    """Four starts other than Table II's in the paper's world, and the moved source with
    the Table II start moved with it (the same offset to the source); a case's success
    is `measure` from that start on the case's draws (naive, written out)."""
    from bvphys.analysis.evaluate import TABLE2_START
    from bvphys.experiments.ladder_measure import measure
    from bvphys.experiments.ladder_starts import SHIFT, _other_job, other_cases
    from bvphys.model.controllers import LinearController
    from bvphys.model.world import World

    world = World()
    cases = other_cases(world)
    assert len(cases) == 5
    for _, w, start in cases[:4]:
        assert w is world and not np.allclose(start, TABLE2_START)
    _, moved, start = cases[4]
    (src,) = moved.stimulus.sources
    assert src.centre == SHIFT
    np.testing.assert_allclose(
        np.subtract(start[:2], SHIFT), np.subtract(TABLE2_START[:2], world.centre)
    )
    ctrl = LinearController()
    got = _other_job(world, ctrl.to_json(), 0.1, 20, 9, 4, 0.05, "kinematic")
    want = measure(moved, ctrl, 0.1, 20, 9, start=start, table1=False)
    np.testing.assert_array_equal(got["ok8"], want["ok8"])
    first = _other_job(world, ctrl.to_json(), 0.1, 20, 9, 0, 0.05, "kinematic")
    want0 = measure(world, ctrl, 0.1, 20, 9, start=cases[0][2], table1=False)
    np.testing.assert_array_equal(first["ok8"], want0["ok8"])

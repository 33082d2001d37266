"""Each claim of the paper, computed from results: "supported" on data that bears it out,
"not supported" on data that contradicts it, "not run" without its data."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from bvphys.experiments import claims

SIGMAS = [round(0.01 * i, 2) for i in range(11)]


def _t1(values, se=0.01):
    return [
        {"sigma": s, "stimulus_at_mean_final_position": v, "stimulus_at_mean_final_position_se": se}
        for s, v in zip(SIGMAS, values)
    ]


def _t2(rates, n=2000):
    return {
        "large": [{"sigma": s, "success_rate": r, "trajectories": n} for s, r in zip(SIGMAS, rates)]
    }


NAIVE_T1 = [3.98, 3.97, 3.96, 3.93, 3.90, 3.86, 3.6, 3.3, 3.07, 2.83, 2.64]
RBF_T1 = [3.99, 3.98, 3.97, 3.96, 3.94, 3.92, 3.88, 3.84, 3.80, 3.76, 3.72]
NAIVE_T2 = [1.0, 1.0, 1.0, 0.98, 0.92, 0.9, 0.8, 0.68, 0.62, 0.54, 0.46]
RBF_T2 = [1.0, 1.0, 1.0, 1.0, 0.98, 0.95, 0.93, 0.9, 0.88, 0.86, 0.84]


def supporting() -> dict:
    ev1 = {
        f"{c}@{d}s": {"table1": _t1(v)}
        for c, v in (("naive", NAIVE_T1), ("rbf_best", RBF_T1))
        for d in (8, 20)
    }
    ev2 = {
        f"{c}@{d}s": {"table2": _t2(v)}
        for c, v in (("naive", NAIVE_T2), ("rbf_best", RBF_T2))
        for d in (8, 20)
    }
    s = np.linspace(0, 4, 201)
    return {
        "table1": {"evaluations": ev1},
        "table2": {"evaluations": ev2},
        "fig2": {
            "equilibria": [
                {"sigma": 0.0, "mean": 3.87},
                {"sigma": 0.03, "mean": 3.7},
                {"sigma": 0.06, "mean": 3.6},
            ]
        },
        "fig3": {
            "curve_s": s.tolist(),
            "curves": {
                "sigma = 0": [(6.0 * (4.2 - s)).tolist()],  # steeper (more negative F')
                "sigma = 0.08": [(1.0 * (4.2 - s)).tolist()],
            },
        },
        "fig4": {"means": {"naive": [[-1.0, 0.0, 0.0]], "rbf_best": [[0.01, 0.0, 0.0]]}},
        "fig5": {
            "naive": {"successes": 23, "trials": 50},
            "rbf_best": {"successes": 44, "trials": 50},
        },
        "frontier": {
            "verdicts": [
                {
                    "sigma": 0.1,
                    "paper": 88.0,
                    "best@8": 87.0,
                    "margin@8": 9.0,
                    "verdict@8": "within",
                }
            ]
        },
    }


def _set(d: dict, path: tuple, value) -> dict:
    d = copy.deepcopy(d)
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return d


CONTRADICTIONS = {
    # the naive line does not deteriorate
    "naive_degrades": lambda d: _set(
        d, ("table1", "evaluations", "naive@8s", "table1"), _t1([3.98] * 11)
    ),
    "rbf_consistent": lambda d: _set(
        d, ("table1", "evaluations", "rbf_best@8s", "table1"), _t1(RBF_T1[:-1] + [3.5])
    ),
    "beats_table1": lambda d: _set(
        d, ("table1", "evaluations", "rbf_best@20s", "table1"), _t1(NAIVE_T1)
    ),
    "beats_table2": lambda d: _set(
        d, ("table2", "evaluations", "rbf_best@8s", "table2"), _t2([r - 0.01 for r in NAIVE_T2])
    ),
    "both_perfect": lambda d: _set(
        d, ("table2", "evaluations", "naive@8s", "table2"), _t2([1.0, 0.95] + NAIVE_T2[2:])
    ),
    "fig2": lambda d: _set(
        d, ("fig2", "equilibria"), [{"sigma": 0.0, "mean": 3.6}, {"sigma": 0.03, "mean": 3.8}]
    ),
    "fig3": lambda d: _set(
        d,
        ("fig3", "curves"),
        {
            "sigma = 0": d["fig3"]["curves"]["sigma = 0.08"],
            "sigma = 0.08": d["fig3"]["curves"]["sigma = 0"],
        },
    ),
    "fig4": lambda d: _set(d, ("fig4", "means", "rbf_best"), [[-2.0, 0.0, 0.0]]),
    "fig5": lambda d: _set(d, ("fig5", "rbf_best", "successes"), 20),
    "frontier": lambda d: _set(
        d,
        ("frontier", "verdicts"),
        [{"sigma": 0.1, "paper": 88.0, "best@8": 70.0, "margin@8": 9.0, "verdict@8": "beyond"}],
    ),
}


def _claim(name: str, data: dict) -> dict:
    fns = {
        "naive_degrades": claims.naive_degrades,
        "rbf_consistent": lambda d: claims.rbf_consistent(d, "rbf_best"),
        "beats_table1": lambda d: claims._beats(
            d,
            "table1",
            "table1",
            "stimulus_at_mean_final_position",
            "rbf_best",
            [0.07, 0.08, 0.09, 0.1],
            "Table I",
        ),
        "beats_table2": lambda d: claims._beats(
            d, "table2", "table2", "success_rate", "rbf_best", [0.07, 0.08, 0.09, 0.1], "Table II"
        ),
        "both_perfect": lambda d: claims.both_perfect_at_low_noise(d, "rbf_best"),
        "fig2": claims.fig2_noise_lowers_equilibrium,
        "fig3": claims.fig3_slopes,
        "fig4": lambda d: claims.fig4_rbf_closer(d, "rbf_best"),
        "fig5": lambda d: claims.fig5_more_successes(d, "rbf_best"),
        "frontier": claims.frontier_attainable,
    }
    return fns[name](data)


@pytest.mark.parametrize("name", list(CONTRADICTIONS))
def test_each_claim_is_supported_then_contradicted(name: str) -> None:
    data = supporting()
    assert _claim(name, data)["verdict"] == "supported", _claim(name, data)
    assert _claim(name, CONTRADICTIONS[name](data))["verdict"] == "not supported"
    assert _claim(name, {})["verdict"] == "not run"


def test_all_claims_cover_every_claim_function() -> None:
    out = claims.all_claims(supporting(), rbfs=("rbf_best",))
    assert len(out) == 10
    assert all(c["verdict"] == "supported" for c in out), [
        c for c in out if c["verdict"] != "supported"
    ]

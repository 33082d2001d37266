"""The paper's claims as functions over our results: each returns a verdict with numbers.

A claim function takes the results of the reproduction (``name -> Result.data``) and
returns ``{"claim", "verdict" ("supported" | "not supported" | "not run"), "evidence"}``.
Thresholds are the paper's own numbers or a stated margin of our Monte Carlo error.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from bvphys.analysis.stats import VERDICT_Z, binomial_se, verdict

Claim = dict[str, Any]
Data = dict[str, Any]


def _verdict(claim: str, ok: bool, evidence: str) -> Claim:
    return {"claim": claim, "verdict": "supported" if ok else "not supported", "evidence": evidence}


def _missing(claim: str, what: str) -> Claim:
    return {"claim": claim, "verdict": "not run", "evidence": f"no {what} results"}


def _table(data: Data, scen: str, name: str, dur: float, key: str) -> list[dict[str, Any]] | None:
    ev = data.get(scen, {}).get("evaluations", {}).get(f"{name}@{dur:g}s")
    if ev is None or key not in ev:
        return None
    t = ev[key]
    return t["large"] if key == "table2" else t


def naive_degrades(data: Data) -> Claim:
    c = "Table I: the naive controller performs well up to sigma = 0.05, then deteriorates"
    rows = _table(data, "table1", "naive", 8.0, "table1")
    if rows is None:
        return _missing(c, "Table I")
    s = {round(r["sigma"], 3): r["stimulus_at_mean_final_position"] for r in rows}
    low = [v for k, v in s.items() if k <= 0.05]
    # "well": within 0.15 (about 3 of our standard errors at sigma = 0.05) of its noise-free
    # value; "deteriorates": at sigma = 0.1 more than 0.5 below the worst of those
    ok = min(low) >= s[0.0] - 0.15 and s[0.1] < min(low) - 0.5
    return _verdict(
        c,
        ok,
        f"8 s: S(0) = {s[0.0]:.3f}, min S for sigma <= 0.05 = {min(low):.3f}; "
        f"S(0.1) = {s[0.1]:.3f}",
    )


def _beats(
    data: Data, scen: str, key: str, metric: str, rbf: str, sigmas: list[float], label: str
) -> Claim:
    c = f"{label}: the RBF controller ({rbf}) beats the naive one at sigma >= 0.07"
    out, ok = [], True
    for dur in (8.0, 20.0):
        a = _table(data, scen, rbf, dur, key)
        n = _table(data, scen, "naive", dur, key)
        if a is None or n is None:
            return _missing(c, label)
        for ra, rn in zip(a, n):
            if round(ra["sigma"], 3) not in sigmas:
                continue
            if metric == "success_rate":
                se = np.hypot(
                    binomial_se(ra["success_rate"], ra["trajectories"]),
                    binomial_se(rn["success_rate"], rn["trajectories"]),
                )
            else:
                se = np.hypot(ra[metric + "_se"], rn[metric + "_se"])
            gap = ra[metric] - rn[metric]
            ok &= verdict(gap, se) == "above"
            out.append(f"{ra['sigma']:g}@{dur:g}s {gap:+.3f}")
    need = f"needs > {VERDICT_Z:g} SE"
    return _verdict(c, ok, f"difference (RBF - naive), {need}: " + ", ".join(out))


def rbf_consistent(data: Data, rbf: str) -> Claim:
    c = f"Table I: the RBF controller ({rbf}) keeps S >= 3.7 up to sigma = 0.1 (paper: 3.708)"
    rows = _table(data, "table1", rbf, 8.0, "table1")
    if rows is None:
        return _missing(c, "Table I")
    worst = min(r["stimulus_at_mean_final_position"] for r in rows)
    return _verdict(c, worst >= 3.7, f"8 s: lowest S over sigma = {worst:.3f}")


def both_perfect_at_low_noise(data: Data, rbf: str) -> Claim:
    c = f"Table II: both controllers (naive, {rbf}) succeed 100% up to sigma = 0.02"
    vals = []
    for name in ("naive", rbf):
        rows = _table(data, "table2", name, 8.0, "table2")
        if rows is None:
            return _missing(c, "Table II")
        vals += [r["success_rate"] for r in rows if r["sigma"] <= 0.02 + 1e-9]
    return _verdict(c, min(vals) >= 0.99, f"lowest rate at sigma <= 0.02: {100 * min(vals):.1f}%")


def fig2_noise_lowers_equilibrium(data: Data) -> Claim:
    c = "Fig. 2: with noise the learnt equilibrium lies further from the source than at sigma = 0"
    eq = data.get("fig2", {}).get("equilibria")
    if not eq:
        return _missing(c, "Fig. 2")
    by = {round(r["sigma"], 3): r["mean"] for r in eq if r["mean"] is not None}
    if 0.0 not in by:
        return _missing(c, "sigma = 0")
    noisy = [v for k, v in by.items() if 0 < k <= 0.06]
    if not noisy:
        return _missing(c, "noisy sigma")
    ok = float(np.mean(noisy)) < by[0.0]
    return _verdict(
        c,
        ok,
        f"S* at sigma = 0: {by[0.0]:.3f}; mean over 0 < sigma <= 0.06: "
        f"{np.mean(noisy):.3f} (paper 3.87 vs 3.62)",
    )


def fig3_slopes(data: Data) -> Claim:
    c = (
        "Fig. 3: learnt F are positive and decreasing, and steeper at the equilibrium "
        "without noise than at sigma = 0.08"
    )
    d = data.get("fig3", {})
    curves, s = d.get("curves"), d.get("curve_s")
    if not curves or s is None:
        return _missing(c, "Fig. 3")
    s = np.asarray(s)
    keys = sorted(curves)
    if len(keys) < 2:
        return _missing(c, "two sigmas")
    slopes = {}
    positive = True
    for k in keys:
        ys = np.atleast_2d(np.asarray(curves[k]))
        inside = s <= 3.0
        positive &= bool(np.all(ys[:, inside] > 0))
        slopes[k] = float(np.mean(np.gradient(ys, s, axis=1)[:, (s > 3.0) & (s < 3.9)]))
    ok = positive and slopes[keys[0]] < slopes[keys[-1]]
    ev = ", ".join(f"{k}: mean F' on (3, 3.9) = {v:.3f}" for k, v in slopes.items())
    return _verdict(c, ok, ev + f"; positive on [0, 3]: {positive}")


def fig4_rbf_closer(data: Data, rbf: str) -> Claim:
    c = f"Fig. 4: at sigma = 0.08 the mean RBF trajectory ({rbf}) ends closer to the source"
    d = data.get("fig4", {}).get("means")
    if not d or rbf not in d or "naive" not in d:
        return _missing(c, "Fig. 4")
    xn, xr = np.asarray(d["naive"])[-1], np.asarray(d[rbf])[-1]
    ok = bool(np.hypot(*xr[:2]) < np.hypot(*xn[:2]))
    return _verdict(
        c, ok, f"final mean x: naive {xn[0]:.3f}, {rbf} {xr[0]:.3f} (paper -1.0129 vs 0.0144)"
    )


def fig5_more_successes(data: Data, rbf: str) -> Claim:
    c = f"Fig. 5: at sigma = 0.1 more single trajectories reach the source with {rbf}"
    d = data.get("fig5", {})
    if "naive" not in d or rbf not in d:
        return _missing(c, "Fig. 5")
    a, b = d["naive"]["successes"], d[rbf]["successes"]
    return _verdict(
        c,
        b > a,
        f"naive {a}/{d['naive']['trials']}, {rbf} {b}/{d[rbf]['trials']} (paper 23/50 vs 44/50)",
    )


def frontier_attainable(data: Data) -> Claim:
    """The paper's Table II RBF values at sigma >= 0.07 against the best success at 8 s
    that CMA-ES found for any F(s): supported only if none lies beyond the frontier by
    more than its margin (two combined standard errors)."""
    c = (
        "Table II: the paper's RBF success at sigma >= 0.07 (84-90% at 8 s) is attainable "
        "by some connection function F(s)"
    )
    rows = data.get("frontier", {}).get("verdicts")
    if not rows:
        return _missing(c, "frontier")
    beyond = [r for r in rows if r["verdict@8"] == "beyond"]
    evidence = "; ".join(
        f"{r['sigma']:g}: paper {r['paper']:.0f}% vs best found {r['best@8']:.1f}% "
        f"(margin {r['margin@8']:.1f}, {r['verdict@8']})"
        for r in rows
    )
    return _verdict(c, not beyond, evidence)


#: the ladder's targets (issues 24 and 36): (class, sigma, success at 8 s at least, what
#: it says)
LADDER_TARGETS = (
    ("bayes", 0.1, 0.99, "the Bayesian seeker reaches >= 99% at sigma = 0.1"),
    ("steer", 0.1, 0.85, "decoupled speed and steering reaches >= 85% at sigma = 0.1"),
    ("bayes", 0.2, 0.93, "the Bayesian seeker reaches >= 93% at sigma = 0.2"),
    ("trend", 0.1, 0.95, "the moonshot: a learnt controller with memory >= 95% at 0.1"),
    ("recurrent", 0.1, 0.95, "a learnt memory (recurrent, model-free) reaches >= 95% at 0.1"),
    ("recurrent", 0.2, 0.85, "a learnt memory (recurrent, model-free) reaches >= 85% at 0.2"),
    ("recurrent", 0.4, 0.70, "a learnt memory (recurrent, model-free) reaches >= 70% at 0.4"),
)


def ladder_claims(data: Data) -> list[Claim]:
    """The ladder's targets, each on the class's mean success at 8 s (over its training
    seeds) less 2 SE: a claim holds only if it holds beyond the Monte Carlo error."""
    rows = data.get("ladder", {}).get("rows")
    out = []
    for cls, sigma, target, text in LADDER_TARGETS:
        c = f"Ladder: {text} (Table II start, 8 s)"
        row = (
            None
            if rows is None
            else next(
                (r for r in rows if r["class"] == cls and abs(r["sigma"] - sigma) < 1e-9), None
            )
        )
        if row is None:
            out.append(_missing(c, f"ladder {cls} at sigma {sigma:g}"))
            continue
        low = row["success8"] - 2 * row["se8"]
        worst = f", worst seed {100 * row['worst8']:.1f}%" if len(row["seeds8"]) > 1 else ""
        out.append(
            _verdict(
                c,
                low >= target,
                f"{100 * row['success8']:.1f}% ± {200 * row['se8']:.1f} (2 SE) of {row['n']}"
                f"{worst}; target {100 * target:g}%",
            )
        )
    return out


def swarm_claims(data: Data) -> list[Claim]:
    """Braitenberg's patterns (Vehicles, chapters 2-3): each wiring of the mutual study
    with an expected pattern makes it, by the study's computed verdict (the change of
    the Clark-Evans ratio beyond 2 SE over worlds, `bvphys.experiments.mutual`)."""
    rows = data.get("swarm_mutual", {}).get("rows", [])
    out = []
    for r in rows:
        if not r.get("expect"):
            continue
        c = f"Swarm: {r['class']} vehicles seeing each other's light {r['expect']} (Braitenberg)"
        out.append(
            _verdict(
                c,
                bool(r["as_described"]),
                f"Clark-Evans R {r['R'][0]:.2f} -> {r['R'][-1]:.2f}, change "
                f"{r['change']:+.2f} ± {2 * r['change_se']:.2f} (2 SE): {r['pattern']}",
            )
        )
    return out


def all_claims(data: Data, rbfs: tuple[str, ...] = ("rbf_paper", "rbf_best")) -> list[Claim]:
    """Every claim, for each RBF variant."""
    fns: list[Callable[[Data], Claim]] = [
        naive_degrades,
        fig2_noise_lowers_equilibrium,
        fig3_slopes,
        frontier_attainable,
    ]
    out = [f(data) for f in fns]
    for rbf in rbfs:
        out += [
            rbf_consistent(data, rbf),
            _beats(
                data,
                "table1",
                "table1",
                "stimulus_at_mean_final_position",
                rbf,
                [0.07, 0.08, 0.09, 0.1],
                "Table I",
            ),
            _beats(
                data, "table2", "table2", "success_rate", rbf, [0.07, 0.08, 0.09, 0.1], "Table II"
            ),
            both_perfect_at_low_noise(data, rbf),
            fig4_rbf_closer(data, rbf),
            fig5_more_successes(data, rbf),
        ]
    if "ladder" in data:
        out += ladder_claims(data)
    return out + swarm_claims(data)

"""What each claim says, exactly, and where its thresholds lie (the report prints these).

`test_claims.py` checks each claim's verdict on data that bears it out and on data that
contradicts it; this file pins the words and numbers the report shows beside the
verdict, and each threshold at its edge. Every expected number below is read off the
synthetic inputs of ``test_claims.supporting`` by hand (e.g. Table I's RBF - naive at
sigma 0.07 is 3.84 - 3.30 = +0.540), never taken from a run of the code. Deterministic.
"""

from __future__ import annotations

import copy

import numpy as np

from bvphys.experiments import claims
from tests.experiments.test_claims import NAIVE_T1, SIGMAS, _claim, _set, _t1, _t2, supporting

T1 = "Table I: the naive controller performs well up to sigma = 0.05, then deteriorates"
FIG2 = "Fig. 2: with noise the learnt equilibrium lies further from the source than at sigma = 0"
FIG3 = (
    "Fig. 3: learnt F are positive and decreasing, and steeper at the equilibrium without "
    "noise than at sigma = 0.08"
)
FRONTIER = (
    "Table II: the paper's RBF success at sigma >= 0.07 (84-90% at 8 s) is attainable by "
    "some connection function F(s)"
)
RBF_T1 = "Table I: the RBF controller (rbf_best) keeps S >= 3.7 up to sigma = 0.1 (paper: 3.708)"
BEATS1 = "Table I: the RBF controller (rbf_best) beats the naive one at sigma >= 0.07"
BEATS2 = "Table II: the RBF controller (rbf_best) beats the naive one at sigma >= 0.07"
PERFECT = "Table II: both controllers (naive, rbf_best) succeed 100% up to sigma = 0.02"
FIG4 = "Fig. 4: at sigma = 0.08 the mean RBF trajectory (rbf_best) ends closer to the source"
FIG5 = "Fig. 5: at sigma = 0.1 more single trajectories reach the source with rbf_best"

SUPPORTED = [
    (T1, "8 s: S(0) = 3.980, min S for sigma <= 0.05 = 3.860; S(0.1) = 2.640"),
    (FIG2, "S* at sigma = 0: 3.870; mean over 0 < sigma <= 0.06: 3.650 (paper 3.87 vs 3.62)"),
    (
        FIG3,
        "sigma = 0: mean F' on (3, 3.9) = -6.000, sigma = 0.08: mean F' on (3, 3.9) = -1.000; "
        "positive on [0, 3]: True",
    ),
    (FRONTIER, "0.1: paper 88% vs best found 87.0% (margin 9.0, within)"),
    (RBF_T1, "8 s: lowest S over sigma = 3.720"),
    (
        BEATS1,
        "difference (RBF - naive), needs > 2 SE: 0.07@8s +0.540, 0.08@8s +0.730, 0.09@8s "
        "+0.930, 0.1@8s +1.080, 0.07@20s +0.540, 0.08@20s +0.730, 0.09@20s +0.930, 0.1@20s "
        "+1.080",
    ),
    (
        BEATS2,
        "difference (RBF - naive), needs > 2 SE: 0.07@8s +0.220, 0.08@8s +0.260, 0.09@8s "
        "+0.320, 0.1@8s +0.380, 0.07@20s +0.220, 0.08@20s +0.260, 0.09@20s +0.320, 0.1@20s "
        "+0.380",
    ),
    (PERFECT, "lowest rate at sigma <= 0.02: 100.0%"),
    (FIG4, "final mean x: naive -1.000, rbf_best 0.010 (paper -1.0129 vs 0.0144)"),
    (FIG5, "naive 23/50, rbf_best 44/50 (paper 23/50 vs 44/50)"),
]
NOT_RUN = {
    T1: "no Table I results",
    FIG2: "no Fig. 2 results",
    FIG3: "no Fig. 3 results",
    FRONTIER: "no frontier results",
    RBF_T1: "no Table I results",
    BEATS1: "no Table I results",
    BEATS2: "no Table II results",
    PERFECT: "no Table II results",
    FIG4: "no Fig. 4 results",
    FIG5: "no Fig. 5 results",
}


def test_every_claim_says_its_claim_and_its_numbers():
    got = claims.all_claims(supporting(), rbfs=("rbf_best",))
    assert [(c["claim"], c["evidence"]) for c in got] == SUPPORTED
    assert {c["verdict"] for c in got} == {"supported"}


def test_every_claim_without_its_data_says_what_is_missing():
    got = claims.all_claims({}, rbfs=("rbf_best",))
    assert [(c["claim"], c["verdict"], c["evidence"]) for c in got] == [
        (claim, "not run", NOT_RUN[claim]) for claim, _ in SUPPORTED
    ]


def test_a_claim_missing_part_of_its_data_says_which():
    d = supporting()
    fig2 = claims.fig2_noise_lowers_equilibrium
    assert fig2(_set(d, ("fig2", "equilibria"), [{"sigma": 0.03, "mean": 3.7}]))["evidence"] == (
        "no sigma = 0 results"
    )
    only0 = [{"sigma": 0.0, "mean": 3.8}, {"sigma": 0.08, "mean": 3.7}]
    assert fig2(_set(d, ("fig2", "equilibria"), only0))["evidence"] == "no noisy sigma results"
    one = {"sigma = 0": d["fig3"]["curves"]["sigma = 0"]}
    assert claims.fig3_slopes(_set(d, ("fig3", "curves"), one))["evidence"] == (
        "no two sigmas results"
    )
    no_s = copy.deepcopy(d)
    del no_s["fig3"]["curve_s"]
    assert claims.fig3_slopes(no_s) == {
        "claim": FIG3,
        "verdict": "not run",
        "evidence": "no Fig. 3 results",
    }
    for who in ("naive", "rbf_best"):
        part = copy.deepcopy(d)
        del part["fig4"]["means"][who]
        assert claims.fig4_rbf_closer(part, "rbf_best")["verdict"] == "not run"
        part = copy.deepcopy(d)
        del part["fig5"][who]
        assert claims.fig5_more_successes(part, "rbf_best")["verdict"] == "not run"
        part = copy.deepcopy(d)
        del part["table2"]["evaluations"][f"{who}@8s"]
        assert claims.both_perfect_at_low_noise(part, "rbf_best")["verdict"] == "not run"
    for key in ("naive@20s", "rbf_best@20s"):
        part = copy.deepcopy(d)
        del part["table1"]["evaluations"][key]
        beats = _claim("beats_table1", part)
        assert (beats["claim"], beats["verdict"]) == (BEATS1, "not run")
    none_mean = [{"sigma": 0.0, "mean": 3.87}, {"sigma": 0.03, "mean": None}]
    assert fig2(_set(d, ("fig2", "equilibria"), none_mean))["verdict"] == "not run"


def _naive(values):
    return _set(supporting(), ("table1", "evaluations", "naive@8s", "table1"), _t1(values))


def test_naive_degrades_at_its_thresholds():
    """'Well': the worst S for sigma <= 0.05 at least S(0) - 0.15; 'deteriorates': S(0.1)
    more than 0.5 below that worst (values chosen so the edges are exact in binary)."""
    edge = [4.0, 3.9, 3.9, 3.9, 3.9, 3.85, 3.0, 3.0, 3.0, 3.0, 3.0]
    assert claims.naive_degrades(_naive(edge[:-1] + [3.35]))["verdict"] == "not supported"
    assert claims.naive_degrades(_naive(edge[:-1] + [3.3]))["verdict"] == "supported"
    worse = edge[:5] + [3.84] + edge[6:-1] + [2.0]
    assert claims.naive_degrades(_naive(worse))["verdict"] == "not supported"
    # sigma = 0.06 is not "low": a bad 0.06 does not spoil "well"
    assert claims.naive_degrades(_naive(edge[:6] + [1.0] + edge[7:-1] + [2.0]))["verdict"] == (
        "supported"
    )


def test_both_perfect_reads_sigma_up_to_0_02_inclusive_and_99_percent():
    def at(rates):
        return claims.both_perfect_at_low_noise(
            _set(supporting(), ("table2", "evaluations", "naive@8s", "table2"), _t2(rates)),
            "rbf_best",
        )

    base = [1.0, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
    assert at(base)["verdict"] == "supported"
    assert at([1.0, 1.0, 0.99] + base[3:])["verdict"] == "supported"
    low = at([1.0, 1.0, 0.98] + base[3:])
    assert (low["verdict"], low["evidence"]) == (
        "not supported",
        "lowest rate at sigma <= 0.02: 98.0%",
    )


def test_fig2_compares_strictly_over_0_to_0_06():
    def at(rows):
        return claims.fig2_noise_lowers_equilibrium(
            _set(supporting(), ("fig2", "equilibria"), rows)
        )

    assert at([{"sigma": 0.0, "mean": 3.8}, {"sigma": 0.06, "mean": 3.8}])["verdict"] == (
        "not supported"
    )
    # 0.06 counts, 0.07 does not, sigma = 0 is not noisy
    rows = [{"sigma": 0.0, "mean": 3.8}, {"sigma": 0.06, "mean": 3.9}, {"sigma": 0.07, "mean": 1.0}]
    assert at(rows)["verdict"] == "not supported"
    rows = [{"sigma": 0.0, "mean": 3.8}, {"sigma": 0.061, "mean": 1.0}]
    assert at(rows)["evidence"] == "no noisy sigma results"
    rows = [{"sigma": 0.0, "mean": 3.8}, {"sigma": 0.0004, "mean": 1.0}]
    assert at(rows)["evidence"] == "no noisy sigma results"  # rounded to 3 places: sigma 0


def test_fig3_reads_positivity_on_0_to_3_and_slopes_on_3_to_3_9():
    s = np.arange(201) / 50.0  # 0, 0.02, ..., 4: 3.0 and 3.9 on the grid exactly

    def at(curves):
        d = _set(supporting(), ("fig3", "curve_s"), s.tolist())
        return claims.fig3_slopes(_set(d, ("fig3", "curves"), curves))

    steep, flat = (6.0 * (4.2 - s)).tolist(), (4.2 - s).tolist()
    assert at({"sigma = 0": [steep], "sigma = 0.08": [flat]})["verdict"] == "supported"
    # zero at s = 3 exactly: not positive on [0, 3]
    assert at({"sigma = 0": [(6.0 * (3.0 - s)).tolist()], "sigma = 0.08": [flat]})["verdict"] == (
        "not supported"
    )
    # negative beyond 3 only: still positive on [0, 3]
    assert at({"sigma = 0": [(6.0 * (3.01 - s)).tolist()], "sigma = 0.08": [flat]})["verdict"] == (
        "supported"
    )
    # equal slopes: not steeper
    assert at({"sigma = 0": [flat], "sigma = 0.08": [flat]})["verdict"] == "not supported"
    # the slope is taken on (3, 3.9) only, against s (not the index): steep outside that
    # window, flat inside, reads flat
    kink = np.where(s <= 3.0, 6.0 * (3.5 - s), 3.0 - 0.5 * (s - 3.0))
    kink = np.where(s >= 3.9, 2.55 - 6.0 * (s - 3.9), kink)
    mid = (3.0 * (4.2 - s) / 1.0).tolist()
    got = at({"sigma = 0": [kink.tolist()], "sigma = 0.08": [mid]})
    assert got["verdict"] == "not supported", got
    assert "sigma = 0: mean F' on (3, 3.9) = -0.500" in got["evidence"], got
    # a second sigma where one curve of two is non-positive on [0, 3]
    both = {"sigma = 0": [steep], "sigma = 0.08": [flat, (-1.0 + 0 * s).tolist()]}
    assert at(both)["verdict"] == "not supported"


def test_fig4_and_fig5_compare_strictly():
    d = supporting()
    same = _set(d, ("fig4", "means", "rbf_best"), [[-1.0, 0.0, 0.0]])
    assert claims.fig4_rbf_closer(same, "rbf_best")["verdict"] == "not supported"
    # the distance counts, not x alone: ends at (0.5, 2) is further than (-1, 0)
    far = _set(d, ("fig4", "means", "rbf_best"), [[0.5, 2.0, 0.0]])
    assert claims.fig4_rbf_closer(far, "rbf_best")["verdict"] == "not supported"
    tie = _set(d, ("fig5", "rbf_best", "successes"), 23)
    assert claims.fig5_more_successes(tie, "rbf_best")["verdict"] == "not supported"


def test_rbf_consistent_holds_at_3_7_exactly():
    rows = [3.99, 3.98, 3.97, 3.96, 3.94, 3.92, 3.88, 3.84, 3.80, 3.76, 3.7]
    d = _set(supporting(), ("table1", "evaluations", "rbf_best@8s", "table1"), _t1(rows))
    assert claims.rbf_consistent(d, "rbf_best")["verdict"] == "supported"


def test_beats_reads_only_sigma_0_07_and_above():
    """A loss at sigma 0.06 does not count; one at 0.07 does (Table I rows)."""
    d = supporting()
    worse = list(NAIVE_T1)
    worse[6] = 5.0  # the naive line far better at 0.06
    loss6 = _set(d, ("table1", "evaluations", "naive@8s", "table1"), _t1(worse))

    def beats(data):
        return _claim("beats_table1", data)["verdict"]

    assert beats(loss6) == "supported"
    worse = list(NAIVE_T1)
    worse[7] = 5.0
    assert beats(_set(d, ("table1", "evaluations", "naive@8s", "table1"), _t1(worse))) == (
        "not supported"
    )
    assert SIGMAS[7] == 0.07


LADDER = {
    "rows": [
        {"class": "bayes", "sigma": 0.1, "success8": 0.995, "se8": 0.001, "worst8": 0.99,
         "seeds8": [0.99, 1.0], "n": 4000},
        {"class": "steer", "sigma": 0.1, "success8": 0.86, "se8": 0.01, "worst8": 0.86,
         "seeds8": [0.86], "n": 4000},
        {"class": "bayes", "sigma": 0.2, "success8": 0.96, "se8": 0.01, "worst8": 0.94,
         "seeds8": [0.94, 0.96], "n": 4000},
    ]
}  # fmt: skip


def test_the_ladder_claims_say_their_targets_less_two_se():
    got = claims.ladder_claims({"ladder": LADDER})
    assert [(c["claim"], c["verdict"], c["evidence"]) for c in got] == [
        (
            "Ladder: the Bayesian seeker reaches >= 99% at sigma = 0.1 (Table II start, 8 s)",
            "supported",
            "99.5% ± 0.2 (2 SE) of 4000, worst seed 99.0%; target 99%",
        ),
        (
            "Ladder: decoupled speed and steering reaches >= 85% at sigma = 0.1 (Table II "
            "start, 8 s)",
            "not supported",
            "86.0% ± 2.0 (2 SE) of 4000; target 85%",
        ),
        (
            "Ladder: the Bayesian seeker reaches >= 93% at sigma = 0.2 (Table II start, 8 s)",
            "supported",
            "96.0% ± 2.0 (2 SE) of 4000, worst seed 94.0%; target 93%",
        ),
        (
            "Ladder: the moonshot: a learnt controller with memory >= 95% at 0.1 (Table II "
            "start, 8 s)",
            "not run",
            "no ladder trend at sigma 0.1 results",
        ),
        *(
            (
                f"Ladder: a learnt memory (recurrent, model-free) reaches >= {t}% at {s} "
                "(Table II start, 8 s)",
                "not run",
                f"no ladder recurrent at sigma {s} results",
            )
            for t, s in ((95, "0.1"), (85, "0.2"), (70, "0.4"))
        ),
    ]
    assert [c["verdict"] for c in claims.ladder_claims({})] == ["not run"] * 7
    full = claims.all_claims({**supporting(), "ladder": LADDER}, rbfs=("rbf_best",))
    assert [c["claim"] for c in full] == [c for c, _ in SUPPORTED] + [c["claim"] for c in got]


def test_the_swarm_claims_say_the_pattern_and_its_change():
    rows = [
        {"class": "2b", "expect": "cluster", "as_described": True, "R": [1.0, 0.8, 0.5],
         "change": -0.5, "change_se": 0.05, "pattern": "clustered"},
        {"class": "3b", "expect": "spread", "as_described": False, "R": [1.0, 1.02],
         "change": 0.02, "change_se": 0.05, "pattern": "no change"},
        {"class": "naive", "expect": None, "as_described": False, "R": [1.0, 1.0],
         "change": 0.0, "change_se": 0.05, "pattern": "no change"},
    ]  # fmt: skip
    got = claims.swarm_claims({"swarm_mutual": {"rows": rows}})
    assert [(c["claim"], c["verdict"], c["evidence"]) for c in got] == [
        (
            "Swarm: 2b vehicles seeing each other's light cluster (Braitenberg)",
            "supported",
            "Clark-Evans R 1.00 -> 0.50, change -0.50 ± 0.10 (2 SE): clustered",
        ),
        (
            "Swarm: 3b vehicles seeing each other's light spread (Braitenberg)",
            "not supported",
            "Clark-Evans R 1.00 -> 1.02, change +0.02 ± 0.10 (2 SE): no change",
        ),
    ]
    assert claims.swarm_claims({}) == []


def test_the_frontier_claim_lists_every_row():
    rows = [
        {"sigma": 0.08, "paper": 90.0, "best@8": 91.0, "margin@8": 2.0, "verdict@8": "within"},
        {"sigma": 0.1, "paper": 88.0, "best@8": 80.0, "margin@8": 3.0, "verdict@8": "beyond"},
    ]  # fmt: skip
    got = claims.frontier_attainable(_set(supporting(), ("frontier", "verdicts"), rows))
    assert got["verdict"] == "not supported"
    assert got["evidence"] == (
        "0.08: paper 90% vs best found 91.0% (margin 2.0, within); "
        "0.1: paper 88% vs best found 80.0% (margin 3.0, beyond)"
    )

"""The naive controller against the paper's Tables I and II (MODEL.md settings, 8 s)."""

import numpy as np
import pytest

from bvphys.analysis.evaluate import evaluate
from bvphys.model.controllers import LinearController
from bvphys.model.world import World

SIGMAS = [round(0.01 * i, 2) for i in range(11)]
PAPER_T1 = [3.979, 3.980, 3.985, 3.991, 3.979, 3.991, 3.711, 3.647, 2.967, 2.821, 2.415]
PAPER_T2 = [100, 100, 100, 100, 92, 90, 80, 68, 62, 54, 46]


@pytest.fixture(scope="module")
def table1():
    out = {}
    for backend in ("kinematic", "sde"):
        out[backend] = evaluate(
            World(),
            LinearController(),
            SIGMAS,
            start=(-2.8, 0.0, 0.0),
            trajectories=4000,
            duration=8.0,
            h=0.05,
            rng=np.random.default_rng(2019),
            backend=backend,
        )
    return out


@pytest.fixture(scope="module")
def table2():
    out = {}
    for backend in ("kinematic", "sde"):
        out[backend] = evaluate(
            World(),
            LinearController(),
            SIGMAS,
            start=(-2.8, 1.2, 0.0),
            trajectories=2000,
            duration=8.0,
            h=0.05,
            rng=np.random.default_rng(2020),
            backend=backend,
        )
    return out


def test_table1_naive_reproduces_the_paper(table1):
    ours = np.array([r["stimulus_at_mean_final_position"] for r in table1["kinematic"]])
    diff = ours - np.array(PAPER_T1)
    assert np.max(np.abs(diff)) < 0.35, diff
    assert np.sqrt(np.mean(diff**2)) < 0.15, diff


def test_table2_naive_reproduces_the_paper(table2):
    ours = np.array([100 * r["success_rate"] for r in table2["kinematic"]])
    assert np.max(np.abs(ours - np.array(PAPER_T2))) < 10, ours


def test_sde_and_kinematic_agree_for_the_naive_line(table1, table2):
    """For F = 4 - s the two models share their noise terms and differ in drift only at
    O(delta^2) (0.001 in S at sigma = 0). Tolerance: 4 combined standard errors of the two
    ensembles (treated as independent, which over-estimates the error since they share
    draws) plus 0.01 for the deterministic O(delta^2) difference."""
    for a, b in zip(table1["kinematic"], table1["sde"]):
        se = np.hypot(
            a["stimulus_at_mean_final_position_se"], b["stimulus_at_mean_final_position_se"]
        )
        gap = abs(a["stimulus_at_mean_final_position"] - b["stimulus_at_mean_final_position"])
        assert gap < 4 * se + 0.01, (a["sigma"], gap, se)
        se = np.hypot(a["mean_final_stimulus_se"], b["mean_final_stimulus_se"])
        assert abs(a["mean_final_stimulus"] - b["mean_final_stimulus"]) < 4 * se + 0.01
    for a, b in zip(table2["kinematic"], table2["sde"]):
        p = 0.5 * (a["success_rate"] + b["success_rate"])
        se = np.sqrt(2 * p * (1 - p) / 2000)
        assert abs(a["success_rate"] - b["success_rate"]) < 4 * se + 0.01, a["sigma"]

"""`evaluate` passes each of its arguments on, and `evaluate_times` has the defaults its
signature states, each seen in the numbers (a dropped argument would run its default).
Small runs; the same seed in every pair, so "equal" is bit for bit. Deterministic."""

from __future__ import annotations

import numpy as np

from bvphys.analysis.evaluate import Arrivals, evaluate, evaluate_times
from bvphys.model.controllers import LinearController
from bvphys.model.world import World

W, C = World(), LinearController()
KW = dict(start=(-2.8, 1.2, 0.0), trajectories=40, duration=4.0, rng=5)


def rows(ev):
    return [sorted((k, str(v)) for k, v in r.to_dict().items()) for r in ev]


def test_evaluate_passes_every_argument_on():
    base = evaluate(W, C, [0.1], **KW)
    for change in (
        {"h": 0.025},
        {"threshold": 3.9},
        {"engine": "numpy"},
        {"backend": "sde"},
        {"stay_window": 0.5},
    ):
        got = evaluate(W, C, [0.1], **KW, **change)
        kw = {k: v for k, v in KW.items() if k != "duration"}
        want = evaluate_times(W, C, [0.1], **kw, durations=[4.0], **change)[0]
        assert rows(got) == rows(want), change
        assert rows(got) != rows(base), change


def test_evaluate_times_defaults_are_its_signatures():
    kw = {k: v for k, v in KW.items() if k != "duration"}
    default = evaluate_times(W, C, [0.1], **kw, durations=[4.0])[0]
    explicit = evaluate_times(
        W, C, [0.1], **kw, durations=[4.0], h=0.05, backend="kinematic", engine="auto"
    )[0]
    assert rows(default) == rows(explicit)
    assert rows(default) == rows(evaluate(W, C, [0.1], **KW))


def test_arrivals_count_a_reading_at_the_threshold_as_a_success():
    """Table II's success is S >= 3.3 (MODEL.md), so a vehicle exactly on the level is in."""
    at = np.array([[0.0, np.sqrt((4.0 / 3.3 - 1.0) / 0.25), 0.0]])  # S = 3.3 there
    s = W.stimulus.value(at[:, 0], at[:, 1])
    arr = Arrivals(
        times=(1.0,),
        poses=at[None],
        low=s[None],
        lost=np.zeros((1, 1), dtype=bool),
        contacts=np.zeros(1, dtype=np.int64),
        state=None,  # type: ignore[arg-type]
    )
    level = float(s[0])
    assert arr.success(W, threshold=level)[0, 0]
    assert arr.stayed(threshold=level)[0, 0]
    assert not arr.success(W, threshold=np.nextafter(level, 5.0))[0, 0]
    np.testing.assert_array_equal(arr.stimulus(W), s[None])

"""The line's JSON form, the protocol's ``init`` and the top speeds, against what their
docstrings state (the values are the paper's line 4 - s or written out here).
Deterministic."""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.model.controllers import Connection, LinearController, RBFBatch, RBFController
from bvphys.model.filters import FilterState, SensorFilter


def test_the_naive_form_is_the_papers_line():
    c = LinearController.from_json({"type": "naive"})
    assert (c.a, c.s0, c.filter, c.wiring, c.v_max) == (1.0, 4.0, None, "ipsilateral", None)
    assert LinearController.from_json({}) == c  # the type defaults to a line of 4 - s
    assert LinearController.from_json({"type": "line"}) == c


def test_a_line_form_reads_every_key():
    c = LinearController.from_json(
        {"type": "line", "a": 2.5, "s0": 3.0, "filter": {"tau": 0.4}, "wiring": "contralateral",
         "v_max": 1.5}
    )  # fmt: skip
    assert (c.a, c.s0, c.wiring, c.v_max) == (2.5, 3.0, "contralateral", 1.5)
    assert c.filter == SensorFilter(0.4)
    n = LinearController.from_json({"type": "naive", "filter": {"tau": 0.4}, "v_max": 2.0})
    assert (n.a, n.s0, n.filter, n.v_max) == (1.0, 4.0, SensorFilter(0.4), 2.0)


RBF = {"type": "rbf", "centres": [0.0, 2.0, 4.0], "width": 1.5, "weights": [3.0, 2.0, 1.0]}


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"type": "naive", "a": 2.0}, "unknown key 'a' for a naive controller"),
        ({"type": "naive", "s0": 2.0}, "unknown key 's0' for a naive controller"),
        ({"type": "line", "b": 2.0}, "unknown key 'b' for a line controller"),
        ({"b": 2.0}, "unknown key 'b' for a line controller"),
        ({"type": "line", "a": "x"}, "a must be a number, got 'x'"),
        ({"type": "line", "s0": True}, "s0 must be a number, got True"),
        ({"type": "line", "v_max": "fast"}, "v_max must be a number, got 'fast'"),
        ({**RBF, "b": 1}, "unknown key 'b' for a rbf controller"),
        ({"type": "rbf", "width": 1.0, "weights": [1.0]}, 'a rbf controller needs "centres"'),
        ({"type": "rbf", "centres": [1.0], "weights": [1.0]}, 'a rbf controller needs "width"'),
        ({"type": "rbf", "centres": [1.0], "width": 1.0}, 'a rbf controller needs "weights"'),
        ({**RBF, "centres": 3}, "centres must be a list of numbers, got 3"),
        ({**RBF, "width": "w"}, "width must be a number, got 'w'"),
        ({**RBF, "weights": "w"}, "weights must be a list of numbers, got 'w'"),
        ({**RBF, "v_max": "fast"}, "v_max must be a number, got 'fast'"),
    ],
)
def test_a_bad_form_is_refused_by_name(data, message):
    cls = RBFController if data.get("type") == "rbf" else LinearController
    with pytest.raises(BvphysError) as err:
        cls.from_json(data)
    assert str(err.value) == message


def test_an_rbf_form_reads_every_key():
    c = RBFController.from_json(
        {**RBF, "filter": {"tau": 0.3}, "wiring": "contralateral", "v_max": 2.5, "seed": 4}
    )
    assert (c.centres, c.width, c.weights) == ((0.0, 2.0, 4.0), 1.5, (3.0, 2.0, 1.0))
    assert (c.filter, c.wiring, c.v_max) == (SensorFilter(0.3), "contralateral", 2.5)
    assert c.meta == {"seed": 4}
    plain = RBFController.from_json(RBF)
    assert (plain.filter, plain.wiring, plain.v_max, plain.meta) == (None, "ipsilateral", None, {})


def test_init_starts_a_filter_raw_from_the_first_readings():
    c = LinearController(filter=SensorFilter(0.5))
    readings = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    state = c.init(readings, 0.05)
    assert isinstance(state, FilterState)
    assert state.values.shape == (3, 2)
    assert np.all(np.isnan(state.values))  # raw: the first act takes its reading as it is
    assert LinearController().init(readings, 0.05) is None
    _, first = c.act(state, readings, 0.05)
    np.testing.assert_array_equal(first.values, readings)


def test_the_top_speed_is_the_largest_clipped_command():
    """``max(F, 0)`` on 201 points of [lo, hi]: the line 4 - s tops at 4 - lo; an RBF
    batch's at the largest of its rows, never below 0."""
    assert LinearController().top_speed(0.5, 3.0) == 3.5
    assert LinearController().top_speed(5.0, 6.0) == 0.0
    base = RBFController.fit_line()
    batch = RBFBatch.stack(base, np.stack([base.weights_array, 2 * base.weights_array]))
    s = np.linspace(0.0, 4.0, 201)
    want = max(float(np.max(base.F(s))), float(np.max(2 * base.F(s))))
    assert batch.top_speed(0.0, 4.0) == pytest.approx(want, rel=1e-12)
    assert RBFBatch.stack(base, -np.stack([base.weights_array])).top_speed(0.0, 4.0) == 0.0
    # the base class's speed is F clipped at 0 (a subclass that keeps it)
    assert issubclass(RBFBatch, Connection)
    np.testing.assert_array_equal(
        Connection.speed(base, np.array([0.0, 10.0])),
        np.maximum(base.F(np.array([0.0, 10.0])), 0.0),
    )


def test_new_weights_keep_the_rest_of_the_controller():
    base = RBFController.fit_line()
    c = RBFController(
        base.centres, base.width, base.weights, filter=SensorFilter(0.2), wiring="contralateral",
        v_max=2.5,
    )  # fmt: skip
    new = c.with_weights(2 * base.weights_array)
    assert (new.filter, new.wiring, new.v_max) == (SensorFilter(0.2), "contralateral", 2.5)
    np.testing.assert_array_equal(new.weights_array, 2 * base.weights_array)

import json

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.io.controllers import controller_from_json, load_controller
from bvphys.model.controllers import LinearController, RBFController


def random_rbf(seed=0):
    rng = np.random.default_rng(seed)
    base = RBFController.fit_line()
    return base.with_weights(base.weights_array + rng.normal(0, 0.5, base.n))


def test_naive_line():
    f = LinearController()
    s = np.array([0.0, 1.0, 4.0, 5.0])
    np.testing.assert_allclose(f.F(s), 4 - s)
    np.testing.assert_allclose(f.speed(s), [4, 3, 0, 0])  # clipped: never backwards
    np.testing.assert_allclose(f.dF(s), -1.0)


def test_rbf_grid_is_paper_layout():
    c = RBFController.fit_line()
    assert c.n == 11
    np.testing.assert_allclose(c.centres, np.linspace(0, 4, 11))
    assert c.width == pytest.approx(0.4)


def test_initial_fit_is_the_least_squares_fit_of_the_line():
    c = RBFController.fit_line()
    s = np.linspace(0, 4, 401)
    resid = c.F(s) - (4 - s)
    # optimality: the residual is orthogonal to every basis function
    assert np.max(np.abs(c.basis(s).T @ resid)) < 1e-8 * len(s)
    # and it is close: width = spacing Gaussians leave an edge wiggle at s = 0 only
    assert np.sqrt(np.mean(resid**2)) < 0.03
    assert np.max(np.abs(resid[s >= 1])) < 0.035


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rbf_derivatives_match_finite_differences(seed):
    c = random_rbf(seed)
    s = np.linspace(-0.5, 4.5, 77)
    e = 1e-5
    np.testing.assert_allclose(c.dF(s), (c.F(s + e) - c.F(s - e)) / (2 * e), atol=1e-7)
    np.testing.assert_allclose(c.d2F(s), (c.dF(s + e) - c.dF(s - e)) / (2 * e), atol=1e-6)


def test_rbf_is_vectorised_over_any_shape():
    c = random_rbf()
    s = np.linspace(0, 4, 24).reshape(2, 3, 4)
    assert c.F(s).shape == (2, 3, 4)
    np.testing.assert_allclose(c.F(s).ravel(), c.F(s.ravel()))


def test_json_round_trip(tmp_path):
    c = random_rbf()
    p = tmp_path / "c.json"
    p.write_text(json.dumps(c.to_json()))
    back = load_controller(p)
    assert back == c
    assert controller_from_json({"type": "naive"}) == LinearController()
    assert controller_from_json({"type": "line", "a": 0.5}) == LinearController(0.5)


@pytest.mark.parametrize(
    "doc, fragment",
    [
        ({"type": "rbf", "centres": [0, 1], "width": 0.4, "weights": [1]}, "one entry per"),
        ({"type": "rbf", "centres": [0, 1], "width": -1, "weights": [1, 2]}, "width"),
        ({"type": "mlp"}, "unknown controller 'mlp'"),
        ([1, 2], "JSON object"),
        ({"type": "rbf", "centres": [0, 1], "width": 0.4}, "weights"),
        ({"type": "naive", "bogus": 1}, "unknown key"),
    ],
)
def test_bad_controller_json(doc, fragment):
    with pytest.raises(BvphysError, match=fragment):
        controller_from_json(doc)


def test_not_json_file(tmp_path):
    p = tmp_path / "w.json"
    p.write_text("{not json")
    with pytest.raises(BvphysError, match="not valid JSON"):
        load_controller(p)
    with pytest.raises(BvphysError, match="not found"):
        load_controller(tmp_path / "missing.json")


def test_only_the_papers_naive_line_is_written_as_naive():
    """``to_json``: (a, s0) = (1, 4) is the paper's naive line; any other line keeps its
    numbers (a file that said "naive" for 2 (4 - s) would load as another controller)."""
    assert LinearController().to_json() == {"type": "naive"}
    assert LinearController(2.0, 4.0).to_json() == {"type": "line", "a": 2.0, "s0": 4.0}
    assert LinearController(1.0, 5.0).to_json() == {"type": "line", "a": 1.0, "s0": 5.0}


def test_a_batch_has_the_derivatives_of_its_controllers():
    """``RBFBatch``: row b's F, F' and F'' are those of controller b (F'' used by eq. 4)."""
    from bvphys.model.controllers import RBFBatch

    ctrls = [random_rbf(1), random_rbf(2), random_rbf(3)]
    batch = RBFBatch.stack(ctrls[0], np.array([c.weights_array for c in ctrls]))
    s = np.array([[0.3, 1.1], [2.2, 3.9], [3.3, 0.05]])
    for name in ("F", "dF", "d2F"):
        got = getattr(batch, name)(s)
        want = np.array([getattr(c, name)(s[b]) for b, c in enumerate(ctrls)])
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)


def test_speed_is_f_clipped_at_zero_for_every_connection():
    """``speed(s) = max(F(s), 0)``, shaped like s, for a line, an RBF and a batch."""
    from bvphys.model.controllers import RBFBatch

    s = np.array([[0.5, 3.9], [4.2, 6.0]])
    line, rbf = LinearController(2.0, 4.0), random_rbf(4)
    batch = RBFBatch.stack(rbf, np.array([rbf.weights_array, -rbf.weights_array]))
    for ctrl in (line, rbf, batch):
        f = ctrl.F(s)
        assert (f < 0).any() and (f > 1).any()  # both sides of the clip
        np.testing.assert_array_equal(ctrl.speed(s), np.where(f > 0, f, 0.0))


def test_filtering_without_a_filter_is_refused():
    with pytest.raises(BvphysError, match=r"^this controller filters nothing at this step size$"):
        LinearController().filtered(np.zeros((2, 2)), np.ones((2, 2)), 0.05)


def test_integer_readings_give_float_derivatives():
    line = LinearController(0.3, 4.0)
    s = np.array([1, 2, 5])
    np.testing.assert_array_equal(line.dF(s), [-0.3, -0.3, -0.3])
    assert line.d2F(s).dtype == np.float64 and line.dF(s).dtype == np.float64
    np.testing.assert_array_equal(line.d2F(s), [0.0, 0.0, 0.0])
    assert line.d2F(s).shape == (3,) and line.dF(s).shape == (3,)


def test_an_rbfs_json_keeps_its_meta_but_not_over_its_own_fields():
    base = RBFController.fit_line()
    ctrl = RBFController(
        base.centres, base.width, base.weights, {"seed": 3, "width": 99.0, "filter": "x"}
    )
    out = ctrl.to_json()
    assert out["seed"] == 3 and out["width"] == base.width and "filter" not in out


def test_a_batch_refuses_taus_of_the_wrong_shape():
    from bvphys.model.controllers import RBFBatch

    base = RBFController.fit_line()
    w = np.tile(base.weights_array, (3, 1))
    with pytest.raises(BvphysError, match=r"^batch taus must be \(3,\), got \(2,\)$"):
        RBFBatch.stack(base, w, np.array([0.5, 0.8]))
    batch = RBFBatch.stack(base, w.astype(np.float32), [1, 2, 3])
    assert batch.weights.dtype == np.float64 and batch.filter_taus(3).dtype == np.float64


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"centres": ()}, "RBF centres must be a non-empty list of numbers"),
        ({"centres": ((1.0, 2.0),)}, "RBF centres must be a non-empty list of numbers"),
        (
            {"weights": (1.0, 2.0, 3.0)},
            "RBF weights must have one entry per centre: 3 weights, 2 centres",
        ),
        (
            {"centres": (0.0, 2e6)},
            "RBF centres and weights must be finite numbers of at most 1e+06",
        ),
        (
            {"weights": (0.0, np.nan)},
            "RBF centres and weights must be finite numbers of at most 1e+06",
        ),
        ({"width": 1e-7}, "RBF width must be in [1e-06, 1e+06], got 1e-07"),
        ({"width": 2e6}, "RBF width must be in [1e-06, 1e+06], got 2000000.0"),
    ],
)
def test_a_bad_rbf_is_refused_with_its_line(kw, message):
    import re

    args = dict(centres=(0.0, 1.0), width=0.5, weights=(1.0, -1.0)) | kw
    with pytest.raises(BvphysError, match=f"^{re.escape(message)}$"):
        RBFController(**args)


def test_an_rbf_at_its_edges_and_as_it_stores_itself():
    RBFController((1e6, -1e6), 1e-6, (1e6, -1e6))
    RBFController((0.5,), 1e6, (2.0,))  # one centre
    r = RBFController([0, 1], 0.5, np.array([1, 2]))
    assert r.centres == (0.0, 1.0) and r.weights == (1.0, 2.0)
    assert isinstance(r.centres, tuple) and isinstance(r.weights[0], float)


def test_the_grid_spans_zero_to_s_max():
    c, w = RBFController.grid(5, 6.0)
    np.testing.assert_array_equal(c, [0.0, 1.5, 3.0, 4.5, 6.0])
    assert w == 1.5
    c2, w2 = RBFController.grid(2, 3.0)
    np.testing.assert_array_equal(c2, [0.0, 3.0]) and w2 == 3.0
    with pytest.raises(BvphysError, match=r"^an RBF needs at least 2 neurons, got 1$"):
        RBFController.grid(1)
    fit = RBFController.fit_line(7, 6.0)
    assert fit.centres[-1] == 6.0 and fit.width == 1.0


def test_new_weights_keep_the_filter_and_the_wiring():
    from bvphys.model.filters import SensorFilter

    base = RBFController.fit_line()
    r = RBFController(
        base.centres, base.width, base.weights, filter=SensorFilter(0.8), wiring="contralateral"
    )
    w = r.with_weights(np.arange(base.n))
    assert w.filter == SensorFilter(0.8) and w.wiring == "contralateral"
    assert w.weights == tuple(float(i) for i in range(base.n))


def test_a_bad_wiring_or_line_is_refused_with_its_line():
    import re

    with pytest.raises(
        BvphysError,
        match=r"^wiring must be one of ipsilateral, contralateral, got 'diagonal'$",
    ):
        LinearController(wiring="diagonal")
    LinearController(1e6, -1e6)  # the edges
    for a, s0 in ((2e6, 4.0), (1.0, -2e6), (np.nan, 4.0), (1.0, np.inf)):
        msg = f"a line needs finite a and s0 of at most 1e+06 in size, got a = {a}, s0 = {s0}"
        with pytest.raises(BvphysError, match=f"^{re.escape(msg)}$"):
            LinearController(a, s0)


def test_a_filter_of_unit_gain_keeps_no_memory():
    """tau <= h gives K = 1, the raw reading: nothing is remembered between steps (and
    the same vehicle with tau > h does remember)."""
    from bvphys.model.filters import SensorFilter

    assert LinearController(filter=SensorFilter(0.05)).init(np.zeros((3, 2)), 0.05) is None
    assert LinearController(filter=SensorFilter(0.05)).filter_gains(3, 0.1) is None
    assert LinearController(filter=SensorFilter(0.5)).init(np.zeros((3, 2)), 0.05) is not None
    np.testing.assert_array_equal(
        LinearController(filter=SensorFilter(0.5)).filter_gains(2, 0.05), [0.1, 0.1]
    )


def test_top_speed_is_the_largest_command_on_201_points():
    """``top_speed(lo, hi)`` is ``max(F(s), 0)`` on 201 points of ``[lo, hi]`` (its
    docstring): a narrow bump of height 2 centred on the grid's middle point is found at
    its top; on 202 points, or numpy's default 50, the grid misses the top by 0.5% and 8%."""
    bump = RBFController((1.0,), 0.05, (2.0,))
    assert bump.top_speed(0.0, 2.0) == 2.0
    assert float(np.max(bump.speed(np.linspace(0.0, 2.0, 202)))) < 1.995
    below = RBFController((1.0,), 0.05, (-2.0,))
    assert below.top_speed(0.0, 2.0) == 0.0  # a wheel never runs backwards

"""Every figure renders to a PNG of the right size that is not blank."""

import numpy as np
import pytest
from PIL import Image

from bvphys.model.stimulus import Stimulus
from bvphys.viz import plots


def check_png(path, min_w=300, min_h=200):
    im = np.asarray(Image.open(path).convert("L"), dtype=float)
    assert im.shape[0] >= min_h and im.shape[1] >= min_w
    assert im.std() > 5  # not blank: real contrast in the picture
    assert np.mean(im < 250) > 0.02  # something is drawn beyond the white background


@pytest.fixture
def rng():
    return np.random.default_rng(0)


def test_all_figures(tmp_path, rng):
    s = np.linspace(0, 4, 50)
    t = np.linspace(0, 20, 41)
    m = np.column_stack([-2.8 + 2.8 * (1 - np.exp(-t / 3)), 0.01 * t, 0.0 * t])
    paths = np.cumsum(rng.normal(0, 0.05, (41, 10, 3)), axis=0) + np.array([-2.8, 1.2, 0.0])
    figs = {
        "history": plots.history_figure(
            [
                {"iteration": k, "return": float(k), "grad_norm": 1.0, "c_k": 0.7 / k**0.1}
                for k in range(1, 30)
            ]
        ),
        "fig2": plots.fig2_figure(
            np.linspace(0, 0.1, 5), np.full(5, 3.7), np.full(5, 3.6), np.full(5, 3.8)
        ),
        "fig3": plots.fig3_figure(
            s, {"sigma = 0": np.array([4 - s, 3.9 - s]), "sigma = 0.08": np.array([3 - 0.7 * s])}
        ),
        "fig4": plots.fig4_figure(t, {"naive": m, "rbf": m * 0.9}, m * 0.8, 0.08),
        "fig5": plots.fig5_figure(Stimulus(), paths, np.ones(10, bool), (-2.8, 1.2), "5/10"),
    }
    for name, fig in figs.items():
        out = plots.save_figure(fig, tmp_path / name)
        assert [p.rsplit(".", 1)[1] for p in out] == ["png", "pdf"]
        check_png(out[0])


# -- the plotted data read back (issue 23: the figures were checked for size and contrast
# only). Each figure is built from known data and its artists are read: the curves equal
# the data, the axes and the legends say what they show.


def _lines(ax):
    return {ln.get_label(): ln for ln in ax.get_lines()}


def test_fig2_plots_the_mean_and_the_band_it_is_given():
    sig = np.linspace(0, 0.1, 5)
    mean, lo, hi = np.array([3.9, 3.8, 3.7, 3.6, 3.5]), np.full(5, 3.4), np.full(5, 4.0)
    ax = plots.fig2_figure(sig, mean, lo, hi, {"0.05": 3.7}).axes[0]
    ln = _lines(ax)
    np.testing.assert_array_equal(ln["mean"].get_xdata(), sig)
    np.testing.assert_array_equal(ln["mean"].get_ydata(), mean)
    np.testing.assert_array_equal(ln["paper (quoted values)"].get_ydata(), [3.7])
    band = ax.collections[0].get_paths()[0].vertices
    assert band[:, 1].min() == pytest.approx(3.4) and band[:, 1].max() == pytest.approx(4.0)
    assert ax.get_xlabel() == "sensor noise sigma" and "equilibrium" in ax.get_ylabel()
    legend = {t.get_text() for t in ax.get_legend().get_texts()}
    assert {"mean", "min-max over runs", "ideal S = 3.99", "paper (quoted values)"} <= legend


def test_fig3_plots_each_curve_and_the_naive_line():
    s = np.linspace(0, 4, 50)
    a, b = 4 - s, 3 - 0.7 * s
    ax = plots.fig3_figure(s, {"sigma = 0": np.array([a]), "sigma = 0.08": np.array([b])}).axes[0]
    ln = _lines(ax)
    np.testing.assert_array_equal(ln["sigma = 0"].get_ydata(), a)
    np.testing.assert_array_equal(ln["sigma = 0.08"].get_ydata(), b)
    np.testing.assert_allclose(ln["naive 4 - s"].get_ydata(), 4 - s)
    assert ax.get_xlabel() == "stimulus s" and ax.get_ylabel() == "wheel speed F(s)"


def test_fig4_plots_x_y_theta_in_order_with_the_reference():
    t = np.linspace(0, 2, 11)
    m = np.column_stack([t, 2 * t, -t])
    ref = np.column_stack([t + 1, 2 * t + 1, -t + 1])
    fig = plots.fig4_figure(t, {"naive": m}, ref, 0.08)
    for i, (ax, name) in enumerate(zip(fig.axes, ("x", "y", "theta"))):
        ln = _lines(ax)
        np.testing.assert_array_equal(ln["naive"].get_ydata(), m[:, i])  # not transposed
        np.testing.assert_array_equal(ln["noise-free (moments)"].get_ydata(), ref[:, i])
        assert ax.get_ylabel() == name
    assert fig.axes[-1].get_xlabel() == "time" and "0.08" in fig.axes[0].get_title()


def test_fig5_draws_exactly_the_successful_paths():
    rng = np.random.default_rng(1)
    paths = np.cumsum(rng.normal(0, 0.05, (21, 6, 3)), axis=0) + np.array([-2.8, 1.2, 0.0])
    success = np.array([True, False, True, False, False, True])
    ax = plots.fig5_figure(Stimulus(), paths, success, (-2.8, 1.2), "3/6").axes[0]
    white = [ln for ln in ax.get_lines() if ln.get_color() == "white"]
    assert len(white) == 3
    for ln, b in zip(white, np.flatnonzero(success)):
        np.testing.assert_array_equal(ln.get_xdata(), paths[:, b, 0])
        np.testing.assert_array_equal(ln.get_ydata(), paths[:, b, 1])
    assert ax.get_title() == "3/6" and ax.get_xlim() == (-3.2, 3.2)


def test_frontier_plots_the_points_the_hull_and_the_paper():
    pts = [
        {"weights": (1.0, 0.0), "success@8": 0.8, "success@20": 0.3},
        {"weights": (0.0, 1.0), "success@8": 0.5, "success@20": 0.9},
        {"weights": (1.0, 1.0), "success@8": 0.4, "success@20": 0.4},  # beaten: off the hull
    ]
    lines = [{"success@8": 0.6, "success@20": 0.7}]
    refs = [{"name": "naive", "success@8": 0.47, "success@20": 0.6}]
    ax = plots.frontier_figure(pts, lines, refs, 88.0, "f").axes[0]
    offsets = np.vstack([c.get_offsets() for c in ax.collections[:3]])
    np.testing.assert_allclose(sorted(map(tuple, offsets)), [(40, 40), (50, 90), (80, 30)])
    hull = _lines(ax)["frontier found"]
    assert sorted(zip(hull.get_xdata(), hull.get_ydata())) == [(50, 90), (80, 30)]
    assert _lines(ax)["paper's RBF (88%, Table II)"].get_xdata()[0] == 88.0
    assert ax.get_xlabel() == "success at 8 s (%)" and ax.get_ylabel() == "success at 20 s (%)"

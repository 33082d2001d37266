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

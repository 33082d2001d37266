"""Learning the sensor filter's time constant with the weights (issue 17), both optimisers."""

import json

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.io.scenario import parse_scenario
from bvphys.io.training import train_params
from bvphys.learn.trainer import Trainer

SETTINGS = {
    "spsa": {
        "preset": "quick",
        "iterations": 6,
        "episodes": 24,
        "spsa": {"c0": 0.2, "alpha": 0.05},
    },
    "cmaes": {"preset": "quick-cmaes", "iterations": 6, "episodes": 24, "cmaes": {"population": 6}},
}


def params(optimizer, **extra):
    return train_params({**SETTINGS[optimizer], "filter_tau": 0.8, "learn_tau": True, **extra})


@pytest.mark.parametrize("optimizer", ["spsa", "cmaes"])
def test_tau_is_learnt_and_written_with_the_controller(tmp_path, optimizer):
    sc = parse_scenario({"noise": {"sigma": 0.08}})
    ctrl = Trainer(sc, params(optimizer), 2, tmp_path).run()
    assert ctrl.filter is not None and ctrl.filter.tau != 0.8  # it moved
    saved = json.loads((tmp_path / "controller.json").read_text())
    assert saved["filter"] == {"tau": ctrl.filter.tau}
    header = (tmp_path / "history.csv").read_text().splitlines()[0].split(",")
    assert "tau" in header


@pytest.mark.parametrize("optimizer", ["spsa", "cmaes"])
def test_resume_with_a_learnt_tau_is_bit_identical(tmp_path, optimizer, monkeypatch):
    sc = parse_scenario({"noise": {"sigma": 0.08}})
    real = Trainer.iteration

    def interrupted(self, state):
        if state.k == 4:
            raise KeyboardInterrupt
        real(self, state)

    p = params(optimizer, checkpoint_every=2)
    full = Trainer(sc, p, 3, tmp_path / "full").run()
    monkeypatch.setattr(Trainer, "iteration", interrupted)
    with pytest.raises(KeyboardInterrupt):
        Trainer(sc, p, 3, tmp_path / "part").run()
    monkeypatch.setattr(Trainer, "iteration", real)
    out = Trainer(sc, p, 3, tmp_path / "part").run(resume=True)
    assert out.weights == full.weights and out.filter == full.filter


def test_a_fixed_filter_trains_the_weights_only(tmp_path):
    sc = parse_scenario({"noise": {"sigma": 0.08}})
    p = train_params({**SETTINGS["cmaes"], "filter_tau": 0.5})
    ctrl = Trainer(sc, p, 2, tmp_path).run()
    assert ctrl.filter is not None and ctrl.filter.tau == 0.5


@pytest.mark.parametrize(
    "bad", [{"learn_tau": True}, {"filter_tau": -0.5}, {"filter_tau": float("nan")}]
)
def test_bad_filter_settings_are_refused(bad):
    with pytest.raises(BvphysError, match="tau"):
        train_params(bad)


def test_learnt_tau_stays_in_its_bounds():
    from bvphys.learn.objective import LOG_TAU_BOUNDS, split_theta

    theta = np.zeros((3, 12))
    theta[:, -1] = [-50.0, 0.0, 50.0]
    _, taus = split_theta(theta, 11, "rbf", True)
    assert np.allclose(np.log(taus), [LOG_TAU_BOUNDS[0], 0.0, LOG_TAU_BOUNDS[1]])

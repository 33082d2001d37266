"""Braitenberg's family (issue 24, its first rung): ipsilateral or contralateral wiring,
F decreasing (inhibitory) or increasing (excitatory): vehicles 2a, 2b, 3a, 3b, and why
3a is the one that stops at the source.

The expected behaviour is Braitenberg's (Vehicles, 1984), worked out from the wiring by
hand: with the source on the vehicle's left the left sensor reads more, so

- 3a (ipsilateral, F decreasing): the left wheel is slower, the vehicle turns left,
  towards the source, and slows as S grows: it comes to rest at it;
- 3b (contralateral, decreasing): the right wheel is slower, it turns right, away;
- 2a (ipsilateral, F increasing): the left wheel is faster, it turns right, away;
- 2b (contralateral, increasing): the right wheel is faster, it turns left, towards the
  source, and speeds up as S grows: it drives through it and away.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from bvphys.cli import main
from bvphys.errors import BvphysError
from bvphys.io.controllers import controller_from_json
from bvphys.model.controllers import LinearController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

VEHICLES = {
    "3a": LinearController(),  # F = 4 - s
    "3b": LinearController(wiring="contralateral"),
    "2a": LinearController(a=-1.0, s0=0.0),  # F = s
    "2b": LinearController(a=-1.0, s0=0.0, wiring="contralateral"),
}
#: the turn towards (+1) or away from (-1) a source on the left, by hand (docstring)
TOWARDS = {"3a": +1, "3b": -1, "2a": -1, "2b": +1}


def test_contralateral_crosses_the_commands_exactly():
    readings = np.array([[3.0, 1.0], [0.5, 2.5]])
    ipsi, _ = VEHICLES["3a"].act(None, readings, 0.05)
    contra, _ = VEHICLES["3b"].act(None, readings, 0.05)
    np.testing.assert_array_equal(contra, ipsi[:, ::-1])


@pytest.mark.parametrize("name", list(VEHICLES))
def test_each_vehicle_turns_as_its_wiring_says(name):
    """At (0, -2) heading +x the source (origin) is on the left: one noise-free step."""
    roll = simulate(World(), VEHICLES[name], np.array([[0.0, -2.0, 0.0]]), 0.05, 0.05, 0)
    turn = roll.final_poses[0, 2]
    assert np.sign(turn) == TOWARDS[name], turn


def _run(name, sigma=0.02, n=200, t=8.0):
    return simulate(
        World(), VEHICLES[name], np.tile([-2.8, 1.2, 0.0], (n, 1)), t, 0.05, 7, sigma=sigma
    )


def test_only_3a_comes_to_rest_at_the_source():
    """From the Table II start, 8 s, sigma 0.02 (seed 7, 200 vehicles): 3a ends at the
    source (true S >= 3.3) and slow; 2b reaches it but drives through (its best S along
    the way is far above its final one); 2a and 3b turn away (they end lower than they
    started)."""
    stim = World().stimulus
    s0 = float(stim.value(np.array(-2.8), np.array(1.2)))
    out = {}
    for name in VEHICLES:
        roll = _run(name)
        path_s = stim.value(roll.poses[..., 0], roll.poses[..., 1])  # (T+1, B)
        out[name] = (path_s[-1], path_s.max(axis=0), roll.wheel_speeds[-1].mean(axis=1))
    final, best, speed = out["3a"]
    assert np.mean(final >= 3.3) > 0.95 and np.median(speed) < 0.5
    final, best, speed = out["2b"]
    assert np.mean(best >= 3.3) > 0.9 and np.median(final) < np.median(best) - 1.0
    for name in ("2a", "3b"):
        assert np.median(out[name][0]) < s0, name


def test_backends_that_cannot_model_a_contralateral_vehicle_refuse_it():
    p0 = np.array([[-2.8, 1.2, 0.0]])
    with pytest.raises(BvphysError, match="ipsilateral"):
        simulate(World(), VEHICLES["2b"], p0, 1.0, 0.05, 0, backend="sde")
    with pytest.raises(BvphysError, match="compiled kernels"):
        simulate(World(), VEHICLES["2b"], p0, 1.0, 0.05, 0, engine="compiled")
    auto = simulate(World(), VEHICLES["2b"], p0, 1.0, 0.05, 0, sigma=0.1)  # numpy engine
    ref = simulate(World(), VEHICLES["2b"], p0, 1.0, 0.05, 0, sigma=0.1, engine="numpy")
    # auto's numpy loop takes the compiled twin of the step noise (a few ulp off numpy's)
    np.testing.assert_allclose(auto.final_poses, ref.final_poses, rtol=0, atol=1e-12)
    # the physics backend drives the crossed wheels too: it turns the same way (towards)
    side = np.array([[0.0, -2.0, 0.0]])
    phys = simulate(World(), VEHICLES["2b"], side, 0.5, 0.05, 0, backend="physics")
    assert phys.final_poses[0, 2] > 0


def test_wiring_round_trips_through_json_and_is_checked():
    ctrl = VEHICLES["2b"]
    back = controller_from_json(json.loads(json.dumps(ctrl.to_json())))
    assert back == ctrl and back.wiring == "contralateral"
    with pytest.raises(BvphysError, match="wiring"):
        LinearController(wiring="crossed")


def test_the_cli_takes_a_wiring_and_refuses_it_on_sde(capsys):
    argv = ["evaluate", "--sigma", "0.02", "--vehicles", "50", "--wiring", "contralateral"]
    assert main([*argv, "--start", "-2.8", "1.2", "0", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["controller"]["wiring"] == "contralateral"
    assert main([*argv, "--backend", "sde", "--quiet"]) == 2
    assert "ipsilateral" in capsys.readouterr().err

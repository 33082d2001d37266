"""Every default the specification states, held to the number it states (issue 35's
constants): the paper (Sec. II-III) and MODEL.md, written out here, not read from the
code. A default changed by accident (or by the mutation run's constants pass) fails
here even where every other check is self-consistent (the heading's spread, say, uses
the code's own wheelbase on both sides). Deterministic."""

from __future__ import annotations

import math

from bvphys.analysis.evaluate import STAY_WINDOW
from bvphys.model.controllers import PAPER_NEURONS, LinearController, RBFController
from bvphys.model.params import SUCCESS_THRESHOLD, NoiseParams, PhysicsParams, VehicleParams
from bvphys.model.stimulus import PAPER_ETA, PAPER_G0, Source
from bvphys.model.swarm import VehicleLight
from bvphys.sim.rollout import Rollout


def test_the_vehicle_is_the_papers_and_model_mds():
    v = VehicleParams()
    assert v.delta == 0.1  # the paper: sensors delta = 0.1 apart (MODEL.md)
    assert v.wheelbase == 0.045  # MODEL.md: "Wheelbase d = 0.045" (fitted to Tables I, II)


def test_the_field_is_the_papers():
    s = Source()
    assert (PAPER_G0, PAPER_ETA) == (4.0, 0.25)  # S = 4 / (1 + 0.25 |x|^2)
    assert (s.g0, s.eta, s.centre) == (4.0, 0.25, (0.0, 0.0))
    assert (s.a11, s.a12, s.a22) == (1.0, 0.0, 1.0)  # A = I


def test_the_noise_is_the_papers_constant_form_and_off_by_default():
    n = NoiseParams()
    assert (n.form, n.sigma, n.offset, n.slope) == ("constant", 0.0, 1.0, 0.0)


def test_success_and_the_stay_window_are_model_mds():
    assert SUCCESS_THRESHOLD == 3.3  # MODEL.md, Table II: true S >= 3.3
    assert STAY_WINDOW == 2.0  # MODEL.md: "S >= 3.3 over the last 2 s"


def test_the_controllers_are_the_papers():
    naive = LinearController()
    assert (naive.a, naive.s0) == (1.0, 4.0)  # F(s) = 4 - s (Sec. III)
    assert PAPER_NEURONS == 11 and RBFController.fit_line().n == 11  # 11 neurons
    assert Rollout.__dataclass_fields__["h"].default == 0.05  # h = 0.05 (Sec. III)


def test_the_body_and_its_light_are_model_mds():
    p = PhysicsParams()
    assert (p.radius, p.mass) == (0.03, 0.5)  # MODEL.md, Swarms: disc radius 0.03, mass 0.5
    light = VehicleLight()
    assert (light.g0, light.eta) == (1.0, 10.0)  # MODEL.md: g_v = 1, eta_v = 10
    assert math.isclose(1 / math.sqrt(light.eta), 0.316, abs_tol=1e-3)  # half height ~0.3

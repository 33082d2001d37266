"""Eq. (11)'s step reward (`bvphys.sim.episodes.step_reward`) by hand: ``(s_l + s_r) h``
from the noisy readings, zero while the wheels do not move the vehicle forward (the
paper, the default), or earned whatever the wheels do. Deterministic."""

from __future__ import annotations

import numpy as np

from bvphys.sim.episodes import step_reward

READINGS = np.array([[3.0, 3.5], [1.0, 0.5], [2.0, 2.0], [0.25, 4.0]])
#: forward, backward (v_l + v_r < 0), standing (= 0), turning on the spot forward-free
WHEELS = np.array([[1.0, 2.0], [-1.0, -0.5], [0.0, 0.0], [1.5, -1.5]])


def test_only_forward_motion_earns_by_default():
    got = step_reward(READINGS, WHEELS, 0.05)
    np.testing.assert_array_equal(got, [6.5 * 0.05, 0.0, 0.0, 0.0])


def test_every_step_earns_without_moving_only():
    got = step_reward(READINGS, WHEELS, 0.05, moving_only=False)
    np.testing.assert_array_equal(got, [6.5 * 0.05, 1.5 * 0.05, 4.0 * 0.05, 4.25 * 0.05])

"""The unicycle of vehicle 3a (`bvphys.model.drive.unicycle_step`, MODEL.md) while it
turns: one step is exactly the Euler chord, the heading is exact, and over a fixed time
the position converges to the exact arc at first order in h (issue 35).

Deterministic (no noise); the tolerances are derived below, not measured.
"""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.model.drive import unicycle_step

D = 0.045  # MODEL.md's wheelbase
WHEELS = np.array([[0.8, 1.1]])  # right faster: turns counter-clockwise
V, OMEGA = 0.95, 0.3 / D  # (v_l + v_r) / 2, (v_r - v_l) / d
START = np.array([[-2.8, 1.2, 0.4]])
T = 0.5


def _exact(t: float) -> np.ndarray:
    x, y, th = START[0]
    r = V / OMEGA
    return np.array(
        [
            x + r * (np.sin(th + OMEGA * t) - np.sin(th)),
            y - r * (np.cos(th + OMEGA * t) - np.cos(th)),
            th + OMEGA * t,
        ]
    )


def _euler(n: int, step=unicycle_step) -> np.ndarray:
    pose = START.copy()
    for _ in range(n):
        pose = step(pose, WHEELS, D, T / n)
    return pose[0]


def _heading_first(poses: np.ndarray, wheels: np.ndarray, d: float, h: float) -> np.ndarray:
    """A planted error: the heading turned before the move (semi-implicit Euler)."""
    out = poses.copy()
    out[:, 2] = poses[:, 2] + (wheels[:, 1] - wheels[:, 0]) / d * h
    v = 0.5 * (wheels[:, 0] + wheels[:, 1])
    out[:, 0] = poses[:, 0] + v * np.cos(out[:, 2]) * h
    out[:, 1] = poses[:, 1] + v * np.sin(out[:, 2]) * h
    return out


def _one_step_is_the_chord(step) -> bool:  # type: ignore[no-untyped-def]
    h = 0.05
    got = step(START, WHEELS, D, h)[0]
    x, y, th = START[0]
    want = [x + V * np.cos(th) * h, y + V * np.sin(th) * h, th + OMEGA * h]
    return bool(np.allclose(got, want, rtol=0, atol=1e-15))


def test_one_step_is_the_euler_chord_with_the_wheel_mapping() -> None:
    """v = (v_l + v_r) / 2 along the old heading, omega = (v_r - v_l) / d (right wheel
    faster turns counter-clockwise); exact to rounding (a few ulps of 3)."""
    assert _one_step_is_the_chord(unicycle_step)


def test_the_planted_heading_first_step_is_caught() -> None:
    assert not _one_step_is_the_chord(_heading_first)


def _leading_error(step, n: int) -> float:  # type: ignore[no-untyped-def]
    """How far Euler's position after ``n`` steps is from the exact arc *plus* its
    leading error, relative to that error. Euler's position is a left Riemann sum of
    ``v (cos, sin)(theta(t))`` (the heading is exact), so by Euler-Maclaurin
    ``euler - exact = -(v h / 2) (cos, sin)(theta) |_0^T + O(h^2)``: the remainder is
    O(h) relative to the leading term."""
    h = T / n
    th0, th1 = START[0, 2], START[0, 2] + OMEGA * T
    lead = -0.5 * V * h * np.array([np.cos(th1) - np.cos(th0), np.sin(th1) - np.sin(th0)])
    pose = START.copy()
    for _ in range(n):
        pose = step(pose, WHEELS, D, h)
    return float(np.hypot(*(pose[0, :2] - _exact(T)[:2] - lead)) / np.hypot(*lead))


def test_the_heading_is_exact_and_the_position_error_is_euler_s() -> None:
    """The heading is linear in t, so Euler gets it exactly (to rounding); the position
    error is the left Riemann sum's leading term to within ``O(omega h)`` relative:
    omega h = 0.0021 at n = 1600, so 1% holds it with margin, and halving h halves
    the remainder's share (first order: the error itself is ``C h``, ``C = v |sin(omega
    T / 2)|``)."""
    for n in (400, 800, 1600):
        assert _euler(n)[2] == pytest.approx(_exact(T)[2], abs=1e-12)
    r = [_leading_error(unicycle_step, n) for n in (400, 800, 1600)]
    assert r[2] < 0.01 and 1.8 < r[0] / r[1] < 2.2 and 1.8 < r[1] / r[2] < 2.2, r


def test_a_planted_right_riemann_sum_is_caught() -> None:
    """Turning before moving gives the same error's size with the opposite sign: the
    leading-term check sees it (the relative remainder is 2, not < 1%)."""
    assert _leading_error(_heading_first, 1600) > 1.5


def test_straight_ahead_is_exact() -> None:
    """Equal wheels: a straight line, exact for any h (the Euler chord is the path)."""
    pose = unicycle_step(START, np.array([[1.0, 1.0]]), D, 0.5)[0]
    np.testing.assert_allclose(
        pose, [-2.8 + 0.5 * np.cos(0.4), 1.2 + 0.5 * np.sin(0.4), 0.4], rtol=0, atol=1e-15
    )

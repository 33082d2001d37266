import numpy as np
import pytest

from bvphys.analysis.equilibrium import Equilibrium, equilibrium
from bvphys.model.controllers import LinearController, RBFController


def test_naive_line_equilibrium_is_four_by_newton():
    eq = equilibrium(LinearController())
    assert eq.s == pytest.approx(4.0, abs=1e-12)
    assert eq.method in ("newton", "exact")


def test_rbf_zero_matches_a_dense_scan():
    base = RBFController.fit_line()
    c = base.with_weights(base.weights_array - 0.3)
    eq = equilibrium(c)
    assert eq.method == "newton"
    assert abs(float(c.F(np.array(eq.s)))) < 1e-10
    s = np.linspace(0, 6, 600001)
    assert eq.s == pytest.approx(s[np.argmax(c.F(s) <= 0)], abs=2e-5)


def test_no_zero_in_range():
    assert equilibrium(LinearController(a=1.0, s0=10.0)).s is None
    assert equilibrium(LinearController(a=1.0, s0=10.0)).method == "none"


def test_bracketing_fallback_when_newton_leaves_the_bracket():
    class Cubic:
        """F = (4 - s)^(1/3)-like: infinite slope at the root, so Newton overshoots."""

        def F(self, s):
            return np.cbrt(3.503 - np.asarray(s, dtype=float))

        def dF(self, s):
            d = np.abs(3.503 - np.asarray(s, dtype=float)) + 1e-300
            return -(1 / 3) * d ** (-2 / 3)

    eq = equilibrium(Cubic())  # type: ignore[arg-type]
    assert eq.method == "bracket"
    assert eq.s == pytest.approx(3.503, abs=1e-9)


class _Cubic:
    """F = (s0 - s)^3: a zero of multiplicity 3, where Newton converges only linearly,
    each error 2/3 of the one before (e_k = (2/3)^k e_0): the iteration count is known
    in advance."""

    def __init__(self, s0: float) -> None:
        self.s0 = s0

    def F(self, s):
        return (self.s0 - np.asarray(s, dtype=float)) ** 3

    def dF(self, s):
        return -3.0 * (self.s0 - np.asarray(s, dtype=float)) ** 2


def _cubic_needing_51_steps(near: float, grid: int) -> _Cubic:
    """A cubic whose Newton run from its bracket's midpoint stops at step 51: step k
    moves by e_{k-1} / 3, and the run stops at the first step below tol max(1, |x|), so
    e_0 = 3 tol max(1, |x|) / (2/3)^49.5 puts step 51 a factor sqrt(2/3) under the
    threshold and step 50 as far above it."""
    s = np.linspace(0.0, 6.0, grid)
    i = int(np.searchsorted(s, near))
    mid = 0.5 * (s[i - 1] + s[i])
    e0 = 3 * 1e-12 * max(1.0, abs(near)) / (2 / 3) ** 49.5
    assert mid + e0 < s[i]  # the zero stays in its bracket
    return _Cubic(mid + e0)


@pytest.mark.parametrize(("near", "grid"), [(0.7, 601), (3.5, 301)])
def test_newton_takes_the_iterations_the_convergence_rate_predicts(near, grid):
    """51 iterations: with the default max_iter of 50 the run falls back to Brent's
    method, with 51 Newton finishes and says so (at |x| < 1 and > 1: the tolerance is
    relative to max(1, |x|))."""
    c = _cubic_needing_51_steps(near, grid)
    assert equilibrium(c, grid=grid) == equilibrium(c, grid=grid, max_iter=50)
    eq50 = equilibrium(c, grid=grid)  # type: ignore[arg-type]
    assert eq50.method == "bracket" and eq50.s == pytest.approx(c.s0, abs=1e-6)
    eq51 = equilibrium(c, grid=grid, max_iter=51)  # type: ignore[arg-type]
    assert (eq51.method, eq51.iterations) == ("newton", 51)
    assert eq51.s == pytest.approx(c.s0, abs=1e-9)


def test_a_line_converges_in_two_newton_steps_whatever_its_slope():
    """One step lands on the zero of a line, the second confirms it (a step that is
    not F / F' would not land there for a slope other than -1)."""
    for a, s0 in ((3.0, 2.347), (0.2, 1.113), (1.0, 0.5123)):
        eq = equilibrium(LinearController(a=a, s0=s0))
        assert (eq.method, eq.iterations) == ("newton", 2)
        assert eq.s == pytest.approx(s0, abs=1e-12)


def test_the_defaults_span_zero_to_six_on_601_points():
    """A zero at 0.5 is found (not the boundary of a range starting at 1), one at 6.5 is
    out of range, and one on the 601-point grid itself is found exactly there. Found
    without Newton's method, a zero counts no iterations (written out as 0)."""
    assert equilibrium(LinearController(s0=0.5)).s == pytest.approx(0.5, abs=1e-12)
    assert equilibrium(LinearController(s0=6.5)) == Equilibrium(None, "none", 0)
    s0 = float(np.linspace(0.0, 6.0, 601)[250])
    assert LinearController(s0=s0).F(np.array(s0)) == 0.0
    assert equilibrium(LinearController(s0=s0)) == Equilibrium(s0, "exact", 0)


def test_a_non_positive_start_is_the_boundary():
    assert equilibrium(LinearController(s0=-1.0)) == Equilibrium(0.0, "boundary", 0)
    assert equilibrium(LinearController(s0=1.0), s_lo=2.0) == Equilibrium(2.0, "boundary", 0)
    assert equilibrium(LinearController(s0=0.0)) == Equilibrium(0.0, "boundary", 0)


def test_a_flat_or_infinite_slope_falls_back_to_the_bracket():
    """F' = 0 or non-finite at the midpoint: no Newton step (it would divide by zero, or
    stand still at a point that is not the zero); Brent's method finds the zero."""

    class Odd:
        def __init__(self, slope_at_mid: float) -> None:
            self.slope = slope_at_mid

        def F(self, s):
            return 3.4567 - np.asarray(s, dtype=float)

        def dF(self, s):
            return np.full(np.shape(s), self.slope)

    for slope in (0.0, -np.inf, np.nan):
        eq = equilibrium(Odd(slope))  # type: ignore[arg-type]
        assert eq.method == "bracket" and eq.s == pytest.approx(3.4567, abs=1e-12), slope
        assert eq.iterations == 0  # no Newton step taken: none counted

import numpy as np
import pytest

from bvphys.analysis.equilibrium import equilibrium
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

"""Every term of eqs. (4)-(5), checked against an independent evaluation (issue 23).

:func:`bvphys.model.sde.vehicle_coefficients` uses the analytic ``F', F''`` of the
controller, the analytic gradient of S and the noise form's ``sigma'``. The reference
here takes every derivative by central differences of ``F``, ``S`` and ``sigma(s)``
themselves and assembles D1, D2, the drift and the diffusion from eq. (4)-(5) as printed.
The controller is curved (an RBF with ripples on the scale of its width, so ``F''`` is
large) and the noise affine (``sigma' != 0``), so every term of eq. (4) is exercised;
a linear F with constant noise, as every earlier check used, makes ``F''`` and
``sigma'`` vanish and passes a typo in them.

Tolerance: central differences with step 1e-4 (F, sigma) and 1e-6 (S) are accurate to
about 1e-7 relative here (truncation ``h^2 F'''' / 12``, rounding ``eps F / h^2``), so
the comparison runs at rtol 1e-5, atol 1e-9. The planted twins (D2 dropped, D2's sign
flipped, ``F''`` x 100, ``sigma'`` dropped, the wheelbase in the turn drift +20%) move
the coefficients by 1e-3 relative or more: each would fail the check.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bvphys.model.controllers import RBFController
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.sde import vehicle_coefficients
from bvphys.model.stimulus import Stimulus

STIM = Stimulus()
VEH = VehicleParams()
NOISE = NoiseParams(form="affine", offset=0.5, slope=0.3)
SIGMA = 0.07
_base = RBFController.fit_line()
#: ripples of +-0.6 on the naive fit: F'' of order 10 (the RBF width is 0.4)
RIPPLED = _base.with_weights(_base.weights_array + 0.6 * np.sin(3.0 * np.arange(_base.n)))


def _poses(n: int = 60, seed: int = 4) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.4, 3.0, n)
    phi = rng.uniform(-np.pi, np.pi, n)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), rng.uniform(-np.pi, np.pi, n)])


def reference(
    poses: np.ndarray,
    *,
    d2_factor: float = 1.0,
    f2_factor: float = 1.0,
    dsig_factor: float = 1.0,
    turn_wheelbase: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. (4)-(5) with finite-difference derivatives; the factors plant errors."""
    x, y, th = poses[:, 0], poses[:, 1], poses[:, 2]
    c, s = np.cos(th), np.sin(th)
    S = STIM.value(x, y)
    hs = 1e-6
    gx = (STIM.value(x + hs, y) - STIM.value(x - hs, y)) / (2 * hs)
    gy = (STIM.value(x, y + hs) - STIM.value(x, y - hs)) / (2 * hs)
    gp = -s * gx + c * gy  # grad S . e_p, e_p the left normal
    hf = 1e-4
    F0 = RIPPLED.F(S)
    Fp, Fm = RIPPLED.F(S + hf), RIPPLED.F(S - hf)
    F1 = (Fp - Fm) / (2 * hf)
    F2 = f2_factor * (Fp - 2 * F0 + Fm) / hf**2
    sg = SIGMA * NOISE.shape(S)
    dsg = dsig_factor * SIGMA * (NOISE.shape(S + hf) - NOISE.shape(S - hf)) / (2 * hf)
    delta, d = VEH.delta, VEH.wheelbase
    D1 = (delta**2 / 4) * F2 * sg * gp**2 + F1 * sg
    D2 = d2_factor * (delta / 2) * gp * (F1 * dsg + F2 * sg)
    Dp, Dm = D1 + D2, D1 - D2
    dt = d if turn_wheelbase is None else turn_wheelbase
    f = np.column_stack([F0 * c, F0 * s, -(delta / dt) * F1 * gp])
    G = np.empty((len(poses), 3, 2))
    G[:, 0, 0], G[:, 0, 1] = 0.5 * Dp * c, 0.5 * Dm * c
    G[:, 1, 0], G[:, 1, 1] = 0.5 * Dp * s, 0.5 * Dm * s
    G[:, 2, 0], G[:, 2, 1] = -Dp / d, Dm / d
    return f, G


def _code(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return vehicle_coefficients(STIM, RIPPLED, VEH, NOISE, SIGMA, poses)


def _agree(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> bool:
    return all(np.allclose(x, y, rtol=1e-5, atol=1e-9) for x, y in zip(a, b))


def test_every_term_of_eq4_and_eq5_against_finite_differences():
    poses = _poses()
    f, G = _code(poses)
    rf, rG = reference(poses)
    np.testing.assert_allclose(f, rf, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(G, rG, rtol=1e-5, atol=1e-9)


def test_the_check_exercises_the_curved_terms():
    """The terms a typo would hide in are not negligible at these poses: F'' and sigma'
    move the diffusion by far more than the tolerance."""
    poses = _poses()
    _, G = _code(poses)
    _, flat = reference(poses, f2_factor=0.0, dsig_factor=0.0)
    assert np.max(np.abs(G - flat) / (np.abs(G) + 1e-9)) > 1e-2


@pytest.mark.parametrize(
    "plant",
    [
        {"d2_factor": 0.0},  # D2 dropped
        {"d2_factor": -1.0},  # D2's sign flipped
        {"f2_factor": 100.0},  # the F'' terms x 100
        {"dsig_factor": 0.0},  # sigma' dropped
        {"turn_wheelbase": 1.2 * VEH.wheelbase},  # the turn drift's wheelbase +20%
    ],
    ids=["D2=0", "D2 sign", "F''x100", "sigma'=0", "d+20%"],
)
def test_planted_errors_in_eq4_fail_the_check(plant):
    """Each planted error, were it the code, fails the comparison above."""
    poses = _poses()
    assert not _agree(_code(poses), reference(poses, **plant))


def test_no_backward_clips_the_displacement_along_the_heading_only():
    """``no_backward`` keeps a displacement whose component along ``e_h = (cos, sin)``
    is >= 0 and zeroes the others, whatever the heading (mutation testing found
    projections other than the dot product passing: displacements along the heading
    keep their sign under many wrong projections, so these are oblique)."""
    from bvphys.model.sde import no_backward

    y = np.array(
        [[0.0, 0.0, 1.2], [0.0, 0.0, 0.4], [0.0, 0.0, 0.0], [1.0, 2.0, -2.5], [0.0, 0.0, 0.4]]
    )
    dy = np.array(
        [[-1.0, 0.5, 0.1], [0.5, -1.0, 0.2], [0.0, 0.7, 0.1], [0.3, 0.1, -0.3], [-0.5, 1.0, 0.4]]
    )
    along = dy[:, 0] * np.cos(y[:, 2]) + dy[:, 1] * np.sin(y[:, 2])
    assert along[0] > 0 and along[1] > 0 and along[2] == 0 and along[3] < 0 and along[4] < 0
    out = no_backward(y, dy)
    np.testing.assert_array_equal(out[:3], dy[:3])  # forward or sideways: untouched
    np.testing.assert_array_equal(out[3:, :2], 0.0)  # backward: no translation
    np.testing.assert_array_equal(out[:, 2], dy[:, 2])  # the turn is kept
    assert dy[3, 0] == 0.3  # the caller's array is not modified


def test_the_sde_refuses_contralateral_wiring_with_the_fix():
    from bvphys.errors import BvphysError

    ctrl = dataclasses.replace(_base, wiring="contralateral")
    with pytest.raises(
        BvphysError,
        match=r"^eqs\. \(3\)-\(5\) describe ipsilateral wiring "
        r"\(vehicle 3a\); simulate a contralateral vehicle with the kinematic "
        r"or physics backend$",
    ):
        vehicle_coefficients(STIM, ctrl, VEH, NOISE, SIGMA, _poses(3))

"""The vectorisable exp, log and sincos of the SIMD kernels against numpy (libm)."""

import numpy as np
import pytest


def ulps(got, ref):
    return np.abs(got - ref) / np.spacing(np.abs(ref))


def test_exp_is_within_two_ulp():
    from bvphys.kernels.vecmath import vexp_array

    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-708, 709, 200_000), rng.uniform(-1, 1, 100_000), [0.0]])
    out = np.empty_like(x)
    vexp_array(x, out)
    assert ulps(out, np.exp(x)).max() <= 2.0
    assert out[-1] == 1.0


def test_log_is_within_two_ulp_where_box_muller_takes_it():
    """On the Box-Muller uniforms' range [2^-53, 1] (uniform and log-uniform draws, the
    ends, the reduction's switch at sqrt 2), and on wide positive normal numbers: within 2
    ulp of libm, away from x = 1 (where ln x -> 0 and an absolute 1e-16 is the test)."""
    from bvphys.kernels.vecmath import vlog_array

    rng = np.random.default_rng(2)
    x = np.concatenate(
        [
            rng.uniform(0, 1, 200_000),
            2.0 ** rng.uniform(-53, 0, 100_000),
            2.0 ** rng.uniform(-1000, 1000, 100_000),
            [2.0**-53, 0.5, 1.0, np.sqrt(0.5), np.nextafter(np.sqrt(2.0), 0), np.sqrt(2.0)],
        ]
    )
    out = np.empty_like(x)
    vlog_array(x, out)
    ref = np.log(x)
    far = np.abs(ref) > 1e-3
    assert ulps(out[far], ref[far]).max() <= 2.0
    assert np.abs(out[~far] - ref[~far]).max() <= 2e-19 + 2 * np.spacing(np.abs(ref[~far])).max()
    assert out[x == 1.0][0] == 0.0


def test_exp_clamps_outside_the_normal_range():
    from bvphys.kernels.vecmath import vexp_array

    x = np.array([-1000.0, 1000.0])
    out = np.empty_like(x)
    vexp_array(x, out)
    np.testing.assert_allclose(out, np.exp([-708.0, 709.0]), rtol=4e-16)
    assert np.all(np.isfinite(out))


@pytest.mark.parametrize("scale", [4.0, 2000.0, 1e5])
def test_sincos_is_within_two_ulp(scale):
    """Headings in the simulations reach a few hundred radians; 1e5 is far beyond."""
    from bvphys.kernels.vecmath import vsincos_array

    rng = np.random.default_rng(1)
    x = rng.uniform(-scale, scale, 200_000)
    s = np.empty_like(x)
    c = np.empty_like(x)
    vsincos_array(x, s, c)
    # near a zero of sin or cos the relative error is not meaningful: compare in
    # absolute terms there (a few ulp of 1)
    for got, ref in ((s, np.sin(x)), (c, np.cos(x))):
        big = np.abs(ref) > 1e-3
        assert ulps(got[big], ref[big]).max() <= 2.0
        assert np.abs(got - ref).max() <= 4.5e-16


def test_sincos_quadrants():
    from bvphys.kernels.vecmath import vsincos_array

    k = np.arange(-8, 9)
    x = k * (np.pi / 2)
    s = np.empty_like(x)
    c = np.empty_like(x)
    vsincos_array(x, s, c)
    np.testing.assert_allclose(s, np.sin(x), atol=1e-15)
    np.testing.assert_allclose(c, np.cos(x), atol=1e-15)


def test_tanh_is_within_its_derived_absolute_error():
    """vtanh = (1 - t) / (1 + t), t = vexp(-2|x|) within 2 ulp (the test above), so |dt|
    <= 2 eps t; y moves by |dy/dt| |dt| = 2 / (1 + t)^2 * 2 eps t <= eps (the most at
    t = 1), and the two sums and the division round by eps / 2 each (|y| <= 1): 2.5 eps
    absolute in all, on wide, small and saturated arguments, the sign exact."""
    from bvphys.kernels.vecmath import vtanh_array

    rng = np.random.default_rng(3)
    x = np.concatenate(
        [rng.uniform(-40, 40, 200_000), rng.uniform(-1e-3, 1e-3, 100_000), [0.0, 400.0, -400.0]]
    )
    out = np.empty_like(x)
    vtanh_array(x, out)
    eps = np.finfo(np.float64).eps
    assert np.abs(out - np.tanh(x)).max() <= 2.5 * eps
    assert np.all(np.sign(out) == np.sign(x))
    assert out[-2] == 1.0 and out[-1] == -1.0


def test_the_tanh_check_can_fail():
    """Planted twin: tanh with the sign flip forgotten (``(1 - t) / (1 + t)`` alone) is
    far off for negative arguments."""
    from bvphys.kernels.vecmath import vexp_array

    x = np.linspace(-3, -0.1, 50)
    t = np.empty_like(x)
    vexp_array(-2.0 * np.abs(x), t)
    assert np.abs((1 - t) / (1 + t) - np.tanh(x)).max() > 1e3 * np.finfo(np.float64).eps

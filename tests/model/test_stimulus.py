import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.model.stimulus import Source, Stimulus

FIELDS = [
    Stimulus(),
    Stimulus((Source((0.5, -0.3), 3.0, 0.4, ((2.0, 0.3), (0.3, 1.0))),)),
    Stimulus((Source(), Source((1.0, 1.0), 2.0, 1.0))),
    # no entry of A equal to 1 (a term multiplied by an entry of 1 hides a swap for a
    # division: mutation testing found one in the Hessian)
    Stimulus((Source((-0.4, 0.2), 2.5, 0.7, ((1.6, -0.4), (-0.4, 0.6))),)),
]


def test_paper_values():
    s = Stimulus()
    assert s.value(np.array(0.0), np.array(0.0)) == pytest.approx(4.0)
    # S(delta / sqrt(2) (1, 1)) with delta = 0.1 is the paper's 3.99 (eq. 12).
    d = 0.1 / np.sqrt(2)
    assert s.value(np.array(d), np.array(d)) == pytest.approx(3.990, abs=5e-4)
    assert s.peak == pytest.approx(4.0)


@pytest.mark.parametrize("stim", FIELDS)
def test_gradient_matches_finite_differences(stim):
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-3, 3, (2, 50))
    e = 1e-6
    gx, gy = stim.grad(x, y)
    fx = (stim.value(x + e, y) - stim.value(x - e, y)) / (2 * e)
    fy = (stim.value(x, y + e) - stim.value(x, y - e)) / (2 * e)
    np.testing.assert_allclose(gx, fx, atol=1e-8)
    np.testing.assert_allclose(gy, fy, atol=1e-8)


@pytest.mark.parametrize("stim", FIELDS)
def test_hessian_matches_finite_differences(stim):
    rng = np.random.default_rng(2)
    x, y = rng.uniform(-3, 3, (2, 50))
    e = 1e-6
    hxx, hxy, hyy = stim.hessian(x, y)
    gxp, gyp = stim.grad(x + e, y)
    gxm, gym = stim.grad(x - e, y)
    np.testing.assert_allclose(hxx, (gxp - gxm) / (2 * e), atol=1e-7)
    np.testing.assert_allclose(hxy, (gyp - gym) / (2 * e), atol=1e-7)
    gxp, gyp = stim.grad(x, y + e)
    gxm, gym = stim.grad(x, y - e)
    np.testing.assert_allclose(hyy, (gyp - gym) / (2 * e), atol=1e-7)
    np.testing.assert_allclose(hxy, (gxp - gxm) / (2 * e), atol=1e-7)


def test_points_call_and_sum_of_sources():
    two = Stimulus((Source(), Source((1.0, 0.0))))
    pts = np.array([[0.0, 0.0], [1.0, 0.0]])
    one = Stimulus()
    shifted = Stimulus((Source((1.0, 0.0)),))
    np.testing.assert_allclose(two(pts), one(pts) + shifted(pts))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"A": ((1.0, 2.0), (0.0, 1.0))},
        {"A": ((-1.0, 0.0), (0.0, 1.0))},
        {"g0": 0.0},
        {"eta": -1.0},
    ],
)
def test_bad_source_rejected(kwargs):
    with pytest.raises(BvphysError):
        Source(**kwargs)


def test_calling_the_field_on_points_is_value_of_x_then_y():
    """``stim(points (..., 2))`` is ``stim.value(x, y)``, x first, for any leading shape."""
    s = FIELDS[1]
    pts = np.array([[[0.7, -1.9], [2.5, 0.3]], [[-1.2, 0.4], [0.0, 1.5]]])
    np.testing.assert_array_equal(s(pts), s.value(pts[..., 0], pts[..., 1]))
    assert s(pts).shape == (2, 2)
    assert s([0.7, -1.9]) == s.value(0.7, -1.9) != s.value(-1.9, 0.7)


def test_a_source_keeps_exactly_what_it_was_given():
    src = Source((0.5, -0.25), 3.0, 0.4, ((2.0, 0.3), (0.3, 1.5)))
    assert src.centre == (0.5, -0.25) and isinstance(src.centre[0], float)
    assert src.A == ((2.0, 0.3), (0.3, 1.5)) and (src.a11, src.a12, src.a22) == (2.0, 0.3, 1.5)
    assert Source((1, 2)).centre == (1.0, 2.0)  # integers become floats
    assert Stimulus([Source(), Source((1.0, 1.0))]).sources == (Source(), Source((1.0, 1.0)))
    assert isinstance(Stimulus([Source()]).sources, tuple)
    # the edges: a centre at the largest length, g0 and eta at the largest field
    Source((1000.0, -1000.0), 1e6, 1e6, ((1e6, 0.0), (0.0, 1e6)))
    Source((0.0, 0.0), 5e-324, 5e-324)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (
            lambda: Source((0.0, 1001.0)),
            "source centre must be a pair [x, y] of finite numbers of at most 1000 in size, "
            "got (0.0, 1001.0)",
        ),
        (
            lambda: Source((np.nan, 0.0)),
            "source centre must be a pair [x, y] of finite numbers of at most 1000 in size, "
            "got (nan, 0.0)",
        ),
        (
            lambda: Source((1.0, 2.0, 3.0)),
            "source centre must be a pair [x, y] of finite numbers of at most 1000 in size, "
            "got (1.0, 2.0, 3.0)",
        ),
        (lambda: Source(A=((1.0, 0.0, 0.0),)), "stimulus matrix A must be 2x2, got shape (1, 3)"),
        (
            lambda: Source(A=((2e6, 0.0), (0.0, 1.0))),
            "stimulus matrix A must be finite numbers of at most 1e+06 in size",
        ),
        (
            lambda: Source(A=((np.inf, 0.0), (0.0, 1.0))),
            "stimulus matrix A must be finite numbers of at most 1e+06 in size",
        ),
        (lambda: Source(A=((1.0, 0.5), (0.4, 1.0))), "stimulus matrix A must be symmetric"),
        (lambda: Source(A=((1.0, 1.0), (1.0, 1.0))), "stimulus matrix A must be positive definite"),
        (
            lambda: Source(A=((1.0, 0.0), (0.0, -1.0))),
            "stimulus matrix A must be positive definite",
        ),
        (lambda: Source(g0=0.0), "stimulus g0 must be a positive number, got 0.0"),
        (lambda: Source(g0=2e6), "stimulus g0 must be a positive number, got 2000000.0"),
        (lambda: Source(g0=np.inf), "stimulus g0 must be a positive number, got inf"),
        (lambda: Source(eta=0.0), "stimulus eta must be a positive number, got 0.0"),
        (lambda: Source(eta=2e6), "stimulus eta must be a positive number, got 2000000.0"),
        (lambda: Stimulus(()), "the stimulus needs at least one source"),
    ],
)
def test_a_bad_source_is_refused_with_its_line(make, message):
    import re

    with pytest.raises(BvphysError, match=f"^{re.escape(message)}$"):
        make()


def test_the_kernels_parameter_rows_are_float64_in_order():
    s = Stimulus((Source((1, 2), 3, 4, ((5, 1), (1, 6))),))
    p = s.params_array()
    assert p.dtype == np.float64
    np.testing.assert_array_equal(p, [[1, 2, 3, 4, 5, 1, 6]])


def test_a_source_stores_lists_as_tuples():
    src = Source([1, 2], 3.0, 0.4, [[2, 0], [0, 1]])
    assert src.centre == (1.0, 2.0) and isinstance(src.centre, tuple)
    assert src.A == ((2.0, 0.0), (0.0, 1.0)) and isinstance(src.A, tuple)
    assert isinstance(src.A[0], tuple)

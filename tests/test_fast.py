"""The compiled kernels against the numpy reference."""

import numpy as np
import pytest

from bvphys import fast
from bvphys.controllers import LinearController, RBFController
from bvphys.simulate import World, simulate

pytestmark = pytest.mark.skipif(not fast.HAVE_NUMBA, reason="numba not installed")


def perturbed_rbf(seed=0, scale=0.3):
    base = RBFController.fit_line()
    rng = np.random.default_rng(seed)
    return base.with_weights(base.weights_array + rng.normal(0, scale, base.n))


def test_rbf_recurrence_matches_the_direct_sum():
    c = perturbed_rbf()
    _, cp = fast.controller_code(c)
    s = np.linspace(-3, 9, 2001)
    got = fast.rbf_values(cp, s)
    np.testing.assert_allclose(got[:, 0], c.F(s), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(got[:, 1], c.dF(s), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got[:, 2], c.d2F(s), rtol=1e-12, atol=1e-11)


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
@pytest.mark.parametrize("ctrl", [LinearController(), perturbed_rbf(1)])
@pytest.mark.parametrize("terminate", [False, True])
def test_numba_engine_agrees_with_numpy(backend, ctrl, terminate):
    """Every pose to 1e-9 over the Table II start and sigma = 0.05, 8 s; training-style
    episodes (terminate) too. (The dynamics amplify rounding differences: over long
    roaming runs at high noise they can grow to ~1e-8, still far below anything measured.)"""
    rng = np.random.default_rng(0)
    b = 300
    p0 = np.column_stack([rng.uniform(-3, 3, b), rng.uniform(-3, 3, b), rng.uniform(-3, 3, b)])
    if not terminate:
        p0 = np.tile([-2.8, 1.2, 0.0], (b, 1))
    kw = dict(backend=backend, sigma=0.05, terminate=terminate)
    a = simulate(World(), ctrl, p0, 8.0, 0.05, np.random.default_rng(5), engine="numpy", **kw)
    f = simulate(World(), ctrl, p0, 8.0, 0.05, np.random.default_rng(5), engine="numba", **kw)
    np.testing.assert_allclose(f.poses, a.poses, atol=1e-9, rtol=0)
    np.testing.assert_array_equal(f.alive, a.alive)
    np.testing.assert_array_equal(f.lost, a.lost)
    np.testing.assert_allclose(f.returns, a.returns, atol=1e-9, rtol=0)
    np.testing.assert_allclose(f.readings, a.readings, atol=1e-9, rtol=0)
    np.testing.assert_allclose(f.wheel_speeds, a.wheel_speeds, atol=1e-9, rtol=0)


def test_threads_do_not_change_numbers():
    ctrl = perturbed_rbf(2)
    p0 = np.tile([-2.8, 0.0, 0.0], (1000, 1))
    one = simulate(
        World(), ctrl, p0, 4.0, 0.05, np.random.default_rng(1), sigma=0.1, engine="numba", threads=1
    )
    two = simulate(
        World(), ctrl, p0, 4.0, 0.05, np.random.default_rng(1), sigma=0.1, engine="numba", threads=2
    )
    np.testing.assert_array_equal(one.poses, two.poses)

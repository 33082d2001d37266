"""The simulators' step noise (issue 25): counter-based normals keyed by (run key, step,
vehicle, sensor), their statistics, their compiled twin, and the promises simulate
makes with them (every engine and thread count the same draws, a sub-batch the draws it
has in the whole batch).

Statistical checks: each states its false-alarm rate and seed, and the smallest error
it resolves; each has a planted twin (a broken generator) that it catches.
"""

import math

import numpy as np
import pytest
from scipy import stats

from bvphys.kernels.noise import philox_words
from bvphys.kernels.noise import step_normals as compiled_normals
from bvphys.model.controllers import RBFController
from bvphys.model.philox import normals, philox4x32, run_key, step_counters, step_normals
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

KEY = np.array([0x1234ABCD, 0x0BADF00D], dtype=np.uint32)
#: 10^7 normals: 1000 steps x 5000 vehicles x 2 sensors (key KEY, steps from 0).
STEPS, VEHICLES = 1000, 5000
N = STEPS * VEHICLES * 2
#: Each check's false-alarm rate: 4 standard errors (two-sided 6.3e-5); KS p > 1e-4.
Z = 4.0


@pytest.fixture(scope="module")
def draws() -> np.ndarray:
    return step_normals(KEY, np.arange(VEHICLES), 0, STEPS)


def moment_failures(z: np.ndarray) -> list[int]:
    """Orders k = 1..4 whose sample moment is off N(0, 1)'s by more than Z SE (SE =
    sqrt(Var z^k / n), Var z^k = 1, 2, 15, 96): at n = 10^7 a bias of 1.3e-3, 1.8e-3,
    4.9e-3, 1.2e-2 is resolved."""
    z = z.ravel()
    bad = []
    for k, mean, var in ((1, 0.0, 1.0), (2, 1.0, 2.0), (3, 0.0, 15.0), (4, 3.0, 96.0)):
        if abs(float(np.mean(z**k)) - mean) > Z * math.sqrt(var / z.size):
            bad.append(k)
    return bad


def correlation_failures(z: np.ndarray) -> list[str]:
    """Which of the neighbour correlations of ``z (steps, vehicles, 2)`` differ from 0 by
    more than Z / sqrt(n) (n ~ 5 10^6 pairs: a correlation of 1.8e-3 is resolved)."""
    pairs = {
        "vehicles": (z[:, :-1, 0], z[:, 1:, 0]),
        "steps": (z[:-1, :, 0], z[1:, :, 0]),
        "sensors": (z[..., 0], z[..., 1]),
        "squares across sensors": (z[..., 0] ** 2, z[..., 1] ** 2),
    }
    bad = []
    for name, (a, b) in pairs.items():
        r = float(np.corrcoef(a.ravel(), b.ravel())[0, 1])
        if abs(r) > Z / math.sqrt(a.size):
            bad.append(name)
    return bad


def test_the_counter_layout_is_the_documented_one():
    """Vehicle column j at step t is Philox4x32-10 of (t mod 2^32, t div 2^32, j, 0)
    under the run's key, Box-Muller of its words (left = cos branch)."""
    t, j = 2**32 + 5, 77
    words = philox4x32(np.array([5, 1, j, 0], dtype=np.uint32), KEY)
    want = normals(words)
    got = step_normals(KEY, np.array([3, j]), t, 1)[0, 1]
    np.testing.assert_array_equal(got, want)
    assert step_counters(np.array([j]), t, 1)[0, 0].tolist() == [5, 1, j, 0]


def test_moments_to_order_four(draws):
    assert moment_failures(draws) == []


def test_kolmogorov_smirnov_against_n01(draws):
    """KS on 10^7 draws: resolves a CDF error of about 1.95 / sqrt(N) = 6e-4 (p = 1e-4)."""
    assert stats.kstest(draws.ravel(), "norm").pvalue > 1e-4


def test_no_correlation_across_vehicles_steps_and_sensors(draws):
    assert correlation_failures(draws) == []


def test_two_keys_give_unrelated_draws(draws):
    """The same (step, vehicle) under another key: correlation 0 within Z / sqrt(n)
    (n = 10^6 pairs resolves 4e-3)."""
    other = step_normals(KEY ^ np.uint32(1), np.arange(VEHICLES), 0, 100)
    r = float(np.corrcoef(draws[:100].ravel(), other.ravel())[0, 1])
    assert abs(r) <= Z / math.sqrt(other.size)


def test_the_checks_catch_planted_generators(draws):
    """Each check fails on a generator broken the way it guards against: the variance
    halved (ln u instead of 2 ln u: moment 2 off by 0.5), the right sensor made of the
    left's uniforms (the sine of the same angle: squares correlate), the step left out
    of the counter (every step the same draws), a neighbour's column reused."""
    assert 2 in moment_failures(draws / math.sqrt(2.0))
    z = draws[:200]
    same_angle = np.stack([z[..., 0], np.sign(z[..., 1]) * np.abs(z[..., 0])], axis=-1)
    assert "squares across sensors" in correlation_failures(same_angle)
    no_step = np.broadcast_to(z[:1], z.shape)
    assert "steps" in correlation_failures(no_step)
    col = np.arange(VEHICLES) // 2  # two vehicles to a column
    assert "vehicles" in correlation_failures(step_normals(KEY, col, 0, 200))


def test_the_compiled_twin_draws_the_reference():
    """The kernels' generator (bvphys.kernels.noise): the words at the step counters bit
    for bit, the normals to a few ulp (its log, cos and sin are polynomials, numpy's
    are libm's): |difference| <= 1e-14 (1 + |z|)."""
    cols = np.array([0, 1, 2, 999, 2**31 + 7], dtype=np.uint64)
    ctr = step_counters(cols, 2**32 - 3, 6).reshape(-1, 4)
    keys = np.broadcast_to(KEY, (ctr.shape[0], 2))
    np.testing.assert_array_equal(
        philox_words(ctr, np.ascontiguousarray(keys)), philox4x32(ctr, KEY)
    )
    ref = step_normals(KEY, np.arange(3000), 123, 50)
    got = compiled_normals(KEY, np.arange(3000, dtype=np.uint64), 123, 50)
    assert np.all(np.abs(got - ref) <= 1e-14 * (1 + np.abs(ref)))


def test_the_run_key_comes_from_the_generator():
    a, b = run_key(np.random.default_rng(5)), run_key(np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)
    assert a.dtype == np.uint32 and a.shape == (2,)
    assert not np.array_equal(a, run_key(np.random.default_rng(6)))


START = np.array([-2.8, 1.2, 0.0])


def _controller() -> RBFController:
    base = RBFController.fit_line()
    return base.with_weights(base.weights_array + np.linspace(-0.2, 0.2, base.n))


def _run(b: int, engine: str, threads: int = 1, noise_index=None, backend="kinematic", seed=8):
    p0 = np.tile(START, (b, 1)) + np.linspace(0, 0.3, b)[:, None]
    return simulate(
        World(),
        _controller(),
        p0,
        2.0,
        0.05,
        np.random.default_rng(seed),
        sigma=0.1,
        engine=engine,
        threads=threads,
        noise_index=noise_index,
        backend=backend,
    )


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
def test_a_sub_batch_at_its_columns_draws_what_the_whole_batch_draws(backend):
    """Vehicles 100..199 of a batch of 300, run alone with noise_index = their columns,
    end where they end in the whole batch on both engines (the same draws; the poses to
    1e-12, not bit for bit: a vehicle in a vector lane and in the loop's scalar remainder
    may round an ulp apart); the planted twin, the sub-batch at columns 0..99, ends
    elsewhere by the noise itself (> 1e-3)."""
    for engine in ("compiled", "numpy"):
        whole = _run(300, engine, backend=backend)
        cols = np.arange(100, 200)
        p0 = whole.poses[0, 100:200]
        ctrl = _controller()
        kw = dict(sigma=0.1, engine=engine, backend=backend)
        part = simulate(
            World(), ctrl, p0, 2.0, 0.05, np.random.default_rng(8), noise_index=cols, **kw
        )
        np.testing.assert_allclose(part.final_poses, whole.final_poses[100:200], rtol=0, atol=1e-12)
        wrong = simulate(World(), ctrl, p0, 2.0, 0.05, np.random.default_rng(8), **kw)
        assert np.max(np.abs(wrong.final_poses - whole.final_poses[100:200])) > 1e-3


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
def test_threads_give_the_bits_of_one_thread(backend):
    one = _run(1000, "compiled", 1, backend=backend)
    two = _run(1000, "compiled", 2, backend=backend)
    np.testing.assert_array_equal(one.poses, two.poses)
    np.testing.assert_array_equal(one.returns, two.returns)


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
def test_the_kernels_draw_in_their_loop_what_numpy_draws(backend):
    """The compiled run's readings are the numpy engine's to 1e-9 (the same draws); the
    planted twin (numpy with another key) differs by the noise itself."""
    k, n = _run(200, "compiled", backend=backend), _run(200, "numpy", backend=backend)
    np.testing.assert_allclose(k.readings, n.readings, rtol=0, atol=1e-9)
    np.testing.assert_allclose(k.poses, n.poses, rtol=0, atol=1e-9)
    other = _run(200, "numpy", backend=backend, seed=9)
    assert np.max(np.abs(other.readings - k.readings)) > 1e-2

"""Philox4x32-10 against Random123's published known answers, and its normals against
N(0, 1).

Known answers: Random123's ``tests/kat_vectors`` (D. E. Shaw Research), the three
``philox4x32 10`` lines: counter (four words), key (two words), expected output.
Statistical checks: each states its false-alarm rate and seed; the smallest error each
resolves follows from its standard error.
"""

import math

import numpy as np
import pytest
from scipy import stats

from bvphys.model.philox import Streams, normals, philox4x32, uniforms

KAT = [
    ((0, 0, 0, 0), (0, 0), (0x6627E8D5, 0xE169C58D, 0xBC57AC4C, 0x9B00DBD8)),
    (
        (0xFFFFFFFF,) * 4,
        (0xFFFFFFFF, 0xFFFFFFFF),
        (0x408F276D, 0x41C83B0E, 0xA20BC7C6, 0x6D5451FD),
    ),
    (
        (0x243F6A88, 0x85A308D3, 0x13198A2E, 0x03707344),
        (0xA4093822, 0x299F31D0),
        (0xD16CFE09, 0x94FDCCEB, 0x5001E420, 0x24126EA1),
    ),
]
#: Random123's philox4x32 7 lines: a wrong round count or key schedule fails one set.
KAT7 = [
    ((0, 0, 0, 0), (0, 0), (0x5F6FB709, 0x0D893F64, 0x4F121F81, 0x4F730A48)),
    (
        (0x243F6A88, 0x85A308D3, 0x13198A2E, 0x03707344),
        (0xA4093822, 0x299F31D0),
        (0x4DFCCABA, 0x190A87F0, 0xC47362BA, 0xB6B5242A),
    ),
]


@pytest.mark.parametrize(("rounds", "table"), [(10, KAT), (7, KAT7)])
def test_known_answers_of_random123(rounds, table):
    ctr = np.array([c for c, _, _ in table], dtype=np.uint32)
    key = np.array([k for _, k, _ in table], dtype=np.uint32)
    want = np.array([e for _, _, e in table], dtype=np.uint32)
    np.testing.assert_array_equal(philox4x32(ctr, key, rounds), want)  # batched
    for c, k, e in table:  # and one at a time
        np.testing.assert_array_equal(philox4x32(np.array(c), np.array(k), rounds), e)


def test_a_planted_wrong_multiplier_fails_the_known_answers(monkeypatch):
    import bvphys.model.philox as ph

    monkeypatch.setattr(ph, "M0", np.uint64(0xD2511F55))
    c, k, e = KAT[2]
    assert not np.array_equal(ph.philox4x32(np.array(c), np.array(k)), e)


#: Draws for the moment and KS checks (seed 7), 10^7 normals.
N = 10_000_000
#: False-alarm rate of each check: 4 standard errors (two-sided ~6e-5) / KS p > 1e-4.
Z = 4.0


@pytest.fixture(scope="module")
def draws():
    ctr = np.zeros((N // 2, 4), dtype=np.uint32)
    ctr[:, 0] = np.arange(N // 2)
    return normals(philox4x32(ctr, np.array([7, 0], dtype=np.uint32))).ravel()


def test_moments_to_order_four(draws):
    """E z = 0, E z^2 = 1, E z^3 = 0, E z^4 = 3; standard errors sqrt(Var z^k / N)
    (Var z = 1, Var z^2 = 2, Var z^3 = 15, Var z^4 = 96): at N = 10^7 the checks resolve
    a bias of 1.3e-3, 1.8e-3, 4.9e-3 and 1.2e-2."""
    for k, mean, var in ((1, 0.0, 1.0), (2, 1.0, 2.0), (3, 0.0, 15.0), (4, 3.0, 96.0)):
        m = float(np.mean(draws**k))
        assert abs(m - mean) <= Z * math.sqrt(var / N), (k, m)


def test_kolmogorov_smirnov_against_n01(draws):
    """KS on 10^7 draws: resolves a CDF error of about 1.95 / sqrt(N) = 6e-4 (p = 1e-4)."""
    assert stats.kstest(draws, "norm").pvalue > 1e-4


def test_no_correlation_across_lanes_steps_and_sensors():
    """Seed list 0..9999, 200 steps of step noise: correlations between neighbouring
    lanes, neighbouring steps and the two sensors are 0 within 4 SE (1 / sqrt(n) each,
    n = 2 10^6: a correlation of 2.8e-3 is resolved)."""
    s = Streams.of_seeds(range(10_000), purposes=1)
    lanes = np.arange(10_000)
    z = np.stack([s.normals(0, lanes) for _ in range(200)])  # (steps, lanes, 2)
    pairs = [
        (z[:, :-1, 0], z[:, 1:, 0]),  # neighbouring lanes
        (z[:-1, :, 0], z[1:, :, 0]),  # neighbouring steps
        (z[..., 0], z[..., 1]),  # left and right sensor
    ]
    for a, b in pairs:
        r = float(np.corrcoef(a.ravel(), b.ravel())[0, 1])
        assert abs(r) <= Z / math.sqrt(a.size), r


def test_a_lane_draws_the_same_in_any_batch():
    """Lane i of a batch with seeds [..., s, ...] draws what a batch of one with seed s
    draws, whatever the other lanes and in whatever groups it is asked."""
    big = Streams.of_seeds([11, 12, 13, 14], purposes=2)
    alone = Streams.of_seeds([13], purposes=2)
    a = np.concatenate([big.normals(0, np.arange(4)) for _ in range(3)], axis=1)[2]
    b = np.concatenate([alone.normals(0, np.array([0])) for _ in range(3)], axis=1)[0]
    np.testing.assert_array_equal(a, b)
    # purposes are separate streams: drawing starts does not move the noise
    c = Streams.of_seeds([13], purposes=2)
    c.uniforms(1, np.array([0]), 3)
    np.testing.assert_array_equal(
        c.normals(0, np.array([0])), Streams.of_seeds([13], 2).normals(0, np.array([0]))
    )


def test_uniforms_never_zero_and_below_one():
    w = np.array([[0, 0, 0xFFFFFFFF, 0xFFFFFFFF]], dtype=np.uint32)
    u = uniforms(w)
    assert u[0, 0] == 2.0**-53 and u[0, 1] == 1.0
    assert np.all(np.isfinite(normals(w)))


def test_the_compiled_twin_gives_the_same_bits():
    """bvphys.kernels.noise.philox_words against the numpy reference on 10^5 random
    counters and keys (seed 3), bit for bit, and on the known answers."""
    from bvphys.kernels.noise import philox_words

    rng = np.random.default_rng(3)
    ctr = rng.integers(0, 2**32, size=(100_000, 4), dtype=np.uint64).astype(np.uint32)
    key = rng.integers(0, 2**32, size=(100_000, 2), dtype=np.uint64).astype(np.uint32)
    np.testing.assert_array_equal(philox_words(ctr, key), philox4x32(ctr, key))
    c = np.array([c for c, _, _ in KAT], dtype=np.uint32)
    k = np.array([k for _, k, _ in KAT], dtype=np.uint32)
    np.testing.assert_array_equal(philox_words(c, k), np.array([e for _, _, e in KAT]))


def test_a_runs_key_is_two_32_bit_draws_of_its_generator():
    """`run_key`: the Generator's ``integers(0, 2^32, size=2)`` as uint32 (its one use
    of the run's Generator), and the Generator moves on by exactly those draws."""
    from bvphys.model.philox import run_key

    rng = np.random.default_rng(7)
    key = run_key(rng)
    ref = np.random.default_rng(7)
    want = ref.integers(0, 1 << 32, size=2, dtype=np.uint64).astype(np.uint32)
    assert key.dtype == np.uint32 and key.shape == (2,)
    np.testing.assert_array_equal(key, want)
    assert rng.integers(0, 1 << 30) == ref.integers(0, 1 << 30)  # in step after

"""`bvphys.model.philox.Streams` against the layout its module docstring states.

A lane's key is ``SeedSequence(seed).generate_state(2, uint32)``; call ``j`` of purpose
``p`` on a lane whose purpose-``p`` counter stands at ``n`` uses the counter ``((n + j)
mod 2^32, (n + j) div 2^32, p, 0)``; each call gives two normals (Box-Muller of its two
53-bit uniforms) or two uniforms. The expected words below are built from that statement
and Philox4x32-10 itself (`philox4x32`, held to Random123's known answers in
``test_philox.py``), call by call, never from `Streams`. Deterministic.
"""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.model.philox import Streams, keys_of, normals, philox4x32, uniforms

SEEDS = [3, 11, 12, 2**40 + 5]


def key(seed: int) -> np.ndarray:
    return np.random.SeedSequence(seed).generate_state(2, np.uint32)


def words(seed: int, purpose: int, n: int) -> np.ndarray:
    """The four words of the call with draw number n of ``purpose`` on ``seed``'s lane."""
    ctr = np.array([n % 2**32, n // 2**32, purpose, 0], dtype=np.uint32)
    return philox4x32(ctr, key(seed))


def test_keys_are_seed_sequence_states():
    got = keys_of(SEEDS)
    assert got.dtype == np.uint32 and got.shape == (4, 2)
    np.testing.assert_array_equal(got, np.stack([key(s) for s in SEEDS]))
    assert keys_of([]).shape == (0, 2) and keys_of([]).dtype == np.uint32


@pytest.mark.parametrize("pairs", [1, 3])
def test_each_lane_draws_its_own_calls_in_order(pairs):
    st = Streams.of_seeds(SEEDS, purposes=3)
    assert st.keys.dtype == np.uint32 and st.keys.shape == (4, 2)
    lanes = np.array([2, 0, 3])
    first = st.normals(1, lanes, pairs)
    second = st.uniforms(1, lanes, pairs)
    other = st.normals(2, lanes[:1], 1)
    assert first.shape == second.shape == (3, 2 * pairs)
    for row, lane in enumerate(lanes):
        seed = SEEDS[lane]
        want_n = np.concatenate([normals(words(seed, 1, j)) for j in range(pairs)])
        want_u = np.concatenate([uniforms(words(seed, 1, pairs + j)) for j in range(pairs)])
        np.testing.assert_array_equal(first[row], want_n)
        np.testing.assert_array_equal(second[row], want_u)
    np.testing.assert_array_equal(other[0], normals(words(SEEDS[2], 2, 0)))
    # the counters advanced by the calls made, per purpose and lane only
    want = np.zeros((3, 4), dtype=np.uint64)
    want[1, [0, 2, 3]] = 2 * pairs
    want[2, 2] = 1
    np.testing.assert_array_equal(st.counts, want)
    assert st.counts.dtype == np.uint64


def test_the_draw_number_carries_into_the_counters_second_word():
    st = Streams.of_seeds(SEEDS[:2], purposes=1)
    st.counts[0, 1] = 2**32 - 1
    got = st.normals(0, np.array([1]), 2)
    want = np.concatenate(
        [normals(words(SEEDS[1], 0, 2**32 - 1)), normals(words(SEEDS[1], 0, 2**32))]
    )
    np.testing.assert_array_equal(got[0], want)
    assert st.counts[0, 1] == 2**32 + 1


def test_rekey_gives_lanes_new_keys_and_restarts_their_counters():
    st = Streams.of_seeds(SEEDS, purposes=2)
    st.normals(0, np.arange(4), 2)
    st.normals(1, np.arange(4), 1)
    st.rekey(np.array([1, 3]), [7, 8])
    np.testing.assert_array_equal(st.keys[[1, 3]], np.stack([key(7), key(8)]))
    np.testing.assert_array_equal(st.keys[[0, 2]], np.stack([key(SEEDS[0]), key(SEEDS[2])]))
    np.testing.assert_array_equal(st.counts[:, [1, 3]], 0)
    np.testing.assert_array_equal(st.counts[:, [0, 2]], [[2, 2], [1, 1]])
    np.testing.assert_array_equal(st.normals(0, np.array([3]))[0], normals(words(8, 0, 0)))


def test_keys_given_as_a_flat_list_are_a_lane_each():
    st = Streams(np.array([1, 2, 3, 4]), purposes=1)
    assert st.keys.shape == (2, 2) and st.keys.dtype == np.uint32
    want = philox4x32(np.array([0, 0, 0, 0], dtype=np.uint32), np.array([3, 4], dtype=np.uint32))
    np.testing.assert_array_equal(st.uniforms(0, np.array([1]))[0], uniforms(want))


def test_a_given_philox_computes_the_words():
    calls = []

    def spy(ctr, keys):
        calls.append((ctr.copy(), keys.copy()))
        return philox4x32(ctr, keys)

    st = Streams.of_seeds(SEEDS[:2], purposes=1, philox=spy)
    st.normals(0, np.array([0, 1]), 2)
    ((ctr, keys),) = calls
    assert ctr.shape == (4, 4) and keys.shape == (4, 2)
    np.testing.assert_array_equal(ctr[:, 0], [0, 1, 0, 1])
    np.testing.assert_array_equal(keys, np.repeat(keys_of(SEEDS[:2]), 2, axis=0))


def test_the_words_and_counters_are_uint32_as_documented():
    """Words and counters are 32-bit (the module docstring); a float64 array holding the
    same integers would give the same uniforms, and the documented dtype would be lost."""
    from bvphys.model.philox import step_counters, step_normals

    w = philox4x32(np.zeros((3, 4), dtype=np.uint32), np.array([1, 2], dtype=np.uint32))
    assert w.dtype == np.uint32
    assert philox4x32([[0, 0, 0, 0]], [1, 2]).dtype == np.uint32  # lists are cast
    ctr = step_counters(np.array([0, 5]), 2**32 + 3, 2)
    assert ctr.dtype == np.uint32
    np.testing.assert_array_equal(ctr[1, 1], [4, 1, 5, 0])
    got = step_normals([7, 9], np.array([5]), 2**32 + 4, 1)
    np.testing.assert_array_equal(
        got[0, 0], normals(philox4x32(ctr[1, 1], np.array([7, 9], dtype=np.uint32)))
    )
    assert uniforms(w).dtype == np.float64
    calls = []
    st = Streams.of_seeds(
        [1], purposes=1, philox=lambda c, k: calls.append(c.dtype) or philox4x32(c, k)
    )
    st.uniforms(0, np.array([0]))
    assert calls == [np.dtype(np.uint32)]

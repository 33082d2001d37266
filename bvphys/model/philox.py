"""Counter-based random numbers: Philox4x32-10 (Salmon, Moraes, Dror and Shaw, "Parallel
random numbers: as easy as 1, 2, 3", SC'11; the Random123 library), vectorised in numpy.

Why a counter-based generator: its output is a pure function ``philox(counter, key)``, so
every lane (a vehicle, a sub-environment) can have its own stream, keyed by its own seed,
and a batch draws all lanes' numbers in one array operation, with no state to share and
no order to keep. Lane i of a batch then draws exactly what a batch of one with lane i's
seed draws (the Gymnasium vector env's promise: sub-environment i with ``seed[i]`` is the
single environment with ``seed[i]``). Philox4x32-10 passes TestU01's BigCrush (the
paper, Table 2) and is what numpy (``Philox``, the 4x64 variant), JAX, cuRAND and oneMKL
ship. The implementation is checked against Random123's published known answers
(``tests/model/test_philox.py``).

One call maps a 128-bit counter (four 32-bit words) and a 64-bit key (two words) to four
32-bit words: ten rounds of ``(c0, c1, c2, c3) -> (hi(M1 c2) ^ c1 ^ k0, lo(M1 c2),
hi(M0 c0) ^ c3 ^ k1, lo(M0 c0))``, the key bumped by the Weyl constants between rounds.
`normals` turns each call into two standard normals (Box-Muller on two 53-bit
uniforms, exact in distribution, no rejection, no branch).

**Streams.** `Streams` holds B lanes: a key per lane (from its seed through
``SeedSequence``) and a counter per lane and purpose; word 2 of the counter is the
purpose (step noise, starts, ...), words 0-1 the draw number, so purposes never share
numbers and a lane's draws do not depend on any other lane.

**Step noise** (the simulators, `step_normals`): one run has one key (`run_key`,
drawn from the run's ``numpy`` Generator), and the two sensors' normals of vehicle
column ``j`` at control step ``t`` are the Box-Muller pair of the call with counter ``(t
mod 2^32, t div 2^32, j, 0)``: keyed by (seed, vehicle, step, sensor), so they do not
depend on the backend, the engine, how the batch is split (a sub-batch placed at its
columns with ``noise_index`` draws what the whole batch draws there), the thread count
or where a run is continued. The compiled kernels compute the same calls inside their
step loop (`bvphys.kernels.noise`); this module is their reference.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

U32 = NDArray[np.uint32]
FloatArray = NDArray[np.float64]

#: Philox4x32 multipliers and Weyl key increments (Random123's PHILOX_M4x32_0/1 and
#: PHILOX_W32_0/1).
M0, M1 = np.uint64(0xD2511F53), np.uint64(0xCD9E8D57)
W0, W1 = np.uint32(0x9E3779B9), np.uint32(0xBB67AE85)
ROUNDS = 10
_LO = np.uint64(0xFFFFFFFF)
_32 = np.uint64(32)


def philox4x32(counter: U32, key: U32, rounds: int = ROUNDS) -> U32:
    """Philox4x32-``rounds`` of ``counter (..., 4)`` under ``key (..., 2)`` (uint32,
    broadcast against each other); returns ``(..., 4)`` uint32."""
    c = np.asarray(counter, dtype=np.uint32)
    k = np.asarray(key, dtype=np.uint32)
    c0, c1, c2, c3 = (c[..., i].astype(np.uint64) for i in range(4))
    k0, k1 = k[..., 0].copy(), k[..., 1].copy()
    with np.errstate(over="ignore"):  # the key bumps wrap around mod 2^32, as they must
        for r in range(rounds):
            if r:
                k0 = k0 + W0
                k1 = k1 + W1
            p0 = M0 * c0
            p1 = M1 * c2
            c0, c1, c2, c3 = (
                (p1 >> _32) ^ c1 ^ k0.astype(np.uint64),
                p1 & _LO,
                (p0 >> _32) ^ c3 ^ k1.astype(np.uint64),
                p0 & _LO,
            )
    return np.stack([c0, c1, c2, c3], axis=-1).astype(np.uint32)


def uniforms(words: U32) -> FloatArray:
    """Two doubles per call ``words (..., 4)`` -> ``(..., 2)``: 53 bits each, from the word
    pairs (0, 1) and (2, 3), in ``(0, 1]`` (never 0, so a logarithm is finite)."""
    w = words.astype(np.uint64)
    hi = (w[..., 0::2] << _32) | w[..., 1::2]
    return ((hi >> np.uint64(11)).astype(np.float64) + 1.0) * 2.0**-53


def normals(words: U32) -> FloatArray:
    """Two standard normals per call ``words (..., 4)`` -> ``(..., 2)`` (Box-Muller)."""
    u = uniforms(words)
    r = np.sqrt(-2.0 * np.log(u[..., 0]))
    a = (2.0 * np.pi) * u[..., 1]
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)


def keys_of(seeds: Sequence[int] | NDArray[np.integer]) -> U32:
    """``(B, 2)`` keys, one per seed (an int >= 0), through ``SeedSequence`` (so nearby
    seeds give unrelated keys)."""
    return np.array(
        [np.random.SeedSequence(int(s)).generate_state(2, np.uint32) for s in seeds],
        dtype=np.uint32,
    ).reshape(-1, 2)


def run_key(rng: np.random.Generator) -> U32:
    """A run's ``(2,)`` uint32 key: two 32-bit draws of ``rng`` (a run's one use of its
    Generator for the step noise)."""
    return np.asarray(rng.integers(0, 1 << 32, size=2, dtype=np.uint64), dtype=np.uint32)


def step_counters(columns: NDArray[np.integer], step0: int, steps: int) -> U32:
    """``(steps, B, 4)`` counters of the step noise (module docstring) for vehicle columns
    ``columns (B,)`` at control steps ``step0 .. step0 + steps - 1``."""
    t = np.arange(step0, step0 + steps, dtype=np.uint64)[:, None]
    cols = np.asarray(columns, dtype=np.uint64)[None, :]
    ctr = np.zeros((steps, cols.shape[1], 4), dtype=np.uint32)
    ctr[..., 0] = (t & _LO).astype(np.uint32)
    ctr[..., 1] = (t >> _32).astype(np.uint32)
    ctr[..., 2] = (cols & _LO).astype(np.uint32)
    return ctr


def step_normals(key: U32, columns: NDArray[np.integer], step0: int, steps: int) -> FloatArray:
    """``(steps, B, 2)`` standard normals (left, right sensor) of the vehicles in
    ``columns (B,)`` at control steps ``step0 ..`` under the run's ``key (2,)``: the
    reference the compiled kernels' in-loop draws are held to."""
    k = np.asarray(key, dtype=np.uint32).reshape(2)
    return normals(philox4x32(step_counters(columns, step0, steps), k))


#: ``philox(counters (n, 4), keys (n, 2)) -> (n, 4)``: the numpy reference or its
#: compiled twin (`bvphys.kernels.noise.philox_words`), the same bits.
Philox = Callable[[U32, U32], U32]


class Streams:
    """B lanes of counter-based numbers, each with its own key and, per purpose, its own
    draw counter (module docstring). ``keys (B, 2)`` uint32; ``philox`` the function that
    computes the words (default the numpy reference)."""

    def __init__(self, keys: U32, purposes: int, philox: Philox | None = None) -> None:
        self.keys = np.array(keys, dtype=np.uint32).reshape(-1, 2)
        self.counts = np.zeros((purposes, self.keys.shape[0]), dtype=np.uint64)
        self.philox: Philox = philox or philox4x32

    @classmethod
    def of_seeds(cls, seeds: Sequence[int], purposes: int, philox: Philox | None = None) -> Streams:
        return cls(keys_of(seeds), purposes, philox)

    def rekey(self, lanes: NDArray[np.intp], seeds: Sequence[int]) -> None:
        """Give ``lanes`` new keys from ``seeds`` and restart their counters."""
        self.keys[lanes] = keys_of(seeds)
        self.counts[:, lanes] = 0

    def _words(self, purpose: int, lanes: NDArray[np.intp], calls: int) -> U32:
        """``(len(lanes), calls, 4)`` words: the lanes' next ``calls`` counters of
        ``purpose`` (their counters advance by ``calls``)."""
        n = self.counts[purpose, lanes][:, None] + np.arange(calls, dtype=np.uint64)
        ctr = np.zeros((len(lanes), calls, 4), dtype=np.uint32)
        ctr[..., 0] = (n & _LO).astype(np.uint32)
        ctr[..., 1] = (n >> _32).astype(np.uint32)
        ctr[..., 2] = purpose
        self.counts[purpose, lanes] += np.uint64(calls)
        keys = np.repeat(self.keys[lanes], calls, axis=0)
        words = self.philox(ctr.reshape(-1, 4), keys)
        return np.asarray(words).reshape(len(lanes), calls, 4)

    def normals(self, purpose: int, lanes: NDArray[np.intp], pairs: int = 1) -> FloatArray:
        """``(len(lanes), 2 pairs)`` standard normals of each lane's ``purpose`` stream."""
        return normals(self._words(purpose, lanes, pairs)).reshape(len(lanes), 2 * pairs)

    def uniforms(self, purpose: int, lanes: NDArray[np.intp], pairs: int = 1) -> FloatArray:
        """``(len(lanes), 2 pairs)`` uniforms in ``(0, 1]`` of each lane's stream."""
        return uniforms(self._words(purpose, lanes, pairs)).reshape(len(lanes), 2 * pairs)

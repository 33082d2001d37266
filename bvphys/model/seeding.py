"""Seeds: one `numpy.random.SeedSequence` at the root, integers for children.

A run's randomness comes from one root ``SeedSequence``; where a child needs a plain
integer seed (a training run, a sweep run, an experiment of a suite) it is
`seed_of` of a spawned child, so the integer carries the child's full entropy
position and the same root always gives the same seeds.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def seed_of(ss: np.random.SeedSequence) -> int:
    """The 32-bit integer seed that ``ss`` stands for (its first generated word)."""
    return int(ss.generate_state(1)[0])


#: What every random entry point accepts, as numpy does (``np.random.default_rng``): an
#: integer seed (or a sequence of them), a ``SeedSequence``, a ``BitGenerator``, a
#: ``Generator`` (used as it is, its stream advancing), or None (fresh OS entropy).
RNGLike = (
    int
    | Sequence[int]
    | np.random.SeedSequence
    | np.random.BitGenerator
    | np.random.Generator
    | None
)


def as_generator(seed: RNGLike) -> np.random.Generator:
    """``np.random.default_rng(seed)``: a Generator is returned as it is (not copied)."""
    return np.random.default_rng(seed)


def run_seed(seed: int | np.random.SeedSequence) -> int:
    """The integer seed of a resumable run (a trainer's, an environment batch's): an int
    >= 0 as it is, a ``SeedSequence`` as `seed_of` of it. A Generator is refused:
    its state cannot be written into a checkpoint, so the run could not be resumed."""
    if isinstance(seed, np.random.SeedSequence):
        return seed_of(seed)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        from bvphys.errors import BvphysError

        raise BvphysError(
            f"a run's seed must be an int >= 0 or a SeedSequence (a Generator cannot be "
            f"checkpointed), got {seed!r}"
        )
    return int(seed)

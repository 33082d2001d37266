"""Seeds: one :class:`numpy.random.SeedSequence` at the root, integers for children.

A run's randomness comes from one root ``SeedSequence``; where a child needs a plain
integer seed (a training run, a sweep run, an experiment of a suite) it is
:func:`seed_of` of a spawned child, so the integer carries the child's full entropy
position and the same root always gives the same seeds.
"""

from __future__ import annotations

import numpy as np


def seed_of(ss: np.random.SeedSequence) -> int:
    """The 32-bit integer seed that ``ss`` stands for (its first generated word)."""
    return int(ss.generate_state(1)[0])

"""The compiled twins, chosen by a dispatch on (backend, controller class): the one place
outside the controller registry that looks at a controller's class.

Two kinds of twin:

* **the block kernels** (`bvphys.kernels.run_block`) compile the whole closed loop
  of the ``kinematic`` and ``sde`` backends for the classes of
  `bvphys.kernels.codes.FORMS` (a line, an RBF with uniform centres), by exact
  class: a user's subclass that changes F runs on the numpy engine;
* **an actor twin** compiles a controller's ``act`` alone, which then runs inside the
  numpy loop of any body (`ACTORS`: the Bayesian seeker's posterior update, the
  recurrent vehicle's network, alone or a row of weights per vehicle).

Both are held to the numpy reference at 1e-9 (``tests/kernels``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from bvphys.kernels.recurrent import compiled_recurrent
from bvphys.kernels.runner import supported
from bvphys.kernels.seeker import compiled_seeker
from bvphys.model.filters import FilterState
from bvphys.model.recurrent import RecurrentBatch, RecurrentController
from bvphys.model.seeker import BayesSeeker
from bvphys.model.world import World

#: Backends whose whole step the block kernels compile.
BLOCK_BACKENDS = ("kinematic", "sde")
#: Controller class -> the factory of its compiled actor.
ACTORS: dict[type, Callable[[Any], Any]] = {
    BayesSeeker: compiled_seeker,
    RecurrentController: compiled_recurrent,
    RecurrentBatch: compiled_recurrent,
}


def actor_twin(controller: Any) -> Any | None:
    """The compiled actor of ``controller`` (by its exact class), or None."""
    make = ACTORS.get(type(controller))
    return None if make is None else make(controller)


def block_twin(backend: str, world: World, controller: Any, ctrl_state: Any) -> bool:
    """Whether the block kernels run ``controller``'s loop on ``backend`` from a state
    ``ctrl_state``: a memoryless F anywhere they apply, a filter's
    `FilterState` in the SIMD kernels once it has a value
    (a raw start, NaN until its first reading, keeps the numpy engine)."""
    if backend not in BLOCK_BACKENDS:
        return False
    if ctrl_state is None:
        return supported(controller, world, filtered=False)
    if type(ctrl_state) is not FilterState:
        return False
    return supported(controller, world) and bool(np.all(np.isfinite(ctrl_state.values)))

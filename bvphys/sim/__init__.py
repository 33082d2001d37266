"""Simulation: one state, one step, and `simulate` looping over it.

``state`` (`SimState`: poses, flags, reward, contacts, the controller's memory),
``backends`` (the registry of ``init`` / ``step`` backends: kinematic, sde, physics; the
one episode bookkeeping `reference_block`), ``rollout``
(`simulate`, the loop and the recording, and `Rollout`), ``kinematic`` and
``sde`` (numpy reference steps), ``physics`` (pymunk, imported only when the physics
backend is asked for), ``episodes`` (start poses, the reward of eq. 11, the loss
criterion: shared by the trainer and the environments). Imports ``model`` and
``kernels`` only.
"""

from typing import TYPE_CHECKING

from bvphys._lazy import lazy_exports
from bvphys.sim.backends import (
    Backend,
    RunSpec,
    backend_names,
    body_names,
    make_backend,
    make_body,
    register_backend,
)
from bvphys.sim.saveat import SaveAt
from bvphys.sim.state import SimState

if TYPE_CHECKING:
    from bvphys.sim.rollout import Rollout, simulate

# the compiled kernels load with the first use of simulate, not with the package
__getattr__, __dir__ = lazy_exports(
    __name__, globals(), {"Rollout": "bvphys.sim.rollout", "simulate": "bvphys.sim.rollout"}
)

__all__ = [
    "Backend",
    "Rollout",
    "RunSpec",
    "SaveAt",
    "SimState",
    "backend_names",
    "body_names",
    "make_backend",
    "make_body",
    "register_backend",
    "simulate",
]

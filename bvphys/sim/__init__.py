"""Simulation: :func:`simulate` and its :class:`Rollout` over the registered backends.

``rollout`` (:func:`simulate`, the one entry, and :class:`Rollout`), ``backends`` (the
registry: kinematic, sde, physics), ``kinematic`` and ``sde`` (numpy reference steps),
``physics`` (pymunk, imported only when the physics backend is asked for), ``episodes``
(start poses, the reward of eq. 11, the loss criterion: shared by the trainer and the
environments). Imports ``model`` and ``kernels`` only.
"""

from typing import TYPE_CHECKING

from bvphys._lazy import lazy_exports
from bvphys.sim.backends import backend_names, make_stepper, register_backend

if TYPE_CHECKING:
    from bvphys.sim.rollout import Rollout, simulate

# the compiled kernels load with the first use of simulate, not with the package
__getattr__, __dir__ = lazy_exports(
    __name__, globals(), {"Rollout": "bvphys.sim.rollout", "simulate": "bvphys.sim.rollout"}
)

__all__ = ["Rollout", "backend_names", "make_stepper", "register_backend", "simulate"]

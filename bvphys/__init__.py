"""bvphys: stochastic Braitenberg vehicles 3a — simulate, train, analyse.

The model is the one of Gillespie et al. (2019), "Using Reinforcement Learning to
Attenuate for Stochasticity in Robot Navigation Controllers" (``../shared/paper``),
with the conventions of ``MODEL.md``. Main entry points:

* :func:`bvphys.simulate.simulate` — one interface over the ``kinematic``, ``sde``
  and ``physics`` backends, returning a :class:`bvphys.simulate.Rollout`.
* :mod:`bvphys.controllers` — the naive line ``F(s) = 4 - s`` and the RBF network (eq. 6).
* :mod:`bvphys.evaluate` — Table I / Table II figures of a batch of rollouts.
* :mod:`bvphys.train` — SPSA (eqs. 8-9) + Adam (eq. 10) on the return (eqs. 7, 11).
"""

from bvphys.config import NoiseParams, SimParams, VehicleParams
from bvphys.controllers import LinearController, RBFController
from bvphys.errors import BvphysError
from bvphys.stimulus import Stimulus

__version__ = "0.1.0"

__all__ = [
    "BvphysError",
    "LinearController",
    "NoiseParams",
    "RBFController",
    "SimParams",
    "Stimulus",
    "VehicleParams",
    "__version__",
]

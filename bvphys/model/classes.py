"""Every vehicle class of the ladder under one name, for the code that only drives them.

:data:`Controller` (:mod:`bvphys.model.controllers`) are the connection functions
``v = F(s)`` with their analytic ``F, F', F''`` (what the SDE, the moment equations and
the equilibrium need); :data:`AnyController` adds the classes that decide otherwise, the
decoupled steering (:mod:`bvphys.model.steer`) and the Bayesian seeker
(:mod:`bvphys.model.seeker`). Simulation, evaluation and the viewers take any of them:
they use only the state-holding protocol (``init_state``, ``act``, ``keeps_memory``).
"""

from __future__ import annotations

from bvphys.model.controllers import Controller
from bvphys.model.seeker import BayesSeeker
from bvphys.model.steer import SteerBatch, SteerController

AnyController = Controller | SteerController | SteerBatch | BayesSeeker

__all__ = ["AnyController"]

"""bvphys: stochastic Braitenberg vehicles 3a — simulate, train, analyse.

The model is the one of Gillespie et al. (2019), "Using Reinforcement Learning to
Attenuate for Stochasticity in Robot Navigation Controllers", with the conventions of
``MODEL.md``. This module is the public face; the implementation lives in layered
subpackages, each importing only those below it (checked by ``lint-imports``)::

    cli                  the command line                       (top)
    experiments          one runner per table / figure, the report
    learn | envs         optimisers (SPSA + Adam, CMA-ES), trainer, sweeps | Gymnasium
    viz                  rendering, video, plots, viewer
    io                   scenarios, training settings, controller files, atomic writes
    analysis             Tables I/II statistics, moments, equilibrium, baselines
    sim                  SimState, init / step backends, simulate / Rollout, physics
    kernels              all compiled (numba) code
    model                World, stimulus, sensors, controllers, SDE coefficients
    errors               BvphysError                            (bottom)

Main entry points:

* `simulate` — one interface over the ``kinematic``, ``sde`` and ``physics``
  backends, returning a `Rollout` (batch-first: poses ``(K, B, 3)`` at the kept
  steps, `SaveAt`) and the final `SimState` (``simulate(...,
  state=roll.state)`` continues the run).
* `Controller` — the protocol a controller implements (``init``, ``act``), with
  the capabilities a class may add (`bvphys.model.protocol`); the kinds by name
  (`bvphys.model.registry`: built-ins, ``package.module:Class``, entry points).
* `make_backend` and `RunSpec` — a backend's pure ``init`` / ``step`` over
  a `SimState`, for loops of your own (the live viewer is one).
* `World`, `Stimulus`, `VehicleParams`, `NoiseParams` —
  the model as frozen dataclasses.
* `LinearController` (the naive line ``F(s) = 4 - s``) and
  `RBFController` (eq. 6).
* `load_scenario` — a TOML scenario (a path or a built-in name).
* `evaluate` — Table I / Table II figures of a controller, as an
  `Evaluation` of `SigmaResult` rows (``to_dict()``, ``table()``).
* `Trainer` — SPSA (eqs. 8-9) + Adam (eq. 10) or CMA-ES on the return (eqs. 7,
  11), with its settings `TrainParams` (`train_params` merges a preset and
  a ``[training]`` table; the optimisers' own `SpsaSettings`,
  `CmaesSettings`); the RBF, or any controller that declares ``theta``.
* `SensorFilter` — beyond the paper: a low-pass filter of the readings any
  controller may carry (``filter=``); `filtered_moments`, the 5-D moment equations.
* Swarms (beyond the paper): `Swarm` (N vehicles per world that collide and may see
  each other's `VehicleLight`, on the physics backend; `crowd_start` the ring of
  starts), and the PettingZoo environment ``bvphys.envs.swarm_v0``.
* The ladder (beyond the paper): `SteerController` (decoupled speed and
  steering, optionally on two timescales) and `BayesSeeker` (a grid posterior
  over the source: the reference for what the sensors know); `RecurrentController`
  (a learnt memory: a mirror-symmetric gated recurrent network) and `imitate`
  (behaviour cloning, then DAgger, of the seeker, with its `ImitationRecipe`;
  needs torch, the ``rl`` extra).

Glossary (one name per concept):

==================  ====================================================================
pose                ``(x, y, theta)``: position (length units) and heading (radians)
readings            the two noisy sensor readings ``(left, right)`` (stimulus units)
wheels              the commanded wheel speeds ``(left, right)`` (speed units); the body
                    clips them to ``[0, v_max]``
controller          an object with ``init`` / ``act`` (`Controller`); its
                    *parameters* are its frozen fields
controller state    what a controller carries from one step to the next (its own type:
                    a filter's ``FilterState``, the seeker's ``SeekerState``);
                    ``SimState.ctrl_state``
capability          an optional part of the protocol a class declares by having it
                    (``connection``, ``start``, ``top_speed``, ``parameters``, ``stack``,
                    ``json``, ``body``, ``dead_reckoning``)
kind                a controller's name in the registry (``naive``, ``rbf``, ...)
body                what senses and moves: the kinematic unicycle or the physics
                    backend's rigid bodies
backend             a simulator behind `make_backend`: ``kinematic``, ``sde``,
                    ``physics``
engine              the compute path: ``numpy`` (the reference), ``compiled`` (numba),
                    ``auto`` (compiled where it applies)
twin                compiled code held to its numpy reference at 1e-9 (the block kernels,
                    the seeker's actor)
space               the physics backend's pymunk bodies of one run (``SimState.space``)
run                 one `simulate` call; its ``duration`` (time units), step ``h``
RunSpec             a run's constants; a sweep's training job is a ``SweepRun``
swarm               N vehicles in one world (``World.swarm``): M worlds of N are a batch of
                    B = M N, batch-first over worlds x vehicles
horizon             the longest time a physics run's collision lanes are laid out for
t_f                 a training or environment episode's length (the paper's symbol)
SaveAt              what a run keeps: every step, given times, spans, the ends
==================  ====================================================================
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from bvphys._lazy import lazy_exports
from bvphys.errors import BvphysError

__version__ = "0.1.0"

#: Public name -> the module that defines it. Imported on first use (PEP 562), so that
#: ``import bvphys`` and the CLI's start stay light (no numba, pymunk or scipy until a
#: name that needs them is used).
_EXPORTS = {
    "Controller": "bvphys.model.protocol",
    "Start": "bvphys.model.protocol",
    "LinearController": "bvphys.model.controllers",
    "RBFBatch": "bvphys.model.controllers",
    "RBFController": "bvphys.model.controllers",
    "NoiseParams": "bvphys.model.params",
    "PhysicsParams": "bvphys.model.params",
    "VehicleParams": "bvphys.model.params",
    "Source": "bvphys.model.stimulus",
    "Stimulus": "bvphys.model.stimulus",
    "World": "bvphys.model.world",
    "Swarm": "bvphys.model.swarm",
    "VehicleLight": "bvphys.model.swarm",
    "crowd_start": "bvphys.model.swarm",
    "SensorFilter": "bvphys.model.filters",
    "SteerController": "bvphys.model.steer",
    "BayesSeeker": "bvphys.model.seeker",
    "RecurrentController": "bvphys.model.recurrent",
    "ImitationRecipe": "bvphys.learn.imitation",
    "imitate": "bvphys.learn.imitation",
    "filtered_moments": "bvphys.analysis.filtered_moments",
    "Rollout": "bvphys.sim.rollout",
    "SaveAt": "bvphys.sim.saveat",
    "simulate": "bvphys.sim.rollout",
    "SimState": "bvphys.sim.state",
    "RunSpec": "bvphys.sim.backends",
    "make_backend": "bvphys.sim.backends",
    "evaluate": "bvphys.analysis.evaluate",
    "Evaluation": "bvphys.analysis.evaluate",
    "SigmaResult": "bvphys.analysis.evaluate",
    "TrainParams": "bvphys.io.training",
    "SpsaSettings": "bvphys.io.training",
    "CmaesSettings": "bvphys.io.training",
    "train_params": "bvphys.io.training",
    "evaluate_tables": "bvphys.analysis.evaluate",
    "moments": "bvphys.analysis.moments",
    "Scenario": "bvphys.io.scenario",
    "load_scenario": "bvphys.io.scenario",
    "build_controller": "bvphys.io.controllers",
    "load_controller": "bvphys.io.controllers",
    "Trainer": "bvphys.learn.trainer",
}

if TYPE_CHECKING:
    from bvphys.analysis.evaluate import Evaluation, SigmaResult, evaluate, evaluate_tables
    from bvphys.analysis.filtered_moments import filtered_moments
    from bvphys.analysis.moments import moments
    from bvphys.io.controllers import build_controller, load_controller
    from bvphys.io.scenario import Scenario, load_scenario
    from bvphys.io.training import CmaesSettings, SpsaSettings, TrainParams, train_params
    from bvphys.learn.imitation import ImitationRecipe, imitate
    from bvphys.learn.trainer import Trainer
    from bvphys.model.controllers import LinearController, RBFBatch, RBFController
    from bvphys.model.filters import SensorFilter
    from bvphys.model.params import NoiseParams, PhysicsParams, VehicleParams
    from bvphys.model.protocol import Controller, Start
    from bvphys.model.recurrent import RecurrentController
    from bvphys.model.seeker import BayesSeeker
    from bvphys.model.steer import SteerController
    from bvphys.model.stimulus import Source, Stimulus
    from bvphys.model.swarm import Swarm, VehicleLight, crowd_start
    from bvphys.model.world import World
    from bvphys.sim.backends import RunSpec, make_backend
    from bvphys.sim.rollout import Rollout, simulate
    from bvphys.sim.saveat import SaveAt
    from bvphys.sim.state import SimState


__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)


__all__ = [
    "BayesSeeker",
    "ImitationRecipe",
    "RecurrentController",
    "imitate",
    "SteerController",
    "BvphysError",
    "CmaesSettings",
    "Evaluation",
    "SigmaResult",
    "SpsaSettings",
    "TrainParams",
    "train_params",
    "Controller",
    "LinearController",
    "NoiseParams",
    "PhysicsParams",
    "RBFBatch",
    "RBFController",
    "Rollout",
    "RunSpec",
    "SaveAt",
    "Scenario",
    "SensorFilter",
    "SimState",
    "Source",
    "Start",
    "Stimulus",
    "Swarm",
    "Trainer",
    "VehicleLight",
    "VehicleParams",
    "World",
    "__version__",
    "build_controller",
    "crowd_start",
    "evaluate",
    "evaluate_tables",
    "filtered_moments",
    "load_controller",
    "load_scenario",
    "make_backend",
    "moments",
    "simulate",
]

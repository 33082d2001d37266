"""The simulator backends behind one registry, each a pure ``init`` / ``step`` pair.

A run's constants are one frozen :class:`RunSpec` (world, controller, noise intensities,
step, flags). A backend is made for it by :func:`make_backend` and has the brax / gymnax
shape:

* ``init(poses0 (B, 3), rng) -> SimState``: the start, with the controller's memory
  (:meth:`~bvphys.model.controllers.Connection.init_state`; a settled filter draws from a
  child stream of ``rng`` spawned for it, never from the step noise);
* ``step(state, nb, record=None) -> SimState``: ``nb`` control steps. The step noise is
  a function of the state (its ``noise_key`` and step count) and of the vehicle's
  column ``noise_index[b]`` (default b): :func:`bvphys.model.philox.step_normals` in
  the numpy engine, the same counter-based draws computed inside the compiled kernels'
  loop (no noise array), so every backend and engine draws the same numbers.

=============  =============================================================
name           model
=============  =============================================================
``kinematic``  noisy readings, ``v_i = max(F(s_i), 0)``, Euler unicycle step
``sde``        the closed-loop SDE of eqs. (3)-(5), Euler–Maruyama
``physics``    pymunk rigid bodies with wheel forces and obstacles
=============  =============================================================

The vehicle update is written once per model: :func:`bvphys.sim.kinematic.kinematic_step`
and :func:`bvphys.sim.sde.sde_vehicle_step` (numpy, the reference), the block functions of
:mod:`bvphys.kernels` (their compiled twin for the cases they cover, held to the
reference at 1e-9) and :class:`bvphys.sim.physics.PhysicsBatch`. The episode bookkeeping
around it (reward of eq. 11, loss, stopping, recording) is :func:`reference_block`, once.

A backend that cannot model something a world holds refuses it: ``kinematic`` and
``sde`` have no bodies to collide, so a world with obstacles gets one line naming the
physics backend. :func:`register_backend` adds a backend; :func:`backend_names` is the
one list of names (the CLI's choices, the scenario checks).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.classes import AnyController
from bvphys.model.controllers import LinearController, RBFBatch, RBFController
from bvphys.model.philox import run_key
from bvphys.model.sensors import true_readings
from bvphys.model.world import World, heading_ok
from bvphys.sim.episodes import step_reward
from bvphys.sim.kinematic import kinematic_step, sense_and_act
from bvphys.sim.sde import sde_vehicle_step
from bvphys.sim.state import SimState, keep_stopped

if TYPE_CHECKING:  # the compiled kernels load with the first step that uses them
    from bvphys import kernels

FloatArray = NDArray[np.float64]

#: ``horizon`` for runs of no set length (the live viewer, the environments): time units.
UNBOUNDED_HORIZON = 1e6
#: ``engine`` choices: the numpy reference, the compiled kernels, or kernels where they apply.
ENGINES = ("auto", "numpy", "kernels")
#: Backends the compiled kernels (:mod:`bvphys.kernels`) can run.
COMPILED = ("kinematic", "sde")

#: ``move(poses (B, 3), eps (B, 2), memory) -> (new poses, readings (B, 2), wheels (B, 2),
#: new memory)``: one control step of a model, before the episode bookkeeping.
Move = Callable[
    [FloatArray, FloatArray, FloatArray | None],
    tuple[FloatArray, FloatArray, FloatArray, FloatArray | None],
]


@dataclass(frozen=True)
class RunSpec:
    """Everything constant over a run (the parameters passed into ``step``).

    Attributes:
        world: stimulus, body, noise form, obstacles, physics constants.
        controller: the connection function (its parameters; its memory is state).
        sigma: ``(B,)`` noise intensities.
        h: control step (time units).
        terminate: stop lost vehicles (training episodes) instead of letting them drive on.
        moving_only: count eq. (11)'s reward only while ``v > 0`` (the paper).
        horizon: the longest time the vehicles will drive (time units; physics lanes).
        noise_index: ``(B,)`` the noise column of each vehicle (common random numbers), or
            None for column b.
        engine: ``auto`` | ``numpy`` | ``kernels`` (see :func:`bvphys.sim.simulate`).
        threads: threads for the compiled kernels.
    """

    world: World
    controller: AnyController
    sigma: FloatArray
    h: float
    terminate: bool = False
    moving_only: bool = True
    horizon: float = UNBOUNDED_HORIZON
    noise_index: NDArray[np.intp] | None = None
    engine: str = "auto"
    threads: int = 1

    @property
    def batch_size(self) -> int:
        return int(self.sigma.shape[0])

    @property
    def n_noise(self) -> int:
        """Columns of standard normals drawn per step (``max(noise_index) + 1`` or B)."""
        if self.noise_index is None:
            return self.batch_size
        return int(self.noise_index.max()) + 1


class Backend(Protocol):
    """What every backend does (module docstring)."""

    spec: RunSpec

    def init(self, poses0: FloatArray, rng: np.random.Generator) -> SimState: ...

    def step(self, state: SimState, nb: int, record: kernels.Record | None = None) -> SimState: ...

    def compiled(self, state: SimState) -> bool:
        """Whether :meth:`step` runs in the compiled kernels for this state."""
        ...


def actor(spec: RunSpec) -> AnyController:
    """What acts in the numpy engine's step: the controller, or its compiled twin where
    the kernels have one (the Bayesian seeker's posterior update) and the engine allows."""
    if spec.engine == "numpy" or spec.controller.kind != "bayes":
        return spec.controller
    from bvphys.kernels.seeker import compiled_actor

    ctrl: AnyController = compiled_actor(spec.controller)
    return ctrl


def initial_state(spec: RunSpec, poses: FloatArray, rng: np.random.Generator) -> SimState:
    """A fresh :class:`SimState` at ``poses (B, 3)`` with the controller's initial memory
    and the run's noise key (:func:`bvphys.model.philox.run_key`, drawn after the
    memory); a settled filter draws ``(n_noise, 2)`` normals from ``rng.spawn(1)[0]``
    (the settling stream, which leaves ``rng``'s own numbers alone), so the step noise
    is the same with and without a filter."""
    w = spec.world

    def draw() -> FloatArray:
        eps = rng.spawn(1)[0].standard_normal((spec.n_noise, 2))
        return eps if spec.noise_index is None else eps[spec.noise_index]

    s_true = true_readings(w.stimulus, poses, w.vehicle.delta)
    memory = spec.controller.init_state(s_true, spec.sigma, w.noise, spec.h, draw, poses)
    return replace(SimState.start(poses, memory), noise_key=run_key(rng))


def step_noise(spec: RunSpec, state: SimState, nb: int) -> FloatArray:
    """``(nb, B, 2)`` the state's next ``nb`` steps of noise for the numpy engine's loop:
    the numpy reference (:meth:`SimState.normals`) with ``engine = "numpy"``, else its
    compiled twin (:func:`bvphys.kernels.noise.step_normals`, the same words, normals
    to a few ulp; ten times faster), as :func:`actor` takes the seeker's twin."""
    if spec.engine == "numpy" or not _have_numba():
        return state.normals(nb, spec.noise_index)
    from bvphys.kernels.noise import step_normals

    cols = np.ascontiguousarray(state.columns(spec.noise_index), dtype=np.uint64)
    out: FloatArray = step_normals(state.key(), cols, state.steps, nb)
    return out


def _have_numba() -> bool:
    from bvphys.kernels.scalar import HAVE_NUMBA

    return HAVE_NUMBA


def reference_block(
    spec: RunSpec,
    state: SimState,
    nb: int,
    record: kernels.Record | None,
    move: Move,
    eps: FloatArray | None = None,
) -> SimState:
    """``nb`` steps of ``move`` with the episode bookkeeping: eq. (11)'s reward while
    alive (and moving), the loss criterion, stopped vehicles (``terminate``) kept where
    they are with their memory; each step written to ``record`` if given. The block's
    step noise ``(nb, B, 2)`` is the state's (:meth:`SimState.normals`), or ``eps``
    where a caller has its own (an environment's stream held against the trainer's)."""
    if eps is None:
        eps = step_noise(spec, state, nb)
    poses, alive, lost, returns, memory = (
        state.poses,
        state.alive,
        state.lost,
        state.returns,
        state.memory,
    )
    stim, h = spec.world.stimulus, spec.h
    # a stopped vehicle keeps its memory: hand the step a copy, since a compiled twin
    # may update its own memory in place (:mod:`bvphys.kernels.seeker`)
    keep = spec.terminate
    for j in range(eps.shape[0]):
        given = memory.copy() if keep and memory is not None else memory
        new, readings, wheels, mem = move(poses, eps[j], given)
        returns = returns + np.where(alive, step_reward(readings, wheels, h, spec.moving_only), 0)
        if spec.terminate:
            new = keep_stopped(alive, new, poses)
            if mem is not None and memory is not None:
                mem = keep_stopped(alive, mem, memory)
        ok = heading_ok(stim, new)
        lost = lost | ~ok
        alive = alive & ok
        poses, memory = new, mem
        if record is not None:
            record.poses[j] = poses
            record.readings[j] = readings
            record.wheels[j] = wheels
            record.alive[j] = alive
    return replace(
        state,
        poses=poses,
        alive=alive,
        lost=lost,
        returns=returns,
        memory=memory,
        steps=state.steps + eps.shape[0],
    )


class _Reference:
    """A numpy model with a compiled twin (``kinematic``, ``sde``): the kernels run the
    block where they cover the case (:func:`bvphys.kernels.supported`), else numpy."""

    name = ""

    def __init__(self, spec: RunSpec) -> None:
        if spec.engine not in ENGINES:
            raise BvphysError(f"engine must be one of {', '.join(ENGINES)}, got {spec.engine!r}")
        if spec.world.obstacles:
            raise BvphysError(
                f"the {self.name} backend has no bodies to collide and would drive through "
                f"this world's {len(spec.world.obstacles)} obstacle(s); use --backend physics "
                "(or a world without obstacles)"
            )
        self.spec = spec
        self._actor = actor(spec)
        self._plan: kernels.KernelPlan | None = None
        self._compiled: bool | None = None

    def init(self, poses0: FloatArray, rng: np.random.Generator) -> SimState:
        return initial_state(self.spec, poses0, rng)

    def compiled(self, state: SimState) -> bool:
        """Whether the kernels run this backend's blocks: decided once, on the first state
        it sees (a raw-started filter, NaN until its first reading, keeps the numpy engine
        for the whole run), not again on every block."""
        if self._compiled is None:
            self._compiled = self._decide(state)
        return self._compiled

    def _decide(self, state: SimState) -> bool:
        sp = self.spec
        if sp.engine == "numpy" or self._actor is not sp.controller:
            return False  # a compiled twin (the seeker) acts inside the numpy loop
        from bvphys import kernels

        mem = state.memory
        if mem is None:
            ok = kernels.supported(sp.controller, sp.world, filtered=False)
        else:  # the SIMD kernels keep a filter started settled or handed over (not raw)
            ok = kernels.supported(sp.controller, sp.world) and bool(np.all(np.isfinite(mem)))
        # the kernels clip at 0 alone: a top speed (or no clip) takes the numpy engine
        ok = ok and sp.world.vehicle.clip_wheels and sp.world.vehicle.v_max is None
        if sp.engine == "kernels" and not ok:
            raise BvphysError(
                f"the compiled kernels do not support {type(sp.controller).__name__} here"
            )
        return ok

    def step(self, state: SimState, nb: int, record: kernels.Record | None = None) -> SimState:
        if not self.compiled(state):
            return reference_block(self.spec, state, nb, record, self.move)
        from bvphys import kernels

        sp = self.spec
        if self._plan is None:
            gains = None
            if state.memory is not None:
                gains = sp.controller.memory_gains(state.batch_size, sp.h)
            assert isinstance(sp.controller, LinearController | RBFController | RBFBatch)
            self._plan = kernels.plan(
                self.name,
                sp.world,
                sp.controller,
                sp.sigma,
                sp.h,
                sp.terminate,
                sp.threads,
                sp.moving_only,
                gains,
            )
        block = kernels.BlockState(state.poses, state.alive, state.lost, state.returns)
        noise = kernels.Noise(state.key(), state.steps, nb)
        kernels.run_block(self._plan, block, noise, record, sp.noise_index, state.memory)
        return replace(state, steps=state.steps + nb)

    def move(
        self, poses: FloatArray, eps: FloatArray, memory: FloatArray | None
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
        """One control step of the model's numpy reference (:data:`Move`)."""
        sp = self.spec
        return type(self).model(sp.world, self._actor, sp.sigma, poses, eps, sp.h, memory)

    #: the model's numpy step (its signature: :func:`bvphys.sim.kinematic.kinematic_step`)
    model: Callable[..., tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]]


class Kinematic(_Reference):
    """Noisy readings, the controller, the clipped wheels, an Euler unicycle step."""

    name = "kinematic"
    model = staticmethod(kinematic_step)


class Sde(_Reference):
    """Euler–Maruyama for eqs. (3)-(5) (a filtered controller: the 5-D split step); the
    equations are derived for ipsilateral wiring, so a contralateral controller is refused."""

    name = "sde"
    model = staticmethod(sde_vehicle_step)

    def __init__(self, spec: RunSpec) -> None:
        if not hasattr(spec.controller, "d2F"):
            raise BvphysError(
                f"the sde backend is eqs. (3)-(5) of a connection function F(s); the "
                f"{spec.controller.name} controller has none: run it on --backend kinematic "
                "or physics"
            )
        if not spec.controller.ipsilateral:
            raise BvphysError(
                "the sde backend is eqs. (3)-(5), derived for ipsilateral wiring (vehicle 3a); "
                "run a contralateral vehicle on --backend kinematic or physics"
            )
        if spec.world.vehicle.v_max is not None:
            raise BvphysError(
                "the sde backend is eqs. (3)-(5), which have no top wheel speed; set no "
                "vehicle.v_max, or run on --backend kinematic or physics"
            )
        super().__init__(spec)


class Physics:
    """pymunk rigid bodies (:class:`bvphys.sim.physics.PhysicsBatch`, the engine state);
    ``engine = "numpy"`` computes the wheel forces in numpy instead of the kernel."""

    name = "physics"

    def __init__(self, spec: RunSpec) -> None:
        if spec.engine == "kernels":
            raise BvphysError("the compiled kernels do not run the physics backend")
        self.spec = spec
        self._actor = actor(spec)

    def init(self, poses0: FloatArray, rng: np.random.Generator) -> SimState:
        from bvphys.sim.physics import PhysicsBatch  # pymunk only when asked for

        sp = self.spec
        state = initial_state(sp, poses0, rng)
        batch = PhysicsBatch(
            sp.world, sp.controller, sp.sigma, sp.h, poses0, sp.horizon, sp.engine != "numpy"
        )
        return replace(state, engine=batch)

    def compiled(self, state: SimState) -> bool:
        return False

    def step(self, state: SimState, nb: int, record: kernels.Record | None = None) -> SimState:
        sp, batch = self.spec, state.engine
        if batch is None:
            raise BvphysError("a physics state carries its bodies: make it with init")
        w = sp.world

        def move(
            poses: FloatArray, e: FloatArray, memory: FloatArray | None
        ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
            now = batch.current_poses()  # the bodies' own state is the truth
            readings, commands, mem = sense_and_act(w, self._actor, sp.sigma, now, e, sp.h, memory)
            wheels = w.vehicle.clip(commands)
            return batch.drive(wheels), readings, wheels, mem

        out = reference_block(sp, state, nb, record, move)
        return replace(out, contacts=batch.contact_counts())


_REGISTRY: dict[str, Callable[[RunSpec], Backend]] = {}


def register_backend(name: str, factory: Callable[[RunSpec], Backend]) -> None:
    """Make ``factory(spec) -> Backend`` available as backend ``name``."""
    _REGISTRY[name] = factory


def backend_names() -> tuple[str, ...]:
    """The registered backends, in registration order."""
    return tuple(_REGISTRY)


def check_backend(name: str, where: str = "backend") -> str:
    """``name`` if it is a registered backend, else a one-line error naming the choices."""
    if name not in _REGISTRY:
        raise BvphysError(f"unknown {where} {name!r}; choose one of {', '.join(_REGISTRY)}")
    return name


def make_backend(name: str, spec: RunSpec) -> Backend:
    """The backend ``name`` bound to the run ``spec`` (refusing what it cannot model)."""
    return _REGISTRY[check_backend(name)](spec)


register_backend("kinematic", Kinematic)
register_backend("sde", Sde)
register_backend("physics", Physics)

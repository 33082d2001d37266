"""The simulator backends behind one registry, each a pure ``init`` / ``step`` pair.

A run's constants are one frozen `RunSpec` (world, controller, noise intensities,
step, flags). A backend is made for it by `make_backend` and has the brax / gymnax
shape:

* ``init(poses0 (B, 3), rng) -> SimState``: the start, with the controller's state
  (its ``init_start`` or ``init``, `bvphys.model.protocol`, from the first step's
  readings; a settled filter draws from a child stream of ``rng`` spawned for it, never
  from the step noise);
* ``step(state, nb, record=None) -> SimState``: ``nb`` control steps. The step noise is
  a function of the state (its ``noise_key`` and step count) and of the vehicle's
  column ``noise_index[b]`` (default b): `bvphys.model.philox.step_normals` in
  the numpy engine, the same counter-based draws computed inside the compiled kernels'
  loop (no noise array), so every backend and engine draws the same numbers.

- ```kinematic```: noisy readings, ``v_i = max(F(s_i), 0)``, Euler unicycle step
- ```sde```: the closed-loop SDE of eqs. (3)-(5), Euler–Maruyama
- ```physics```: pymunk rigid bodies with wheel forces and obstacles

The closed loop is written once (`bvphys.sim.loop`): the kinematic and physics
bodies (`KinematicBody`, `bvphys.sim.bodies.PhysicsBody`)
behind ``sense`` and ``move``, the sde backend's fused step
(`bvphys.sim.sde.sde_vehicle_step`), the accounting (reward of eq. 11, loss,
stopping, recording) around them. The compiled twins are chosen by the kernels' dispatch
on (backend, controller class) (`bvphys.kernels.twins`): the block kernels for the
whole loop where they apply, a compiled actor (the seeker's) inside the numpy loop.
Backends are pure: they cache nothing from the states they see.

A backend that cannot model something a world holds refuses it: ``kinematic`` and
``sde`` have no bodies to collide, so a world with obstacles gets one line naming the
physics backend. `register_backend` adds a backend; `backend_names` is the
one list of names (the CLI's choices, the scenario checks), `body_names` those
with a body, whose loop has an action seam (the environments').
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.philox import run_key
from bvphys.model.protocol import Start, require, start_state, wiring
from bvphys.model.world import sensed
from bvphys.sim import loop
from bvphys.sim.sde import sde_vehicle_step
from bvphys.sim.spec import RunSpec
from bvphys.sim.state import SimState

if TYPE_CHECKING:  # the compiled kernels load with the first step that uses them
    from bvphys import kernels

FloatArray = NDArray[np.float64]

#: ``engine`` choices: the numpy reference, the compiled kernels, or kernels where they apply.
ENGINES = ("auto", "numpy", "compiled")


class Backend(Protocol):
    """What every backend does (module docstring)."""

    spec: RunSpec

    def init(self, poses0: FloatArray, rng: np.random.Generator) -> SimState: ...

    def step(self, state: SimState, nb: int, record: kernels.Record | None = None) -> SimState: ...

    def compiled(self, state: SimState) -> bool:
        """Whether `step` runs in the compiled block kernels for this state."""
        ...


def actor(spec: RunSpec) -> Any:
    """What acts in the numpy loop: the controller, or its compiled actor where the
    kernels have one (the seeker's posterior update) and the engine allows."""
    if spec.engine == "numpy":
        return spec.controller
    from bvphys.kernels.twins import actor_twin

    twin = actor_twin(spec.controller)
    return spec.controller if twin is None else twin


def start_of(
    spec: RunSpec, poses: FloatArray, readings: FloatArray, rng: np.random.Generator
) -> Start:
    """What the vehicles know at ``poses (B, 3)`` with their first ``readings (B, 2)``;
    a settled filter's draw is ``(n_noise, 2)`` normals from ``rng.spawn(1)[0]`` (the
    settling stream, which leaves ``rng``'s own numbers alone), so the step noise is the
    same with and without a filter."""
    w = spec.world

    def settle() -> FloatArray:
        eps = rng.spawn(1)[0].standard_normal((spec.n_noise, 2))
        return eps if spec.noise_index is None else eps[spec.noise_index]

    s_true = sensed(w, poses)
    return Start(readings, s_true, poses, spec.sigma, w.noise, spec.h, settle)


def initial_state(
    spec: RunSpec,
    poses: FloatArray,
    rng: np.random.Generator,
    sense: Callable[[FloatArray, Any, FloatArray], FloatArray],
    space: Any = None,
) -> SimState:
    """A fresh `SimState` at ``poses (B, 3)``: the run's noise key
    (`bvphys.model.philox.run_key`), then the controller's first state from what
    it knows there (`start_of`), its readings those of step 0 (``sense(poses,
    space, eps)`` with step 0's normals: what the first ``act`` gets)."""
    state = replace(SimState.start(poses), noise_key=run_key(rng), space=space)
    first = sense(state.poses, space, step_noise(spec, state, 1)[0])
    ctrl_state = start_state(spec.controller, start_of(spec, state.poses, first, rng))
    return replace(state, ctrl_state=ctrl_state)


def step_noise(spec: RunSpec, state: SimState, nb: int) -> FloatArray:
    """``(nb, B, 2)`` the state's next ``nb`` steps of noise for the numpy loop: the
    numpy reference (`SimState.normals`) with ``engine = "numpy"``, else its
    compiled twin (`bvphys.kernels.noise.step_normals`, the same words, normals
    to a few ulp; ten times faster)."""
    if spec.engine == "numpy":
        return state.normals(nb, spec.noise_index)
    return draw_normals(spec.engine, state.key(), state.columns(spec.noise_index), state.steps, nb)


def draw_normals(
    engine: str, key: NDArray[np.uint32], columns: NDArray[np.intp], step0: int, nb: int
) -> FloatArray:
    """``(nb, B, 2)`` the step noise of the vehicles in ``columns (B,)`` at control steps
    ``step0 ..`` under ``key (2,)``: `bvphys.model.philox.step_normals` with ``engine =
    "numpy"``, else its compiled twin (what `step_noise` draws; the swarm environment
    draws it too)."""
    if engine == "numpy":
        from bvphys.model.philox import step_normals as reference

        return reference(key, columns, step0, nb)
    from bvphys.kernels.noise import step_normals
    from bvphys.kernels.runner import owned

    out: FloatArray = step_normals(key, owned(columns, np.uint64), step0, nb)
    return out


def numpy_block(
    spec: RunSpec,
    state: SimState,
    nb: int,
    record: kernels.Record | None,
    move: loop.Move,
) -> SimState:
    """``nb`` steps of ``move`` in the numpy loop (`bvphys.sim.loop.block`) on the
    state's step noise."""
    eps = step_noise(spec, state, nb)
    sp = spec
    return loop.block(sp.world, sp.h, sp.terminate, sp.moving_only, state, eps, move, record)


def _check_engine(spec: RunSpec) -> None:
    if spec.engine not in ENGINES:
        raise BvphysError(f"engine must be one of {', '.join(ENGINES)}, got {spec.engine!r}")


def _refuse_swarm(spec: RunSpec, name: str) -> None:
    """One line for a backend without bodies or vehicle lights given a swarm that needs
    them (or a dark world)."""
    w = spec.world
    if w.swarm is not None and (w.interacts or not w.fixed_light):
        raise BvphysError(
            f"the {name} backend has no bodies to collide and no vehicle lights: this "
            f"world's {w.swarm.size} vehicles touch or see each other; use --backend physics"
        )


class _Reference:
    """A numpy model with a compiled twin (``kinematic``, ``sde``): the block kernels run
    a block where they cover the case (`bvphys.kernels.twins.block_twin`, asked for
    each block), else the numpy loop."""

    name = ""

    def __init__(self, spec: RunSpec) -> None:
        _refuse_swarm(spec, self.name)
        self._check(spec)
        _check_engine(spec)
        if spec.world.obstacles:
            raise BvphysError(
                f"the {self.name} backend has no bodies to collide and would drive through "
                f"this world's {len(spec.world.obstacles)} obstacle(s); use --backend physics "
                "(or a world without obstacles)"
            )
        self.spec = spec
        self.body = loop.KinematicBody(spec.world, spec.sigma, spec.h)
        act = actor(spec)
        #: a compiled actor runs inside the numpy loop (engine "compiled" is met by it)
        self._compiled_actor = act is not spec.controller
        self._move = self._numpy_move(act)
        self._plan: kernels.KernelPlan | None = None  # made from the spec alone

    def _check(self, spec: RunSpec) -> None:
        """Refuse what this model cannot run (after the swarm check, before the rest)."""

    def _numpy_move(self, act: Any) -> loop.Move:  # pragma: no cover - subclasses
        raise NotImplementedError

    def init(self, poses0: FloatArray, rng: np.random.Generator) -> SimState:
        return initial_state(self.spec, poses0, rng, self.body.sense)

    def compiled(self, state: SimState) -> bool:
        sp = self.spec
        if sp.engine == "numpy":
            return False
        from bvphys.kernels.twins import block_twin

        ok = block_twin(self.name, sp.world, sp.controller, state.ctrl_state)
        if sp.engine == "compiled" and not ok and not self._compiled_actor:
            raise BvphysError(
                f"the compiled kernels do not support {type(sp.controller).__name__} on the "
                f"{self.name} backend here; use engine auto or numpy"
            )
        return ok

    def step(self, state: SimState, nb: int, record: kernels.Record | None = None) -> SimState:
        if not self.compiled(state):
            return numpy_block(self.spec, state, nb, record, self._move)
        from bvphys import kernels

        sp = self.spec
        if self._plan is None:
            gains = None
            if state.ctrl_state is not None:
                gains = sp.controller.filter_gains(state.batch_size, sp.h)  # type: ignore[attr-defined]
            self._plan = kernels.plan(
                self.name,
                sp.world,
                sp.controller,  # type: ignore[arg-type]
                sp.sigma,
                sp.h,
                sp.terminate,
                sp.threads,
                sp.moving_only,
                gains,
            )
        block = kernels.BlockState(state.poses, state.alive, state.lost, state.returns)
        noise = kernels.Noise(state.key(), state.steps, nb)
        values = None if state.ctrl_state is None else state.ctrl_state.values
        kernels.run_block(self._plan, block, noise, record, sp.noise_index, values)
        return replace(state, steps=state.steps + nb)


class Kinematic(_Reference):
    """Noisy readings, the controller, the clipped wheels, an Euler unicycle step."""

    name = "kinematic"

    def _numpy_move(self, act: Any) -> loop.Move:
        return loop.closed_move(self.body, act, self.spec.world, self.spec.h)


class Sde(_Reference):
    """Euler–Maruyama for eqs. (3)-(5) (a filtered controller: the 5-D split step); the
    equations are derived for an ipsilateral connection function F(s) (capability
    ``connection``), with no top wheel speed."""

    name = "sde"

    def _check(self, spec: RunSpec) -> None:
        fix = "run it on --backend kinematic or physics"
        require(spec.controller, "connection", "the sde backend (eqs. 3-5)", fix)
        if wiring(spec.controller) != "ipsilateral":
            raise BvphysError(
                "the sde backend is eqs. (3)-(5), derived for ipsilateral wiring (vehicle 3a); "
                "run a contralateral vehicle on --backend kinematic or physics"
            )
        if spec.world.vehicle.v_max is not None:
            raise BvphysError(
                "the sde backend is eqs. (3)-(5), which have no top wheel speed; set no "
                "vehicle.v_max, or run on --backend kinematic or physics"
            )

    def _numpy_move(self, act: Any) -> loop.Move:
        sp = self.spec

        def move(
            poses: FloatArray, eps: FloatArray, ctrl_state: Any, space: Any
        ) -> tuple[FloatArray, FloatArray, FloatArray, Any]:
            return sde_vehicle_step(sp.world, act, sp.sigma, poses, eps, sp.h, ctrl_state)

        return move


class Physics:
    """pymunk rigid bodies (`bvphys.sim.bodies.PhysicsBody`; the state's ``space``
    holds them); ``engine = "numpy"`` computes the wheel forces in numpy instead of the
    kernel."""

    name = "physics"

    def __init__(self, spec: RunSpec) -> None:
        _check_engine(spec)
        if spec.engine == "compiled":
            raise BvphysError("the compiled kernels do not run the physics backend")
        from bvphys.sim.bodies import PhysicsBody  # pymunk only when asked for
        from bvphys.sim.contact import colliding

        if spec.terminate and colliding(spec.world):
            raise BvphysError(
                "a stopped vehicle of a swarm would still be a body among the others: run "
                "a swarm world without terminate (the swarm environment stops lost vehicles)"
            )
        self.spec = spec
        self.body = PhysicsBody(spec)
        self._move = loop.closed_move(self.body, actor(spec), spec.world, spec.h)

    def init(self, poses0: FloatArray, rng: np.random.Generator) -> SimState:
        space = self.body.space(poses0)
        return initial_state(self.spec, poses0, rng, self.body.sense, space)

    def compiled(self, state: SimState) -> bool:
        return False

    def step(self, state: SimState, nb: int, record: kernels.Record | None = None) -> SimState:
        space = state.space
        if space is None:
            raise BvphysError("a physics state carries its bodies: make it with init")
        space.check_horizon((state.steps + nb) * self.spec.h)
        out = numpy_block(self.spec, state, nb, record, self._move)
        return replace(out, contacts=space.contact_counts())


_REGISTRY: dict[str, Callable[[RunSpec], Backend]] = {}
_BODIES: dict[str, Callable[[RunSpec], loop.Body]] = {}


def register_backend(
    name: str,
    factory: Callable[[RunSpec], Backend],
    body: Callable[[RunSpec], loop.Body] | None = None,
) -> None:
    """Make ``factory(spec) -> Backend`` available as backend ``name``; ``body(spec) ->
    Body`` where its loop has a body (and so an action seam for the environments)."""
    _REGISTRY[name] = factory
    if body is not None:
        _BODIES[name] = body


def backend_names() -> tuple[str, ...]:
    """The registered backends, in registration order."""
    return tuple(_REGISTRY)


def body_names() -> tuple[str, ...]:
    """The backends with a body (``sense`` / ``move``): those an agent can drive."""
    return tuple(_BODIES)


def check_backend(name: str, where: str = "backend", choices: tuple[str, ...] = ()) -> str:
    """``name`` if it is a registered backend (of ``choices`` where given), else a
    one-line error naming the choices."""
    names = choices or backend_names()
    if name not in names:
        raise BvphysError(f"unknown {where} {name!r}; choose one of {', '.join(names)}")
    return name


def make_backend(name: str, spec: RunSpec) -> Backend:
    """The backend ``name`` bound to the run ``spec`` (refusing what it cannot model)."""
    return _REGISTRY[check_backend(name)](spec)


def make_body(name: str, spec: RunSpec) -> loop.Body:
    """The body of backend ``name`` for the run ``spec`` (an environment's loop)."""
    return _BODIES[check_backend(name, "backend with a body", body_names())](spec)


def _physics_body(spec: RunSpec) -> loop.Body:
    from bvphys.sim.bodies import PhysicsBody

    return PhysicsBody(spec)


register_backend(
    "kinematic", Kinematic, lambda spec: loop.KinematicBody(spec.world, spec.sigma, spec.h)
)
register_backend("sde", Sde)
register_backend("physics", Physics, _physics_body)

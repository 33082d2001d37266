"""One ``simulate`` for every backend, returning a `Rollout` and the final state.

``simulate(world, controller, poses0 (B, 3), duration, h, rng, backend=...)`` integrates
B vehicles for ``T = round(duration / h)`` steps: the backend's ``init``, then its
``step`` over blocks of steps, keeping what ``save`` (`SaveAt`)
asks for: every step, given times, spans, or the start and the end alone (the run is the
same whatever is kept, so no caller splits a run to observe it). The noise of one step
is ``(B, 2)`` standard normals (left, right), counter-based: Philox4x32-10 keyed by the
run's key (two words drawn from ``rng``, the run's only use of it for the steps) at the
counter (step, vehicle column), `bvphys.model.philox.step_normals`. Every backend
turns them into sensor noise (kinematic, physics) or Wiener increments ``sqrt(h) eps``
(sde), and every engine computes the same draws (the compiled kernels inside their
loop), so the same seed gives the same draws on any backend, engine, thread count or
batch split, and trajectories can be compared one by one. A settled sensor filter draws
its start from a child stream of ``rng`` (`bvphys.sim.backends.start_of`), so runs
that differ only in the controller share their step noise exactly.

A run continues from where another stopped by handing over its final state:
``simulate(world, ctrl, None, t2, h, rng, state=roll.state)``; the state carries the key
and the step count, so the continuation draws what one run would (``rng`` is then not
used). The state is copied, never changed.

Episode logic (Section II-A, MODEL.md): a vehicle is *lost* once its heading deviates
more than 90 degrees from the direction of the stimulus gradient (for the paper's
single isotropic source: the direction to the source), i.e. ``e_h . grad S < 0``.
``alive[t]`` is false from the first lost pose on. With ``terminate=True`` (training
episodes) a lost vehicle stops there and earns no more reward; otherwise (evaluation)
it drives on and ``lost`` records that it ever lost the source. The reward of a step
is eq. (11): the sum of the two noisy readings times ``h``, counted while the vehicle
is alive and moves forward (``v > 0``).

**The body a controller was made for** (capability ``body``, `fit_body`): a
controller that declares a top speed or a body geometry (a ladder class, a trained file)
drives a world whose vehicle agrees with it: a world that sets none takes the
controller's, one that contradicts it is refused with one line.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys import kernels
from bvphys.errors import BvphysError
from bvphys.model.floats import as_float64
from bvphys.model.params import MAX_SIGMA, NoiseParams, steps_for
from bvphys.model.philox import run_key
from bvphys.model.protocol import Controller, has
from bvphys.model.seeding import RNGLike, as_generator
from bvphys.model.world import World
from bvphys.sim.backends import Backend, RunSpec, make_backend
from bvphys.sim.saveat import Plan, SaveAt
from bvphys.sim.state import SimState

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Largest block of standard normals the numpy engine holds at once (values): 2^17
#: values (1 MiB) stay in the L2 cache between the draw and the step that reads them.
#: The compiled kernels draw inside their loop and take a whole segment as one block.
_NOISE_BLOCK = 1 << 17
#: Fewest steps per block (for very large batches the block grows past _NOISE_BLOCK).
_MIN_BLOCK_STEPS = 4
#: What ``record=True`` keeps (every step), and ``record=False`` (the start and the end).
EVERY_STEP = SaveAt(steps=True)
ENDS = SaveAt()


@dataclass
class Rollout:
    """The result of `simulate` for B vehicles over T steps: the K kept steps
    (`SaveAt`; every step, K = T + 1, by default).

    Attributes:
        times: ``(K,)`` the kept steps' times (time units, from the run's start).
        poses: ``(K, B, 3)`` poses ``(x, y, theta)`` at the kept steps.
        readings: ``(T, B, 2)`` noisy readings (left, right) when every step is kept,
            else ``(0, B, 2)``.
        wheel_speeds: ``(T, B, 2)`` wheel speeds, likewise.
        alive: ``(K, B)`` not yet lost.
        state: the `SimState` at the end: hand it to the next
            `simulate` as ``state`` to continue the run.
        steps: ``(K,)`` the kept steps' indices (0 .. T, from this run's start).
        values: ``SaveAt.fn`` of the controller state at each of ``SaveAt.ts``.
        h: the control step (time units).
    """

    times: FloatArray
    poses: FloatArray
    readings: FloatArray
    wheel_speeds: FloatArray
    alive: BoolArray
    state: SimState
    steps: NDArray[np.intp] = field(default_factory=lambda: np.zeros(0, dtype=np.intp))
    values: tuple[object, ...] = ()
    h: float = 0.05

    def at(self, t: float) -> FloatArray:
        """``(B, 3)`` the poses kept at time ``t`` (time units from this run's start)."""
        return self.poses[self._index(t)]

    def between(self, t0: float, t1: float) -> FloatArray:
        """``(k, B, 3)`` the poses kept from ``t0`` to ``t1`` (inclusive)."""
        return self.poses[self._index(t0) : self._index(t1) + 1]

    def _index(self, t: float) -> int:
        k = steps_for(t, self.h) if t > 0 else 0
        i = int(np.searchsorted(self.steps, k))
        if i >= self.steps.size or self.steps[i] != k:
            raise BvphysError(f"the run kept no poses at t = {t:g}: ask for it with SaveAt")
        return i

    @property
    def final_poses(self) -> FloatArray:
        """``(B, 3)``."""
        return self.state.poses

    @property
    def lost(self) -> BoolArray:
        """``(B,)`` ever lost the source (since the state's run began)."""
        return self.state.lost

    @property
    def returns(self) -> FloatArray:
        """``(B,)`` total reward of eq. (11) (alive, forward steps only)."""
        return self.state.returns

    @property
    def contacts(self) -> NDArray[np.int64]:
        """``(B,)`` control steps spent touching an obstacle (physics backend)."""
        return self.state.contacts

    @property
    def batch_size(self) -> int:
        return int(self.poses.shape[1])


def _sigma_array(sigma: FloatArray | float | None, noise: NoiseParams, b: int) -> FloatArray:
    sig = np.broadcast_to(as_float64(noise.sigma if sigma is None else sigma), (b,))
    if np.any(~np.isfinite(sig)) or np.any(sig < 0) or np.any(sig > MAX_SIGMA):
        bad = sig[~(np.isfinite(sig) & (sig >= 0) & (sig <= MAX_SIGMA))][0]
        raise BvphysError(
            f"sigma (noise intensity) must be a finite number in [0, {MAX_SIGMA:g}], got {bad}"
        )
    return np.array(sig, dtype=np.float64)  # a writable copy (see kernels.runner.owned)


def check_poses(poses0: FloatArray) -> FloatArray:
    """Validate start poses ``(B, 3)``; returns a float copy."""
    p = np.array(poses0, dtype=float)
    if p.ndim == 1 and p.shape == (3,):
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] == 0:
        raise BvphysError(f"start poses must have shape (B, 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise BvphysError("start poses must be finite numbers")
    return p


def _noise_index(noise_index: NDArray[np.intp] | None, b: int) -> NDArray[np.intp] | None:
    if noise_index is None:
        return None
    idx = np.asarray(noise_index, dtype=np.intp)
    if idx.shape != (b,) or idx.min() < 0:
        raise BvphysError(f"noise_index must be (B,) = ({b},) non-negative integers")
    return idx


def _continued(state: SimState, h: float) -> SimState:
    """A caller's state, checked, copied (never written to)."""
    return state.check().copy()


#: VehicleParams fields a controller may say it needs (capability ``body``).
BODY_KEYS = ("v_max", "delta", "wheelbase")


def fit_body(world: World, controller: Controller) -> World:
    """``world`` with the body ``controller`` was made for (capability ``body``): each
    quantity it names that the world leaves unset (``v_max`` None) is taken from it; one
    the world sets otherwise is refused with a line naming both. A controller that
    declares nothing drives the world as it is."""
    if not has(controller, "body"):
        return world
    needs = dict(controller.body_needs())  # type: ignore[attr-defined]
    veh, changes = world.vehicle, {}
    for key, want in needs.items():
        if key not in BODY_KEYS:
            raise BvphysError(f"a controller's body_needs names {key!r}; use {BODY_KEYS}")
        have = getattr(veh, key)
        if have is None:
            changes[key] = float(want)
        elif not np.isclose(have, want, rtol=1e-12, atol=0.0):
            raise BvphysError(
                f"the controller was made for a body with vehicle.{key} = {want:g}, but this "
                f"world's vehicle has {key} = {have:g}; drive it in the body it was made for "
                f"(or leave vehicle.{key} unset)"
            )
    if not changes:
        return world
    return replace(world, vehicle=replace(veh, **changes))  # type: ignore[arg-type]


def simulate(
    world: World,
    controller: Controller,
    poses0: FloatArray | None,
    duration: float,
    h: float,
    rng: RNGLike = None,
    *,
    backend: str = "kinematic",
    sigma: FloatArray | float | None = None,
    terminate: bool = False,
    record: bool = True,
    save: SaveAt | None = None,
    engine: str = "auto",
    threads: int = 1,
    noise_index: NDArray[np.intp] | None = None,
    reward_moving_only: bool = True,
    state: SimState | None = None,
    lane_extent: float | None = None,
) -> Rollout:
    """Simulate B vehicles from ``poses0 (B, 3)`` (or ``state``) for ``duration`` time units.

    Args:
        world: stimulus, vehicle geometry, noise form (and obstacles, physics constants);
            fitted to the body the controller was made for (`fit_body`).
        controller: any controller of the protocol (`bvphys.model.protocol`): its
            parameters; its state is the run's.
        poses0: start poses ``(B, 3)``; None to continue ``state``.
        duration: time units; ``T = round(duration / h)`` steps.
        h: step (time units).
        rng: the only source of randomness: the run's noise key (two 32-bit draws; the
            step noise is counter-based under it, module docstring) and a settled
            filter's start (a child stream of it); a Generator, or anything
            ``np.random.default_rng`` takes (an int seed, a SeedSequence; None, the
            default as in numpy: fresh entropy, a different run each time). Positional
            or ``rng=`` by keyword, as in `bvphys.evaluate`.
        backend: a name of `bvphys.sim.backends.backend_names`: ``kinematic`` |
            ``sde`` | ``physics``. ``kinematic`` and ``sde`` refuse a world with obstacles.
        sigma: noise intensity, scalar or per vehicle ``(B,)``; default ``world.noise.sigma``.
        terminate: stop lost vehicles (training episodes) instead of letting them drive on.
        record: keep every step (the default), or only the start and the end.
        save: what to keep instead (`SaveAt`: every step,
            given times, spans, a trailing window); overrides ``record``.
        engine: ``numpy`` (the reference), ``compiled`` (the compiled kernels of
            `bvphys.kernels`, same numbers to rounding) or ``auto`` (the kernels
            where the backend and controller allow them).
        threads: threads for the compiled kernels (vehicles are independent and their
            draws are counter-based, so the result does not depend on it).
        noise_index: ``(B,)`` column of the noise each vehicle uses: vehicles with the same
            index share their draws (common random numbers, e.g. SPSA's plus and minus
            runs); a sub-batch given the columns it has in a larger batch draws what it
            draws there.
        reward_moving_only: count the reward only while ``v > 0`` (the paper); if false,
            at every alive step.
        state: a `Rollout.state` to continue from (its poses, flags, reward,
            contacts and the controller's state: a vehicle stopped with ``terminate``
            stays stopped, a filter keeps its value); it is copied, never changed.
            Without it the backend's ``init`` starts the run.
        lane_extent: the physics lanes' farthest start (length units; obstacles), or
            None for the batch's own: a shard of a batch (`bvphys.sim.shards`) given
            the whole batch's gets the lanes, and so the numbers, the whole batch has.
    """
    if not (np.isfinite(h) and h > 0):
        raise BvphysError(f"the time step h must be > 0, got {h}")
    if not (np.isfinite(duration) and duration > 0):
        raise BvphysError(f"the duration must be > 0, got {duration}")
    if h > duration:
        raise BvphysError(f"the time step h = {h:g} is longer than the run ({duration:g})")
    rng = as_generator(rng)
    poses = None if poses0 is None else check_poses(poses0)
    if poses is None and state is None:
        raise BvphysError("simulate needs start poses (B, 3) or a state to continue")
    if poses is not None and state is not None:
        raise BvphysError("give simulate start poses or a state to continue, not both")
    b = poses.shape[0] if poses is not None else state.batch_size  # type: ignore[union-attr]
    n = steps_for(duration, h)
    plan = (save or (EVERY_STEP if record else ENDS)).plan(n, h)
    world = fit_body(world, controller)
    t0 = 0.0 if state is None else state.steps * h
    spec = RunSpec(
        world,
        controller,
        _sigma_array(sigma, world.noise, b),
        h,
        terminate,
        reward_moving_only,
        t0 + duration,
        _noise_index(noise_index, b),
        engine,
        threads,
        lane_extent,
    )
    backend_ = make_backend(backend, spec)
    if state is None:
        assert poses is not None
        st = backend_.init(poses, rng)
    else:
        st = _continued(state, h)
    if st.noise_key is None:  # a caller's bare SimState.start: key it from rng
        st = replace(st, noise_key=run_key(rng))
    return _run(backend_, st, plan, save.fn if save is not None else None, b, h, t0)


def _run(
    backend: Backend, st: SimState, plan: Plan, fn: Any, b: int, h: float, t0: float
) -> Rollout:
    """The run's blocks (`Plan.segments`), keeping what ``plan`` says."""
    step, compiled = backend.step, backend.compiled
    k_rows = plan.kept.size
    path = np.empty((k_rows, b, 3))
    alive_path = np.empty((k_rows, b), dtype=bool)
    path[0], alive_path[0] = st.poses, st.alive
    n = plan.n
    read_path = np.empty((n if plan.readings else 0, b, 2))
    wheel_path = np.empty((n if plan.readings else 0, b, 2))
    values: list[object] = []
    ts = set(plan.ts.tolist())
    if 0 in ts and fn is not None:
        values.append(fn(st.ctrl_state))
    for k0, k1, recorded in plan.segments():
        # the numpy loop holds a block's noise: at least a few steps per block, each
        # loads and stores the whole state; the kernels draw in their loop, one block
        whole = compiled(st)
        block = k1 - k0 if whole else max(_MIN_BLOCK_STEPS, _NOISE_BLOCK // (2 * b))
        for a in range(k0, k1, block):
            nb = min(block, k1 - a)
            rec = None
            if recorded:
                i = plan.position(a + 1)
                if plan.readings:
                    reads, wheels = read_path[a : a + nb], wheel_path[a : a + nb]
                else:  # a span keeps poses: its readings go to scratch rows
                    reads, wheels = np.empty((nb, b, 2)), np.empty((nb, b, 2))
                rec = kernels.Record(path[i : i + nb], reads, wheels, alive_path[i : i + nb])
            st = step(st, nb, rec)
        if not recorded:
            i = plan.position(k1)
            path[i], alive_path[i] = st.poses, st.alive
        if k1 in ts and fn is not None:
            values.append(fn(st.ctrl_state))
    return Rollout(
        t0 + plan.kept.astype(np.float64) * h,
        path,
        read_path,
        wheel_path,
        alive_path,
        st,
        plan.kept,
        tuple(values),
        h,
    )

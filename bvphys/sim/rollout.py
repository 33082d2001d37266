"""One ``simulate`` for every backend, returning a :class:`Rollout` and the final state.

``simulate(world, controller, poses0 (B, 3), t_f, h, rng, backend=...)`` integrates B
vehicles for ``T = round(t_f / h)`` steps: the backend's ``init``, then its ``step``
over blocks of noise, recording as it goes (:mod:`bvphys.sim.backends`). The noise of
one step is ``(B, 2)`` standard normals (left, right), counter-based: Philox4x32-10
keyed by the run's key (two words drawn from ``rng``, the run's only use of it for the
steps) at the counter (step, vehicle column), :func:`bvphys.model.philox.step_normals`.
Every backend turns them into sensor noise (kinematic, physics) or Wiener increments
``sqrt(h) eps`` (sde), and every engine computes the same draws (the compiled kernels
inside their loop), so the same seed gives the same draws on any backend, engine,
thread count or batch split, and trajectories can be compared one by one. A settled
sensor filter draws its start from a child stream of ``rng``
(:func:`bvphys.sim.backends.initial_state`), so runs that differ only in the controller
share their step noise exactly.

A run continues from where another stopped by handing over its final state:
``simulate(world, ctrl, None, t2, h, rng, state=roll.state)`` (evaluation's arrival
window and the trainer's reward times run in segments this way); the state carries the
key and the step count, so the segments draw what one run would (``rng`` is then not
used).

Episode logic (Section II-A, MODEL.md): a vehicle is *lost* once its heading deviates
more than 90 degrees from the direction of the stimulus gradient (for the paper's
single isotropic source: the direction to the source), i.e. ``e_h . grad S < 0``.
``alive[t]`` is false from the first lost pose on. With ``terminate=True`` (training
episodes) a lost vehicle stops there and earns no more reward; otherwise (evaluation)
it drives on and ``lost`` records that it ever lost the source. The reward of a step
is eq. (11): the sum of the two noisy readings times ``h``, counted while the vehicle
is alive and moves forward (``v > 0``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from bvphys import kernels
from bvphys.errors import BvphysError
from bvphys.model.classes import AnyController
from bvphys.model.params import MAX_SIGMA, NoiseParams, steps_for
from bvphys.model.philox import run_key
from bvphys.model.seeding import RNGLike, as_generator
from bvphys.model.world import World
from bvphys.sim.backends import RunSpec, make_backend
from bvphys.sim.state import SimState

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Largest block of standard normals the numpy engine holds at once (values): 2^17
#: values (1 MiB) stay in the L2 cache between the draw and the step that reads them.
#: The compiled kernels draw inside their loop and take the whole run as one block.
_NOISE_BLOCK = 1 << 17
#: Fewest steps per block (for very large batches the block grows past _NOISE_BLOCK).
_MIN_BLOCK_STEPS = 4


@dataclass
class Rollout:
    """The result of :func:`simulate` for B vehicles over T steps.

    Attributes:
        times: ``(T+1,)`` (or ``(2,)`` when not recorded), time units from the run's
            start.
        poses: ``(T+1, B, 3)`` poses ``(x, y, theta)``; ``(2, B, 3)`` (start, end) when
            ``record=False``.
        readings: ``(T, B, 2)`` noisy readings (left, right); ``(0, B, 2)`` if not recorded.
        wheel_speeds: ``(T, B, 2)`` commanded wheel speeds; ``(0, B, 2)`` if not recorded.
        alive: ``(T+1, B)`` not yet lost; ``(2, B)`` if not recorded.
        state: the :class:`~bvphys.sim.state.SimState` at the end: hand it to the next
            :func:`simulate` as ``state`` to continue the run.
    """

    times: FloatArray
    poses: FloatArray
    readings: FloatArray
    wheel_speeds: FloatArray
    alive: BoolArray
    state: SimState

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
    sig = np.broadcast_to(np.asarray(noise.sigma if sigma is None else sigma, float), (b,))
    if np.any(~np.isfinite(sig)) or np.any(sig < 0) or np.any(sig > MAX_SIGMA):
        bad = sig[~(np.isfinite(sig) & (sig >= 0) & (sig <= MAX_SIGMA))][0]
        raise BvphysError(
            f"sigma (noise intensity) must be a finite number in [0, {MAX_SIGMA:g}], got {bad}"
        )
    return np.ascontiguousarray(sig)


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


def _continued(state: SimState, controller: AnyController, h: float) -> SimState:
    """A caller's state, checked against the controller, copied (never written to)."""
    state.check()
    wants = controller.keeps_memory(state.batch_size, h)
    if wants and state.memory is None:
        raise BvphysError(
            "this controller keeps a memory but the state has none: continue "
            "from a state that simulate returned for it"
        )
    if not wants and state.memory is not None:
        raise BvphysError("the state holds a memory, but this controller keeps none")
    return state.copy()


def simulate(
    world: World,
    controller: AnyController,
    poses0: FloatArray | None,
    t_f: float,
    h: float,
    rng: RNGLike,
    *,
    backend: str = "kinematic",
    sigma: FloatArray | float | None = None,
    terminate: bool = False,
    record: bool = True,
    engine: str = "auto",
    threads: int = 1,
    noise_index: NDArray[np.intp] | None = None,
    reward_moving_only: bool = True,
    state: SimState | None = None,
) -> Rollout:
    """Simulate B vehicles from ``poses0 (B, 3)`` (or ``state``) for ``t_f`` time units.

    Args:
        world: stimulus, vehicle geometry, noise form (and obstacles, physics constants).
        controller: the connection function F (its parameters; its memory is state).
        poses0: start poses ``(B, 3)``; None to continue ``state``.
        t_f: duration (time units); ``T = round(t_f / h)`` steps.
        h: step (time units).
        rng: the only source of randomness: the run's noise key (two 32-bit draws; the
            step noise is counter-based under it, module docstring) and a settled
            filter's start (a child stream of it); a Generator, or anything
            ``np.random.default_rng`` takes (an int seed, a SeedSequence, None).
        backend: a name of :func:`bvphys.sim.backends.backend_names`: ``kinematic`` |
            ``sde`` | ``physics``. ``kinematic`` and ``sde`` refuse a world with obstacles.
        sigma: noise intensity, scalar or per vehicle ``(B,)``; default ``world.noise.sigma``.
        terminate: stop lost vehicles (training episodes) instead of letting them drive on.
        record: keep the whole path; if false keep only start and end (saves memory).
        engine: ``numpy`` (the reference), ``kernels`` (the compiled kernels of
            :mod:`bvphys.kernels`, same numbers to rounding) or ``auto`` (the kernels
            where the backend and controller allow them).
        threads: threads for the compiled kernels (vehicles are independent and their
            draws are counter-based, so the result does not depend on it).
        noise_index: ``(B,)`` column of the noise each vehicle uses: vehicles with the same
            index share their draws (common random numbers, e.g. SPSA's plus and minus
            runs); a sub-batch given the columns it has in a larger batch draws what it
            draws there.
        reward_moving_only: count the reward only while ``v > 0`` (the paper); if false,
            at every alive step.
        state: a :attr:`Rollout.state` to continue from (its poses, flags, reward,
            contacts and the controller's memory: a vehicle stopped with ``terminate``
            stays stopped, a filter keeps its value); it is copied, never changed. Without
            it the backend's ``init`` starts the run (a filtered controller's filter as
            its ``start`` says, :mod:`bvphys.model.filters`).
    """
    if not (np.isfinite(h) and h > 0):
        raise BvphysError(f"the time step h must be > 0, got {h}")
    if not (np.isfinite(t_f) and t_f > 0):
        raise BvphysError(f"the duration must be > 0, got {t_f}")
    if h > t_f:
        raise BvphysError(f"the time step h = {h:g} is longer than the run ({t_f:g})")
    rng = as_generator(rng)
    poses = None if poses0 is None else check_poses(poses0)
    if poses is None and state is None:
        raise BvphysError("simulate needs start poses (B, 3) or a state to continue")
    if poses is not None and state is not None:
        raise BvphysError("give simulate start poses or a state to continue, not both")
    b = poses.shape[0] if poses is not None else state.batch_size  # type: ignore[union-attr]
    n = steps_for(t_f, h)
    spec = RunSpec(
        world,
        controller,
        _sigma_array(sigma, world.noise, b),
        h,
        terminate,
        reward_moving_only,
        t_f,
        _noise_index(noise_index, b),
        engine,
        threads,
    )
    engine_ = make_backend(backend, spec)
    if state is None:
        assert poses is not None
        st = engine_.init(poses, rng)
    else:
        st = _continued(state, controller, h)
    if st.noise_key is None:  # a caller's bare SimState.start: key it from rng
        st = replace(st, noise_key=run_key(rng))
    compiled = engine_.compiled(st)
    start, alive0 = st.poses.copy(), st.alive.copy()  # the steps reuse st's arrays
    t0 = st.steps * h
    if record:
        path = np.empty((n + 1, b, 3))
        path[0] = start
        read_path = np.empty((n, b, 2))
        wheel_path = np.empty((n, b, 2))
        alive_path = np.empty((n + 1, b), dtype=bool)
        alive_path[0] = alive0
    # the numpy engine holds a block's noise: at least a few steps per block, each
    # loads and stores the whole state; the kernels draw in their loop, one block
    block = n if compiled else min(n, max(_MIN_BLOCK_STEPS, _NOISE_BLOCK // (2 * b)))
    for k0 in range(0, n, block):
        nb = min(block, n - k0)
        rec = None
        if record:
            rec = kernels.Record(
                path[k0 + 1 : k0 + 1 + nb],
                read_path[k0 : k0 + nb],
                wheel_path[k0 : k0 + nb],
                alive_path[k0 + 1 : k0 + 1 + nb],
            )
        st = engine_.step(st, nb, rec)
    if record:
        return Rollout(
            t0 + np.arange(n + 1, dtype=np.float64) * h, path, read_path, wheel_path, alive_path, st
        )
    return Rollout(
        np.array([t0, t0 + n * h]),
        np.stack([start, st.poses]),
        np.empty((0, b, 2)),
        np.empty((0, b, 2)),
        np.stack([alive0, st.alive]),
        st,
    )

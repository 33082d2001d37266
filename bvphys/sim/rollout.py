"""One ``simulate`` for every backend, returning a :class:`Rollout`.

``simulate(world, controller, poses0 (B, 3), t_f, h, rng, backend=...)`` integrates B
vehicles for ``T = round(t_f / h)`` steps. The noise of one step is one array of
standard normals ``(B, 2)`` (left, right) drawn from ``rng``; every backend turns it
into sensor noise (kinematic, physics) or Wiener increments ``sqrt(h) eps`` (sde), so
the same seed gives the same draws on any backend and trajectories can be compared
one by one.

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

from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bvphys import kernels
from bvphys.errors import BvphysError
from bvphys.model.controllers import Controller
from bvphys.model.filters import FilterBank
from bvphys.model.params import NoiseParams, steps_for
from bvphys.model.sensors import true_readings
from bvphys.model.world import World
from bvphys.sim.backends import COMPILED, make_stepper, no_contacts
from bvphys.sim.episodes import heading_ok, step_reward

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: ``engine`` choices: the numpy reference, the compiled kernels, or kernels where they apply.
ENGINES = ("auto", "numpy", "kernels")

#: Largest block of standard normals drawn at once (values); the stream is the same
#: whatever the block (numpy's Generator fills arrays value by value). 2^17 values (1 MiB)
#: stay in the L2 cache between the draw and the kernel that reads them.
_NOISE_BLOCK = 1 << 17
#: Fewest steps per block (for very large batches the block grows past _NOISE_BLOCK).
_MIN_BLOCK_STEPS = 4


def noise_blocks(
    rng: np.random.Generator, n: int, block: int, n_noise: int, ahead: bool
) -> Iterator[tuple[int, FloatArray]]:
    """``(k0, eps (nb, n_noise, 2))`` for the steps ``k0 .. k0+nb-1``, blocks of ``block``.

    With ``ahead`` a second thread draws the next block while the caller works on this
    one (numpy releases the GIL while it fills an array, and so do the compiled
    kernels). The draws are the same calls on the same Generator in the same order, so
    the numbers do not change."""
    starts = list(range(0, n, block))

    def draw(k0: int) -> FloatArray:
        return rng.standard_normal((min(block, n - k0), n_noise, 2))

    if not ahead or len(starts) < 2:
        for k0 in starts:
            yield k0, draw(k0)
        return
    with ThreadPoolExecutor(max_workers=1) as pool:
        nxt = pool.submit(draw, starts[0])
        for i, k0 in enumerate(starts):
            eps = nxt.result()
            if i + 1 < len(starts):
                nxt = pool.submit(draw, starts[i + 1])
            yield k0, eps


@dataclass
class Rollout:
    """The result of :func:`simulate` for B vehicles over T steps.

    Attributes:
        times: ``(T+1,)`` (or ``(2,)`` when not recorded), time units.
        poses: ``(T+1, B, 3)`` poses ``(x, y, theta)``; ``(2, B, 3)`` (start, end) when
            ``record=False``.
        readings: ``(T, B, 2)`` noisy readings (left, right); ``(0, B, 2)`` if not recorded.
        wheel_speeds: ``(T, B, 2)`` commanded wheel speeds; ``(0, B, 2)`` if not recorded.
        alive: ``(T+1, B)`` not yet lost; ``(2, B)`` if not recorded.
        lost: ``(B,)`` ever lost the source.
        returns: ``(B,)`` total reward of eq. (11) (alive, forward steps only).
        contacts: ``(B,)`` control steps spent touching an obstacle (physics backend).
        filtered: ``(B, 2)`` the sensor filter's state at the end (filtered controllers
            only, else None): hand it to the next :func:`simulate` as ``filtered0`` to
            continue a run in segments.
    """

    times: FloatArray
    poses: FloatArray
    readings: FloatArray
    wheel_speeds: FloatArray
    alive: BoolArray
    lost: BoolArray
    returns: FloatArray
    contacts: NDArray[np.int64]
    filtered: FloatArray | None = None

    @property
    def final_poses(self) -> FloatArray:
        """``(B, 3)``."""
        return self.poses[-1]

    @property
    def batch_size(self) -> int:
        return int(self.poses.shape[1])


def _sigma_array(sigma: FloatArray | float | None, noise: NoiseParams, b: int) -> FloatArray:
    sig = np.broadcast_to(np.asarray(noise.sigma if sigma is None else sigma, float), (b,))
    if np.any(~np.isfinite(sig)) or np.any(sig < 0):
        raise BvphysError("sigma must be >= 0 (noise intensity); got a negative value")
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


def _start_filter(
    sensor: FilterBank,
    world: World,
    poses: FloatArray,
    sigma: FloatArray,
    rng: np.random.Generator,
    n_noise: int,
    noise_index: NDArray[np.intp] | None,
    filtered0: FloatArray | None,
) -> None:
    """Set the filter state: ``filtered0``, or settled (one draw ``(n_noise, 2)``), or
    left for the first reading (raw start)."""
    b = poses.shape[0]
    if filtered0 is not None:
        f0 = np.array(filtered0, dtype=np.float64)
        if f0.shape != (b, 2) or not np.all(np.isfinite(f0)):
            raise BvphysError(f"filtered0 must be ({b}, 2) finite readings, got {f0.shape}")
        sensor.value = f0
    elif sensor.start == "settled":
        eps = rng.standard_normal((n_noise, 2))
        if noise_index is not None:
            eps = eps[noise_index]
        s_true = true_readings(world.stimulus, poses, world.vehicle.delta)
        sensor.settle(s_true, sigma, world.noise, eps)


def _use_kernels(
    engine: str, backend: str, controller: Controller, world: World, sensor: FilterBank | None
) -> bool:
    if engine not in ENGINES:
        raise BvphysError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if engine == "numpy" or backend not in COMPILED:
        return False
    if sensor is None:
        ok = kernels.supported(controller, world, filtered=False)
    else:  # the SIMD kernels keep a filter started settled or handed over (not raw)
        ok = kernels.supported(controller, world) and sensor.value is not None
    ok = ok and world.vehicle.clip_wheels
    if engine == "kernels" and not ok:
        raise BvphysError(f"the compiled kernels do not support {type(controller).__name__}")
    return ok


def simulate(
    world: World,
    controller: Controller,
    poses0: FloatArray,
    t_f: float,
    h: float,
    rng: np.random.Generator,
    *,
    backend: str = "kinematic",
    sigma: FloatArray | float | None = None,
    terminate: bool = False,
    record: bool = True,
    engine: str = "auto",
    threads: int = 1,
    noise_index: NDArray[np.intp] | None = None,
    reward_moving_only: bool = True,
    filtered0: FloatArray | None = None,
) -> Rollout:
    """Simulate B vehicles from ``poses0 (B, 3)`` for ``t_f`` time units with step ``h``.

    Args:
        world: stimulus, vehicle geometry, noise form (and obstacles, physics constants).
        controller: the connection function F.
        poses0: start poses ``(B, 3)``.
        t_f: duration (time units); ``T = round(t_f / h)`` steps.
        h: step (time units).
        rng: the only source of randomness: ``(B, 2)`` standard normals per step.
        backend: a name of :func:`bvphys.sim.backends.backend_names`: ``kinematic`` |
            ``sde`` | ``physics``.
        sigma: noise intensity, scalar or per vehicle ``(B,)``; default ``world.noise.sigma``.
        terminate: stop lost vehicles (training episodes) instead of letting them drive on.
        record: keep the whole path; if false keep only start and end (saves memory).
        engine: ``numpy`` (the reference), ``kernels`` (the compiled kernels of
            :mod:`bvphys.kernels`, same numbers to rounding) or ``auto`` (the kernels
            where the backend and controller allow them).
        threads: threads for the compiled kernels; with 2 or more, one more thread
            draws the next block of noise while the kernel steps the vehicles (the SIMD
            kernel then runs on ``threads - 1``; vehicles are independent and the draws
            keep their order, so the result does not depend on it).
        noise_index: ``(B,)`` column of the noise each vehicle uses: vehicles with the same
            index share their draws (common random numbers, e.g. SPSA's plus and minus
            runs). Each step then draws ``(max(noise_index) + 1, 2)`` normals.
        reward_moving_only: count the reward only while ``v > 0`` (the paper); if false,
            at every alive step.
        filtered0: ``(B, 2)`` the sensor filter's state to start from (a run continued
            from :attr:`Rollout.filtered`); default: a filtered controller starts its
            filter as its ``start`` says, ``settled`` drawing ``(B, 2)`` normals (or
            ``(max(noise_index) + 1, 2)``) before the first step
            (:mod:`bvphys.model.filters`). With ``terminate`` a stopped vehicle's filter
            stops with it. Filtered controllers run in the SIMD kernels (one source, a
            settled or handed-over filter) or on the numpy engine.
    """
    if not (np.isfinite(h) and h > 0):
        raise BvphysError(f"the time step h must be > 0, got {h}")
    if not (np.isfinite(t_f) and t_f > 0):
        raise BvphysError(f"the duration must be > 0, got {t_f}")
    poses = check_poses(poses0)
    b = poses.shape[0]
    n = steps_for(t_f, h)
    sig = _sigma_array(sigma, world.noise, b)
    n_noise = b
    if noise_index is not None:
        noise_index = np.asarray(noise_index, dtype=np.intp)
        if noise_index.shape != (b,) or noise_index.min() < 0:
            raise BvphysError(f"noise_index must be (B,) = ({b},) non-negative integers")
        n_noise = int(noise_index.max()) + 1
    sensor = FilterBank.of(controller, b, h)
    if sensor is not None and np.all(sensor.gains == 1.0):
        sensor = None  # tau <= h everywhere: no filter (nothing drawn, nothing kept)
    if sensor is not None:
        _start_filter(sensor, world, poses, sig, rng, n_noise, noise_index, filtered0)
    compiled = _use_kernels(engine, backend, controller, world, sensor)
    if compiled:
        plan = kernels.plan(
            backend,
            world,
            controller,
            sig,
            h,
            terminate,
            threads,
            reward_moving_only,
            None if sensor is None else sensor.gains,
        )
        contacts = no_contacts(b)
    else:
        step, contacts = make_stepper(
            backend, world, controller, sig, h, poses, horizon=t_f, sensor=sensor
        )
    alive = np.ones(b, dtype=bool)
    lost = np.zeros(b, dtype=bool)
    returns = np.zeros(b)
    if record:
        path = np.empty((n + 1, b, 3))
        path[0] = poses
        read_path = np.empty((n, b, 2))
        wheel_path = np.empty((n, b, 2))
        alive_path = np.empty((n + 1, b), dtype=bool)
        alive_path[0] = alive
    start = poses.copy()
    # at least a few steps per block: each kernel call loads and stores the whole state
    block = min(n, max(_MIN_BLOCK_STEPS, _NOISE_BLOCK // (2 * b)))
    for k0, eps_block in noise_blocks(rng, n, block, n_noise, compiled and threads > 1):
        nb = eps_block.shape[0]
        if compiled:
            rec = None
            if record:
                rec = kernels.Record(
                    path[k0 + 1 : k0 + 1 + nb],
                    read_path[k0 : k0 + nb],
                    wheel_path[k0 : k0 + nb],
                    alive_path[k0 + 1 : k0 + 1 + nb],
                )
            state = kernels.BlockState(poses, alive, lost, returns)
            kernels.run_block(
                plan, state, eps_block, rec, noise_index, None if sensor is None else sensor.value
            )
            continue
        if noise_index is not None:
            eps_block = eps_block[:, noise_index]
        for j in range(nb):
            before = None if sensor is None else sensor.value
            new, readings, wheels = step(poses, eps_block[j])
            returns += np.where(alive, step_reward(readings, wheels, h, reward_moving_only), 0.0)
            if terminate:
                new = np.where(alive[:, None], new, poses)
                now = None if sensor is None else sensor.value
                if sensor is not None and now is not None and before is not None:
                    sensor.value = np.where(alive[:, None], now, before)  # stops with it
            ok = heading_ok(world.stimulus, new)
            lost |= ~ok
            alive = alive & ok
            poses = new
            if record:
                k = k0 + j
                path[k + 1] = poses
                read_path[k] = readings
                wheel_path[k] = wheels
                alive_path[k + 1] = alive
    if record:
        return Rollout(
            np.arange(n + 1, dtype=np.float64) * h,
            path,
            read_path,
            wheel_path,
            alive_path,
            lost,
            returns,
            contacts(),
            None if sensor is None else sensor.value,
        )
    return Rollout(
        np.array([0.0, n * h]),
        np.stack([start, poses]),
        np.empty((0, b, 2)),
        np.empty((0, b, 2)),
        np.stack([np.ones(b, dtype=bool), alive]),
        lost,
        returns,
        contacts(),
        None if sensor is None else sensor.value,
    )

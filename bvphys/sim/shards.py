"""One batch split into shards over worker processes or a Dask cluster: the same numbers.

``simulate_sharded(world, controller, poses0, duration, h, rng, executor=..., shards=K)``
runs `bvphys.sim.simulate` on K contiguous shards of the batch, each on the executor
(anything with ``submit(fn, *args) -> future`` whose ``result()`` gives the value: a
``concurrent.futures`` pool, a ``dask.distributed`` client or its executor), and joins
the shards' rollouts along the batch axis.

**Why the numbers are those of one process.** The step noise is counter-based: vehicle b
draws its column ``noise_index[b]`` under the run's key, and every shard is handed its
vehicles' columns of the whole batch and the same Generator state (it draws the same
key; a settled filter's start the same child stream). Vehicles of a batch never depend
on each other outside a swarm; a swarm's worlds are never cut (a shard holds whole
worlds, each its own pymunk space); the physics lanes are laid out by noise column for
the whole batch's farthest start (`bvphys.sim.contact.Lanes`); shards start on the
compiled kernels' chunk boundaries (`ALIGN`). So each vehicle's trajectory is bit for
bit what one process computes (tested on every backend). A batch smaller than two
chunks is one shard.

The joined rollout's state continues like any other, except a physics run's: its bodies
stayed in the workers, so it carries none (continuing it is refused with one line).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model import tree
from bvphys.model.protocol import Controller
from bvphys.model.seeding import RNGLike, as_generator
from bvphys.model.world import World
from bvphys.sim.rollout import Rollout, check_poses, simulate
from bvphys.sim.state import SimState

FloatArray = NDArray[np.float64]

#: Shards start at multiples of this many vehicles: the compiled block kernels step
#: vehicles in chunks of 128 (SIMD lanes of 16), and a vehicle's arithmetic may depend
#: on its slot in a chunk; shards aligned to chunks put every vehicle in the slot it
#: has in the whole batch.
ALIGN = 128


def shard_bounds(b: int, shards: int, unit: int = 1) -> list[tuple[int, int]]:
    """``[(lo, hi), ...]``: at most ``shards`` contiguous, nearly equal slices of ``b``
    vehicles, each starting at a multiple of ``unit`` (the last takes the rest), none
    empty."""
    blocks = math.ceil(b / unit)
    k = max(1, min(shards, blocks))
    cuts = [min(b, round(i * blocks / k) * unit) for i in range(k + 1)]
    return [(lo, hi) for lo, hi in zip(cuts[:-1], cuts[1:]) if hi > lo]


def _shard(
    world: World,
    controller: Controller,
    poses0: FloatArray,
    duration: float,
    h: float,
    rng: np.random.Generator,
    kw: dict[str, Any],
) -> Rollout:
    """One shard's run in a worker; a physics state's bodies stay behind."""
    roll = simulate(world, controller, poses0, duration, h, rng, **kw)
    return replace(roll, state=replace(roll.state, space=None))


def simulate_sharded(
    world: World,
    controller: Controller,
    poses0: FloatArray,
    duration: float,
    h: float,
    rng: RNGLike = None,
    *,
    executor: Any,
    shards: int = 2,
    **kw: Any,
) -> Rollout:
    """`bvphys.sim.simulate` of ``poses0 (B, 3)`` in ``shards`` pieces on ``executor``
    (module docstring); ``kw`` are simulate's keywords (``backend``, ``sigma``,
    ``noise_index``, ``save``, ...). Returns the joined `Rollout`, equal to one
    process's run of the whole batch."""
    if not isinstance(shards, int) or shards < 1:
        raise BvphysError(f"shards must be an integer >= 1, got {shards!r}")
    for key in ("state", "lane_extent", "threads"):
        if key in kw:
            raise BvphysError(f"simulate_sharded sets {key} itself; leave it out")
    save = kw.get("save")
    if save is not None and save.fn is not None:
        raise BvphysError("SaveAt.fn keeps controller values per run: not with shards")
    poses = check_poses(poses0)
    b = poses.shape[0]
    size = world.swarm.size if world.swarm is not None else 1
    # the physics loop runs no block kernel: whole worlds are enough
    unit = size if kw.get("backend") == "physics" else math.lcm(size, ALIGN)
    gen = as_generator(rng)
    cols = kw.pop("noise_index", None)
    cols = np.arange(b) if cols is None else np.asarray(cols, dtype=np.intp)
    if cols.shape != (b,):
        raise BvphysError(f"noise_index must have shape ({b},), got {cols.shape}")
    sigma = kw.pop("sigma", None)
    extent = float(np.abs(poses[:, :2]).max())
    futures = []
    for lo, hi in shard_bounds(b, shards, unit):
        part = dict(kw, noise_index=cols[lo:hi], lane_extent=extent)
        if sigma is not None:
            part["sigma"] = sigma[lo:hi] if np.ndim(sigma) else sigma
        futures.append(
            executor.submit(_shard, world, controller, poses[lo:hi], duration, h, gen, part)
        )
    return join([f.result() for f in futures])


def join(rolls: list[Rollout]) -> Rollout:
    """The rollouts of consecutive shards of one batch as one (along the batch axis)."""
    first = rolls[0]
    if len(rolls) == 1:
        return first

    def cat(name: str, axis: int) -> Any:
        return np.concatenate([getattr(r, name) for r in rolls], axis=axis)

    def cat_state(name: str) -> Any:
        return np.concatenate([getattr(r.state, name) for r in rolls])

    cs = [r.state.ctrl_state for r in rolls]
    state = SimState(
        cat_state("poses"),
        cat_state("alive"),
        cat_state("lost"),
        cat_state("returns"),
        cat_state("contacts"),
        None if cs[0] is None else tree.tree_map(lambda *a: np.concatenate(a), *cs),
        first.state.steps,
        first.state.noise_key,
        None,
    )
    return replace(
        first,
        poses=cat("poses", 1),
        readings=cat("readings", 1),
        wheel_speeds=cat("wheel_speeds", 1),
        alive=cat("alive", 1),
        state=state,
        values=(),
    )

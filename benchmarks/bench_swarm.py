"""Physics speed: lanes, shared worlds and shards (issue 37).

``python benchmarks/bench_swarm.py``: vehicle control-steps per second of the whole
physics step (sensing, noise, the controller, the sub-steps, the bookkeeping), the naive
line, sigma 0.1, h = 0.05, 10 sub-steps:

- B = 1000 vehicles without obstacles (the compiled free bodies, and before them the
  bodies in pymunk, in the same run) and in lanes (the wall scenario's obstacles);
- one shared world of 100 colliding vehicles (and of 100 that also see each other's
  light), per vehicle: the issue's "within 2x of the lanes" asks the ratio printed;
- the lanes' batch in one process against 2 shards on 2 worker processes
  (`bvphys.sim.shards`; the same numbers, checked here too), the speed-up printed.

Prints figures, asserts nothing; the machine's cores are printed beside them.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import time

import numpy as np

import bvphys
from bvphys.io.scenario import load_scenario
from bvphys.model.controllers import LinearController
from bvphys.model.params import PhysicsParams, VehicleParams
from bvphys.model.swarm import Swarm, VehicleLight, crowd_start
from bvphys.model.world import World
from bvphys.sim.shards import simulate_sharded

H = 0.05
BODY = VehicleParams(v_max=4.0)


def _rate(world: World, p0: np.ndarray, duration: float, reps: int = 2) -> float:
    """Best of ``reps`` runs: vehicle control-steps per second."""
    best = 0.0
    for _ in range(reps):
        t = time.perf_counter()
        bvphys.simulate(world, LinearController(), p0, duration, H, rng=1, backend="physics",
                        sigma=0.1, record=False)  # fmt: skip
        best = max(best, p0.shape[0] * round(duration / H) / (time.perf_counter() - t))
    return best


def _in_pymunk(world: World, p0: np.ndarray, duration: float) -> float:
    """The same run with the bodies in a pymunk space (what the backend did before the
    compiled free bodies: the wheel forces compiled, four pymunk calls per sub-step)."""
    from bvphys.sim import bodies, physics

    def space(self: bodies.PhysicsBody, poses0: np.ndarray) -> physics.Space:
        sp = self.spec
        return physics.Space(sp.world, 0.0, sp.h, poses0, sp.horizon, True)

    saved = bodies.PhysicsBody.space
    bodies.PhysicsBody.space = space  # type: ignore[method-assign]
    try:
        return _rate(world, p0, duration)
    finally:
        bodies.PhysicsBody.space = saved  # type: ignore[method-assign]


def main(b: int = 1000, duration: float = 8.0) -> None:
    print(f"physics, h = {H}, 10 sub-steps, {os.cpu_count()} cores; control-steps/s")
    rng = np.random.default_rng(0)
    open_p0 = np.column_stack([rng.uniform(-3, 3, (b, 2)), rng.uniform(-3, 3, b)])
    wall = load_scenario("obstacles/wall")
    lanes_p0 = np.tile(wall.experiment.start, (b, 1))
    bvphys.simulate(World(), LinearController(), open_p0[:2], H, H, rng=0, backend="physics")
    r_open = _rate(World(vehicle=BODY), open_p0, duration)
    r_before = _in_pymunk(World(vehicle=BODY), open_p0, duration)
    walled = World(vehicle=BODY, obstacles=wall.world.obstacles)
    r_lanes = _rate(walled, lanes_p0, duration)
    print(f"  B = {b}, no obstacles        {r_open / 1e6:6.3f} M (compiled free bodies)")
    print(f"  ... the bodies in pymunk    {r_before / 1e6:6.3f} M (before; "
          f"{r_open / r_before:.2f}x)")  # fmt: skip
    print(f"  B = {b}, lanes (wall)        {r_lanes / 1e6:6.3f} M")
    n = 100
    crowd = np.concatenate([crowd_start(n, (-2.8, 1.2, 0.0))] * max(1, b // n))
    ten = PhysicsParams(substeps=10)
    for label, sw in (("dark", Swarm(n)), ("lit", Swarm(n, light=VehicleLight()))):
        w = World(vehicle=BODY, physics=ten, swarm=sw)
        r = _rate(w, crowd, duration)
        print(f"  {len(crowd) // n} worlds of {n}, {label:4s}       {r / 1e6:6.3f} M "
              f"per vehicle ({r_lanes / r:.2f}x slower than the lanes)")  # fmt: skip
    workers = min(2, os.cpu_count() or 1)
    with cf.ProcessPoolExecutor(workers) as ex:
        for label, w, p0, r1 in (
            ("no obstacles", World(vehicle=BODY), open_p0, r_open),
            ("lanes (wall)", walled, lanes_p0, r_lanes),
        ):
            r_many, same = _sharded(ex, workers, w, p0, duration)
            print(f"  {label} in {workers} shards {r_many / 1e6:6.3f} M "
                  f"({r_many / r1:.2f}x one process; same numbers: {same})")  # fmt: skip


def _sharded(ex, workers: int, world: World, p0: np.ndarray, duration: float):
    """Best of two sharded runs (the workers warmed first), and whether the final
    poses equal one process's."""
    kw = {"backend": "physics", "sigma": 0.1, "record": False}
    ctrl = LinearController()
    simulate_sharded(world, ctrl, p0[:256], H, H, rng=0, executor=ex, shards=workers, **kw)
    best, many = 0.0, None
    for _ in range(2):
        t = time.perf_counter()
        many = simulate_sharded(world, ctrl, p0, duration, H, rng=1, executor=ex,
                                shards=workers, **kw)  # fmt: skip
        best = max(best, p0.shape[0] * round(duration / H) / (time.perf_counter() - t))
    one = bvphys.simulate(world, ctrl, p0, duration, H, rng=1, **kw)
    assert many is not None
    return best, bool(np.array_equal(one.final_poses, many.final_poses))


if __name__ == "__main__":
    main()

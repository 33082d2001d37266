"""A batch split into shards over processes (or a Dask cluster) is the batch run in one.

Bit for bit, on every backend and engine, with a filter, the seeker, obstacles (lanes)
and swarm worlds: the equality is exact, so any change of a vehicle's draws, lane or
arithmetic is caught. The planted twin (shards keyed by their own columns, as a naive
split would give them) differs and is caught.
"""

from __future__ import annotations

import concurrent.futures as cf

import numpy as np
import pytest

import bvphys
from bvphys.errors import BvphysError
from bvphys.io.scenario import load_scenario
from bvphys.model.controllers import LinearController
from bvphys.model.filters import SensorFilter
from bvphys.model.params import VehicleParams
from bvphys.model.seeker import BayesSeeker
from bvphys.model.swarm import Swarm, VehicleLight, crowd_start
from bvphys.model.world import World
from bvphys.sim.saveat import SaveAt
from bvphys.sim.shards import join, shard_bounds, simulate_sharded

START = (-2.8, 1.2, 0.0)
BODY = VehicleParams(v_max=4.0)


@pytest.fixture(scope="module")
def pool():
    with cf.ProcessPoolExecutor(2) as ex:
        yield ex


def _same(a, b) -> None:
    assert np.array_equal(a.poses, b.poses)
    assert np.array_equal(a.readings, b.readings)
    assert np.array_equal(a.state.returns, b.state.returns)
    assert np.array_equal(a.state.alive, b.state.alive)
    assert np.array_equal(a.contacts, b.contacts)


CASES = [
    ("kinematic", World(), LinearController(), "auto", 300),
    ("kinematic", World(), LinearController(filter=SensorFilter(0.5)), "numpy", 300),
    ("sde", World(), LinearController(), "auto", 300),
    ("physics", World(), LinearController(), "auto", 301),
    ("physics", World(vehicle=BODY), BayesSeeker.for_world(World(vehicle=BODY), grid=21), "auto",
     130),
]  # fmt: skip


@pytest.mark.parametrize("backend, world, ctrl, engine, b", CASES)
def test_shards_equal_one_process(pool, backend, world, ctrl, engine, b) -> None:
    p0 = np.tile(START, (b, 1))
    one = bvphys.simulate(world, ctrl, p0, 3.0, 0.05, rng=3, backend=backend, engine=engine,
                          sigma=0.1)  # fmt: skip
    many = simulate_sharded(world, ctrl, p0, 3.0, 0.05, rng=3, executor=pool, shards=3,
                            backend=backend, engine=engine, sigma=0.1)  # fmt: skip
    _same(one, many)


def test_shards_of_walled_and_swarm_worlds_equal_one_process(pool) -> None:
    wall = load_scenario("obstacles/wall")
    p0 = np.tile(wall.experiment.start, (200, 1))
    kw = {"backend": "physics", "sigma": 0.1}
    one = bvphys.simulate(wall.world, LinearController(), p0, 3.0, 0.05, rng=4, **kw)
    many = simulate_sharded(wall.world, LinearController(), p0, 3.0, 0.05, rng=4,
                            executor=pool, shards=4, **kw)  # fmt: skip
    _same(one, many)
    assert one.contacts.max() > 0  # the lanes' walls were hit
    swarm = World(vehicle=BODY, swarm=Swarm(5, light=VehicleLight()))
    p1 = np.concatenate([crowd_start(5, START)] * 12)
    one = bvphys.simulate(swarm, LinearController(), p1, 3.0, 0.05, rng=4, **kw)
    many = simulate_sharded(swarm, LinearController(), p1, 3.0, 0.05, rng=4, executor=pool,
                            shards=5, **kw)  # fmt: skip
    _same(one, many)


def test_a_naive_split_is_caught() -> None:
    """The twin: each shard drawing columns 0.. of its own (no noise_index handed on)."""
    p0 = np.tile(START, (256, 1))
    one = bvphys.simulate(World(), LinearController(), p0, 2.0, 0.05, rng=3, sigma=0.1)
    parts = [
        bvphys.simulate(World(), LinearController(), p0[lo:hi], 2.0, 0.05, rng=3, sigma=0.1)
        for lo, hi in shard_bounds(256, 2, 128)
    ]
    assert not np.array_equal(join(parts).poses, one.poses)


def test_dask_cluster_gives_the_same_numbers() -> None:
    distributed = pytest.importorskip("distributed")
    p0 = np.tile(START, (260, 1))
    one = bvphys.simulate(World(), LinearController(), p0, 2.0, 0.05, rng=5, sigma=0.1)
    with distributed.Client(processes=False, n_workers=2, threads_per_worker=1,
                            dashboard_address=None) as client:  # fmt: skip
        many = simulate_sharded(World(), LinearController(), p0, 2.0, 0.05, rng=5,
                                executor=client, shards=3, sigma=0.1)  # fmt: skip
    _same(one, many)


def test_shard_bounds_and_refusals() -> None:
    assert shard_bounds(1000, 2, 128) == [(0, 512), (512, 1000)]
    assert shard_bounds(100, 4, 128) == [(0, 100)]  # smaller than two chunks: one shard
    assert shard_bounds(60, 7, 5) == [(0, 10), (10, 15), (15, 25), (25, 35), (35, 45),
                                      (45, 50), (50, 60)]  # fmt: skip
    with pytest.raises(BvphysError, match="shards"):
        simulate_sharded(World(), LinearController(), np.zeros((2, 3)), 1.0, 0.05,
                         executor=None, shards=0)  # fmt: skip
    with pytest.raises(BvphysError, match="state"):
        simulate_sharded(World(), LinearController(), np.zeros((2, 3)), 1.0, 0.05,
                         executor=None, state=None)  # fmt: skip
    with pytest.raises(BvphysError, match="SaveAt.fn"):
        simulate_sharded(World(), LinearController(), np.zeros((2, 3)), 1.0, 0.05,
                         executor=None, save=SaveAt(ts=(1.0,), fn=lambda s: s))  # fmt: skip

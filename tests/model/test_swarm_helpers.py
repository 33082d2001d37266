"""The swarm's small helpers against hand-computed numbers (`bvphys.model.swarm`):
nearest-neighbour distances, the crowd's ring of starts about any centre, the light's
bounds. Deterministic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.model.stimulus import MAX_FIELD
from bvphys.model.swarm import VehicleLight, crowd_start, nearest


def test_nearest_is_each_vehicles_distance_to_its_nearest_world_mate():
    # two worlds of three; world 0 on a 3-4-5 triangle, world 1 on a line
    xy = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0], [0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    got = nearest(xy, 3)
    np.testing.assert_array_equal(got, [[3.0, 3.0, 4.0], [1.0, 1.0, 2.0]])
    # a leading axis (times) is kept: (T, M N, 2) -> (T, M, N)
    both = nearest(np.stack([xy, 2.0 * xy]), 3)
    assert both.shape == (2, 2, 3)
    np.testing.assert_array_equal(both[1], 2.0 * got)
    # a vehicle alone in its world has no neighbour
    assert np.all(np.isinf(nearest(np.array([[0.0, 0.0], [5.0, 5.0]]), 1)))


def test_the_crowd_ring_turns_the_first_pose_about_the_centre():
    first = (-2.8, 1.2, 0.3)
    got = crowd_start(4, first, centre=(1.0, -2.0))
    # quarter turns of (-3.8, 3.2) about (1, -2): (-3.8, 3.2), (-3.2, -3.8), (3.8, -3.2),
    # (3.2, 3.8); headings 0.3 + k pi / 2, wrapped to (-pi, pi]
    want_xy = np.array([[-2.8, 1.2], [-2.2, -5.8], [4.8, -5.2], [4.2, 1.8]])
    np.testing.assert_allclose(got[:, :2], want_xy, atol=1e-12)
    want_th = [0.3, 0.3 + math.pi / 2, 0.3 + math.pi - 2 * math.pi, 0.3 - math.pi / 2]
    np.testing.assert_allclose(got[:, 2], want_th, atol=1e-12)
    np.testing.assert_array_equal(crowd_start(1, first), [first])
    with pytest.raises(BvphysError, match=r"^a crowd needs at least one vehicle, got 0$"):
        crowd_start(0, first)


def test_the_light_is_bounded_by_the_fields_cap():
    assert VehicleLight(g0=MAX_FIELD, eta=MAX_FIELD).g0 == MAX_FIELD
    message = r"^swarm.light.eta must be at most 1e\+06, got 2000000.0$"
    with pytest.raises(BvphysError, match=message):
        VehicleLight(eta=2 * MAX_FIELD)


def test_a_swarm_checks_its_size_and_its_light():
    from bvphys.model.swarm import MAX_SWARM, Swarm

    assert MAX_SWARM == 1000 and Swarm(size=1000).size == 1000  # O(N^2) light sums
    with pytest.raises(BvphysError, match=r"^swarm.size must be an integer in 1..1000, got 0$"):
        Swarm(size=0)
    with pytest.raises(BvphysError, match=r"^swarm.size must be an integer in 1..1000, got 1001$"):
        Swarm(size=1001)
    with pytest.raises(BvphysError) as err:
        Swarm(size=3, fixed_light=False)
    assert str(err.value) == (
        "a swarm without the fixed light needs swarm.light: otherwise the vehicles sense "
        "nothing at all"
    )


def test_the_light_peak_is_every_other_vehicle_at_one_sensor():
    from bvphys.model.swarm import Swarm

    assert Swarm(size=5, light=VehicleLight(g0=1.5)).light_peak() == 6.0  # (5 - 1) 1.5
    assert Swarm(size=5).light_peak() == 0.0
    assert Swarm(size=1, light=VehicleLight(g0=2.0)).light_peak() == 0.0


def test_nearest_uses_both_coordinates():
    # neither coordinate zero: a sum in place of a difference would show
    xy = np.array([[1.0, 2.0], [4.0, 6.0], [1.0, 3.0]])
    np.testing.assert_allclose(nearest(xy, 3), [[1.0, np.hypot(3.0, 3.0), 1.0]])


@pytest.mark.parametrize("backend", ["kinematic", "physics"])
def test_a_default_swarm_is_one_vehicle_per_world_the_ordinary_run(backend):
    """``Swarm()`` (size 1, dark) is the world without a swarm, bit for bit, on both
    backends (a default size of 2 would pair the vehicles: refused on kinematic, touching
    bodies on physics)."""
    from dataclasses import replace

    from bvphys.model.controllers import LinearController
    from bvphys.model.swarm import Swarm
    from bvphys.model.world import World
    from bvphys.sim.rollout import simulate

    starts = np.tile([-2.8, 0.0, 0.0], (6, 1))
    starts[:, 1] = np.linspace(-1.0, 1.0, 6)
    args = (LinearController(), starts, 2.0, 0.05)
    alone = simulate(World(), *args, np.random.default_rng(3), sigma=0.05, backend=backend)
    swarm = replace(World(), swarm=Swarm())
    one = simulate(swarm, *args, np.random.default_rng(3), sigma=0.05, backend=backend)
    np.testing.assert_array_equal(one.poses, alone.poses)


def test_a_swarm_counts_its_worlds_and_refuses_a_partial_one():
    from bvphys.model.swarm import Swarm

    assert Swarm(size=3).worlds(12) == 4 and Swarm().worlds(5) == 5
    with pytest.raises(
        BvphysError,
        match=r"^a swarm world holds 3 vehicles; a batch of 10 is not a whole number of worlds$",
    ):
        Swarm(size=3).worlds(10)

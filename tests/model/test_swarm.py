"""Swarm worlds as data: the other vehicles' light, the crowd start, the checks.

The light sums are held to a plain double loop over vehicle pairs (an independent
reference written from MODEL.md's formula); exact arithmetic differs only by the order
of the sums, so the allowance is a few ulp of the largest sum (1e-12 absolute on sums
of at most N g_v = 8). A planted twin that lets a vehicle see its own light is caught:
it differs by ``g_v / (1 + eta_v delta^2 / 4) ~ 0.97``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.model.params import VehicleParams
from bvphys.model.stimulus import Stimulus
from bvphys.model.swarm import Swarm, VehicleLight, crowd_start, light_readings
from bvphys.model.world import World, sensed, still_on

TABLE2 = (-2.8, 1.2, 0.0)


def _reference(poses: np.ndarray, n: int, light: VehicleLight, delta: float, own: bool):
    """The light at each sensor, pair by pair (MODEL.md: a vehicle never senses its own)."""
    out = np.zeros((poses.shape[0], 2))
    for i, (x, y, th) in enumerate(poses):
        world = i // n
        sensors = [
            (x - 0.5 * delta * math.sin(th), y + 0.5 * delta * math.cos(th)),
            (x + 0.5 * delta * math.sin(th), y - 0.5 * delta * math.cos(th)),
        ]
        for j in range(world * n, (world + 1) * n):
            if j == i and not own:
                continue
            for k, (sx, sy) in enumerate(sensors):
                r2 = (sx - poses[j, 0]) ** 2 + (sy - poses[j, 1]) ** 2
                out[i, k] += light.g0 / (1.0 + light.eta * r2)
    return out


@pytest.mark.parametrize("n, worlds", [(2, 1), (5, 3), (8, 2)])
def test_light_readings_equal_the_pairwise_sum(n: int, worlds: int) -> None:
    rng = np.random.default_rng(n * 10 + worlds)
    poses = np.column_stack(
        [rng.uniform(-1, 1, (n * worlds, 2)), rng.uniform(-np.pi, np.pi, n * worlds)]
    )
    light = VehicleLight(1.0, 10.0)
    got = light_readings(Swarm(n, light=light), poses, 0.1)
    assert np.max(np.abs(got - _reference(poses, n, light, 0.1, own=False))) < 1e-12
    planted = _reference(poses, n, light, 0.1, own=True)
    assert np.min(np.abs(got - planted)) > 0.9  # the twin that sees its own light


def test_worlds_do_not_see_each_other() -> None:
    """Two worlds with the same poses read the same light: world 1's vehicles add
    nothing to world 0's sensors, wherever they are."""
    rng = np.random.default_rng(3)
    one = np.column_stack([rng.uniform(-1, 1, (4, 2)), rng.uniform(-3, 3, 4)])
    two = np.concatenate([one, one + [0.01, -0.02, 0.0]])
    sw = Swarm(4, light=VehicleLight())
    both = light_readings(sw, two, 0.1)
    assert np.array_equal(both[:4], light_readings(sw, one, 0.1))


def test_sensed_field_adds_the_fixed_light_where_it_shines() -> None:
    poses = crowd_start(6, TABLE2)
    light = VehicleLight()
    lit = World(swarm=Swarm(6, light=light))
    dark = World(swarm=Swarm(6, light=light, fixed_light=False))
    alone = World()
    assert np.allclose(sensed(lit, poses), sensed(dark, poses) + sensed(alone, poses), 0, 1e-15)
    assert np.array_equal(sensed(World(swarm=Swarm(6)), poses), sensed(alone, poses))
    # no fixed light: nothing to lose; with it, the paper's criterion
    away = poses.copy()
    away[:, 2] += np.pi
    assert still_on(dark, away).all()
    assert not still_on(lit, away).any()


def test_crowd_start_is_the_table2_start_rotated() -> None:
    one = crowd_start(1, TABLE2)
    assert np.array_equal(one, [TABLE2])
    ring = crowd_start(100, TABLE2)
    r = np.hypot(ring[:, 0], ring[:, 1])
    assert np.allclose(r, math.hypot(2.8, 1.2), rtol=0, atol=1e-12)
    # each heads 23.2 degrees left of the line to the source, as the Table II start does
    to_source = np.arctan2(-ring[:, 1], -ring[:, 0])
    off = np.angle(np.exp(1j * (ring[:, 2] - to_source)))
    assert np.allclose(off, math.atan2(1.2, 2.8), rtol=0, atol=1e-12)
    gaps = np.hypot(*np.diff(ring[:, :2], axis=0).T)
    assert np.allclose(gaps, gaps[0], rtol=1e-9)
    shifted = crowd_start(3, (1.0, 0.0, 0.5), centre=(1.0, 1.0))
    assert np.allclose(np.hypot(shifted[:, 0] - 1.0, shifted[:, 1] - 1.0), 1.0)


def test_bad_swarms_are_refused() -> None:
    with pytest.raises(BvphysError, match="swarm.size"):
        Swarm(0)
    with pytest.raises(BvphysError, match="needs swarm.light"):
        Swarm(3, fixed_light=False)
    with pytest.raises(BvphysError, match="swarm.light.eta"):
        VehicleLight(eta=-1.0)
    with pytest.raises(BvphysError, match="whole number of worlds"):
        Swarm(3).worlds(7)
    assert not Swarm(1, light=VehicleLight()).interacts
    assert not Swarm(5, collide=False).interacts
    assert Swarm(5, collide=False, light=VehicleLight()).interacts
    # the loop's world flags
    w = World(Stimulus(), VehicleParams(), swarm=Swarm(4))
    assert w.interacts and w.fixed_light

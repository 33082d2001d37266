"""The physics space's bookkeeping against what its docstrings state (`bvphys.sim.
physics.Space`): placing vehicles, copying a space, the lanes' horizon, the servo's
force bounds. Deterministic (no noise)."""

from __future__ import annotations

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.model.obstacles import Circle
from bvphys.model.params import PhysicsParams
from bvphys.model.world import World
from bvphys.sim.physics import Space

H = 0.05
POSES = np.array([[-2.8, 1.2, 0.3], [1.0, -0.5, -2.0], [0.5, 2.0, 1.0]])


def lanes_space() -> Space:
    """Three vehicles among an obstacle, so each sits in its own lane (an offset)."""
    world = World(obstacles=(Circle(centre=(3.0, 3.0), radius=0.2),))
    return Space(world, 2.0, H, POSES, horizon=4.0)


def test_place_moves_vehicles_to_rest_at_their_poses_in_their_lanes():
    sp = lanes_space()
    assert np.any(sp.offsets != 0)  # the lanes are really apart
    sp.drive(np.full((3, 2), 1.5))
    new = np.array([[0.25, -0.75, 2.5], [-1.5, 0.5, -0.5]])
    sp.place(np.array([2, 0]), new)
    st = sp.state()
    np.testing.assert_allclose(st[[2, 0], :3], new, atol=1e-12)
    np.testing.assert_array_equal(st[[2, 0], 3:], 0.0)  # at rest
    assert np.any(st[1, 3:] != 0)  # the other vehicle keeps moving
    np.testing.assert_allclose(sp.poses(), st[:, :3], atol=0)


def test_a_copy_shares_nothing_and_continues_alike():
    sp = lanes_space()
    sp.drive(np.full((3, 2), 1.0))
    twin = sp.copy()
    np.testing.assert_array_equal(twin.state(), sp.state())
    np.testing.assert_array_equal(twin.contact_counts(), sp.contact_counts())
    sp._contacts[0] += 5  # the counts are the copy's own too
    assert twin.contact_counts()[0] == sp.contact_counts()[0] - 5
    twin.drive(np.full((3, 2), 2.0))
    assert not np.array_equal(twin.state(), sp.state())  # the original did not move
    sp.drive(np.full((3, 2), 2.0))
    np.testing.assert_allclose(twin.state(), sp.state(), atol=1e-9)


def test_the_lanes_refuse_a_run_past_their_horizon_with_the_fix():
    sp = lanes_space()
    sp.check_horizon(4.0)
    sp.check_horizon(4.0 * (1 + 5e-10))  # rounding of the time grid is no overrun
    with pytest.raises(BvphysError) as err:
        sp.check_horizon(4.01)
    assert str(err.value) == (
        "this physics run's collision lanes were laid out for 4 time units; continuing to "
        "4.01 could let a vehicle reach another lane's obstacles: run it in one piece of "
        "the full duration"
    )
    Space(World(), 2.0, H, POSES, horizon=4.0).check_horizon(100.0)  # no lanes: no limit


def test_the_servo_and_the_friction_are_bounded_both_ways():
    """A command far above and far below the wheels' speed saturates the drive at
    +-max_drive; a fast sideways slip saturates the friction at +-friction_limit."""
    phys = PhysicsParams(max_drive_force=0.7, friction_limit=0.3)
    sp = Space(World(physics=phys), 2.0, H, POSES[:2])
    st = np.array([[0.0, 0.0, 0.0, 0.0, 50.0, 0.0], [0.0, 0.0, 0.0, 0.0, -50.0, 0.0]])
    f = sp._forces_numpy(st, np.array([[100.0, 100.0], [-100.0, -100.0]]))
    # heading 0: the drive is along x (two wheels), the friction along y against the slip
    np.testing.assert_allclose(f[:, 0], [2 * 0.7, -2 * 0.7])
    np.testing.assert_allclose(f[:, 1], [-2 * 0.3, 2 * 0.3])


def test_place_keeps_the_other_vehicles_course_and_each_lanes_row():
    """Placing some vehicles leaves the others exactly on the course they had (their
    velocities are not restarted at the next step's commands), and a vehicle in a lane
    of the grid's second row (a y offset: 64 lanes a row) lands at its pose too."""
    world = World(obstacles=(Circle(centre=(3.0, 3.0), radius=0.2),))
    poses = np.tile([-2.8, 1.2, 0.3], (70, 1))
    poses[:, 1] += np.linspace(0.0, 1.0, 70)
    a, b = (Space(world, 3.0, H, poses, horizon=4.0) for _ in range(2))
    assert a.offsets[69, 1] != 0  # the second row
    np.testing.assert_allclose(a.state()[:, :3], poses, atol=1e-12)  # each in its lane
    for sp in (a, b):
        sp.drive(np.full((70, 2), 1.0))
    new = np.array([[0.25, -0.75, 2.5]])
    b.place(np.array([69]), new)
    np.testing.assert_allclose(b.state()[69, :3], new[0], atol=1e-12)
    np.testing.assert_allclose(b.current_poses()[69], new[0], atol=1e-12)
    wheels = np.column_stack([np.full(70, 2.5), np.full(70, 0.5)])  # a new command
    a.drive(wheels)
    b.drive(wheels)
    np.testing.assert_array_equal(b.state()[:69], a.state()[:69])


def test_the_state_columns_read_x_y_theta_and_the_velocities_in_order():
    """pymunk's batch record packs its fields in its own order (7.4: the angle first);
    `_state_columns` puts a record in the order x, y, theta, vx, vy, omega: checked on
    one body whose six values are all different."""
    import pymunk
    import pymunk.batch as pb

    from bvphys.sim.physics import _STATE, _state_columns

    space = pymunk.Space()
    body = pymunk.Body(1.0, 1.0)
    body.position, body.angle = (1.5, -2.5), 0.75
    body.velocity, body.angular_velocity = (3.25, -4.5), 5.125
    space.add(body, pymunk.Circle(body, 0.1))
    buf = pb.Buffer()
    pb.get_space_bodies(space, _STATE, buf)
    record = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(1, 6)
    cols = _state_columns()
    got = record[0] if cols is None else record[0, cols]
    np.testing.assert_array_equal(got, [1.5, -2.5, 0.75, 3.25, -4.5, 5.125])


def test_the_general_row_order_runs_as_the_prefix_one():
    """The batch calls visit the space's bodies in its own order; ours come first in a
    new space (the fast path), but the general path (each vehicle's row looked up)
    must give the same run: a vehicle re-added after the obstacles' static body moves
    the rows, and twenty steps, past an obstacle, are the same bit for bit."""
    world = World(obstacles=(Circle(centre=(-2.0, 1.5), radius=0.2),))
    a, b = (Space(world, 2.0, H, POSES, horizon=4.0) for _ in range(2))
    body = b._bodies[0]
    shapes = list(body.shapes)
    b.space.remove(body, *shapes)
    b.space.add(body, *shapes)
    b._index()
    assert not b._prefix and a._prefix
    for k in range(20):
        wheels = np.column_stack([np.full(3, 1.5), np.full(3, 1.5 + 0.1 * k)])
        a.drive(wheels)
        b.drive(wheels)
    np.testing.assert_array_equal(b.state(), a.state())
    np.testing.assert_array_equal(b.contact_counts(), a.contact_counts())


def test_the_sub_steps_slop_and_bias_follow_their_rules():
    """Sub-steps: ``physics.substeps`` (10), or, among obstacles, enough that one
    sub-step's travel at the top speed stays under the chassis radius (0.03):
    ``floor(top h / r) + 1``; where vehicles collide, twice that closing speed. Written
    out for top 10 and 4 at h = 0.05. The collision slop is the contact skin where
    vehicles collide (one sub-step's travel at the top speed), pymunk's small default
    elsewhere; the crowd's bias corrects the same fraction of an overlap each sub-step."""
    from dataclasses import replace

    from bvphys.model.swarm import Swarm
    from bvphys.sim.contact import COLLISION_SLOP, CROWD_BIAS

    obstacles = World(obstacles=(Circle(centre=(3.0, 3.0), radius=0.2),))
    assert Space(World(), 10.0, H, POSES).substeps == 10  # nothing to touch
    assert Space(obstacles, 4.0, H, POSES, horizon=4.0).substeps == 10  # floor(6.7) + 1 = 7
    assert Space(obstacles, 10.0, H, POSES, horizon=4.0).substeps == 17  # floor(16.7) + 1
    crowd = replace(World(), swarm=Swarm(size=3))
    sp = Space(crowd, 4.0, H, POSES)
    assert sp.substeps == 14  # floor(2 x 4 x 0.05 / 0.03) + 1 = floor(13.3) + 1
    assert Space(crowd, 1.0, H, POSES).substeps == 10  # floor(3.3) + 1 = 4 < 10
    assert sp.skin == pytest.approx(1.0 * 4.0 * H / 14, rel=1e-15)  # SKIN top dt
    assert sp.space.collision_slop == sp.skin
    assert sp.space.collision_bias**sp.dt == pytest.approx(1.0 - CROWD_BIAS, rel=1e-12)
    alone = Space(obstacles, 4.0, H, POSES, horizon=4.0)
    assert alone.skin == 0.0 and alone.space.collision_slop == COLLISION_SLOP


def test_a_space_drives_sixty_time_units_on_the_kernels_by_default():
    sp = Space(World(obstacles=(Circle(centre=(3.0, 3.0), radius=0.2),)), 2.0, H, POSES)
    assert sp._kernels
    sp.check_horizon(60.0)
    with pytest.raises(BvphysError, match="laid out for 60 time units; continuing to 60.5"):
        sp.check_horizon(60.5)


def test_a_start_inside_an_obstacle_is_refused_with_its_line():
    world = World(obstacles=(Circle(centre=(-2.8, 1.2), radius=0.2),))
    with pytest.raises(BvphysError) as err:
        Space(world, 2.0, H, POSES, horizon=4.0)
    assert str(err.value) == (
        "start position (-2.8, 1.2) is inside an obstacle (chassis radius 0.03); move the "
        "start or the obstacle"
    )

import numpy as np
import pytest

from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.sensors import add_noise, sensor_positions, true_readings
from bvphys.model.stimulus import Stimulus
from bvphys.model.world import World
from bvphys.sim.kinematic import kinematic_step

STIM = Stimulus()
VEH = VehicleParams()


def test_sensor_geometry():
    # Heading +x: the left normal is +y, so the left sensor is above the centre.
    xl, yl, xr, yr = sensor_positions(np.array(1.0), np.array(2.0), np.array(0.0), 0.1)
    assert (xl, yl, xr, yr) == pytest.approx((1.0, 2.05, 1.0, 1.95))


@pytest.mark.parametrize("ctrl", [LinearController(), RBFController.fit_line()])
def test_source_on_the_left_turns_left(ctrl):
    # Vehicle at (0, -2) heading +x: the source (origin) is on its left.
    pose = np.array([[0.0, -2.0, 0.0]])
    new, readings, wheels, _ = kinematic_step(
        World(STIM, VEH, NoiseParams()), ctrl, 0.0, pose, np.zeros((1, 2)), 0.05
    )
    assert readings[0, 0] > readings[0, 1]  # left sensor reads more
    assert wheels[0, 0] < wheels[0, 1]  # left wheel slower
    assert new[0, 2] > 0.0  # counter-clockwise: towards the source
    # and mirrored: source on the right turns right
    new, *_ = kinematic_step(
        World(STIM, VEH, NoiseParams()),
        ctrl,
        0.0,
        np.array([[0.0, 2.0, 0.0]]),
        np.zeros((1, 2)),
        0.05,
    )
    assert new[0, 2] < 0.0


def test_noise_scaling():
    """Readings have std sigma/sqrt(h) (MODEL.md). n = 200000 draws: the sample std has
    relative standard error 1/sqrt(2n) = 0.16%; we allow 1% (over 6 standard errors)."""
    rng = np.random.default_rng(7)
    n, sigma, h = 200_000, 0.08, 0.05
    poses = np.tile([-1.0, 0.5, 0.3], (n, 1))
    s_true = true_readings(STIM, poses, VEH.delta)
    r = add_noise(s_true, sigma, NoiseParams(), rng.standard_normal((n, 2)), h)
    std = (r - s_true).std(axis=0)
    np.testing.assert_allclose(std, sigma / np.sqrt(h), rtol=0.01)
    # proportional noise: sigma(s) = sigma * s
    r = add_noise(s_true, sigma, NoiseParams(form="proportional"), rng.standard_normal((n, 2)), h)
    np.testing.assert_allclose((r - s_true).std(axis=0), sigma * s_true[0] / np.sqrt(h), rtol=0.01)


def test_unicycle_update():
    # No noise, both wheels equal: straight line at speed F(s).
    ctrl = LinearController(a=0.0, s0=0.0)  # F = 0 -> does not move
    pose = np.array([[1.0, 1.0, 0.7]])
    new, *_ = kinematic_step(
        World(STIM, VEH, NoiseParams()), ctrl, 0.0, pose, np.zeros((1, 2)), 0.05
    )
    np.testing.assert_allclose(new, pose)
    pose = np.array([[-2.0, 0.0, 0.0]])  # on the axis: symmetric readings, no turn
    new, readings, wheels, _ = kinematic_step(
        World(STIM, VEH, NoiseParams()), LinearController(), 0.0, pose, np.zeros((1, 2)), 0.05
    )
    v = wheels[0, 0]
    np.testing.assert_allclose(new[0], [-2.0 + v * 0.05, 0.0, 0.0], atol=1e-12)


def test_a_filtered_controller_steps_on_its_state_with_the_step_h():
    """``kinematic_step`` hands the controller its state and the step ``h``: the filter
    advances ``s~ + K (s - s~)`` with ``K = h / tau`` (written out) from the state given,
    and the wheels are ``max(F(s~), 0)``; the raw readings are returned."""
    from bvphys.model.drive import unicycle_step
    from bvphys.model.filters import FilterState, SensorFilter

    ctrl = LinearController(a=0.5, filter=SensorFilter(0.5))
    world = World(STIM, VEH, NoiseParams())
    poses = np.array([[-2.0, 0.5, 0.3], [1.0, -1.0, 2.0]])
    eps = np.array([[0.3, -1.2], [0.8, 0.1]])
    h, sigma = 0.04, 0.05
    memory = np.array([[3.0, 2.5], [1.0, 1.2]])
    new, readings, wheels, state = kinematic_step(
        world, ctrl, sigma, poses, eps, h, FilterState(memory.copy())
    )
    s = true_readings(STIM, poses, VEH.delta) + sigma * eps / np.sqrt(h)
    np.testing.assert_allclose(readings, s, rtol=0, atol=1e-12)
    seen = memory + (h / 0.5) * (s - memory)
    np.testing.assert_allclose(state.values, seen, rtol=0, atol=1e-12)
    want = np.maximum(0.5 * (4.0 - seen), 0.0)
    np.testing.assert_allclose(wheels, want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(new, unicycle_step(poses, want, VEH.wheelbase, h), atol=1e-12)


def test_wheels_of_the_wrong_shape_are_refused_naming_the_controller():
    """``sense_and_act`` hands ``act``'s wheels to the check with the controller, whose
    name the one-line refusal gives (a user's class may return anything)."""
    from bvphys.errors import BvphysError
    from bvphys.sim.kinematic import sense_and_act

    class ThreeWheels:
        name = "three-wheels"

        def act(self, state, readings, h):
            return np.ones((readings.shape[0], 3)), state

    with pytest.raises(BvphysError) as err:
        sense_and_act(
            World(STIM, VEH, NoiseParams()), ThreeWheels(), 0.0,
            np.zeros((2, 3)), np.zeros((2, 2)), 0.05, None,
        )  # fmt: skip
    assert str(err.value) == (
        "the three-wheels controller's act returned wheels of shape (2, 3); act must "
        "return ((B, 2) = (2, 2) wheel speeds, state)"
    )


def test_readings_keep_any_leading_shape():
    """``true_readings`` of poses ``(..., 3)`` is ``(..., 2)``: a (T, B) grid of poses
    gives each pose's pair in place (stacked on the last axis)."""
    rng = np.random.default_rng(4)
    poses = np.column_stack([rng.uniform(-2, 2, (6, 2)), rng.uniform(-3, 3, 6)]).reshape(2, 3, 3)
    got = true_readings(STIM, poses, VEH.delta)
    assert got.shape == (2, 3, 2)
    flat = true_readings(STIM, poses.reshape(6, 3), VEH.delta)
    np.testing.assert_array_equal(got.reshape(6, 2), flat)

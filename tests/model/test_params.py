"""The model's parameters: every bound at its edge, every refusal with its exact line.

Mutation testing (issue 23) found the validators' boundaries (``>`` for ``>=``) and their
messages unchecked: a bound moved by one ulp, or a message that names the wrong
setting, passed the suite. Each bound is tried at the edge (accepted) and just past it
(refused, with the whole message)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.model.controllers import LinearController
from bvphys.model.params import (
    MAX_LENGTH,
    MAX_MASS,
    MAX_SIGMA,
    MAX_SPEED,
    MAX_STEPS,
    NoiseParams,
    PhysicsParams,
    VehicleParams,
    at_most,
    choice,
    non_negative,
    positive,
    steps_for,
)

TINY = 5e-324  # the smallest positive double


@pytest.mark.parametrize(
    "make",
    [
        lambda: VehicleParams(delta=TINY, wheelbase=TINY),
        lambda: VehicleParams(delta=MAX_LENGTH, wheelbase=MAX_LENGTH),
        lambda: VehicleParams(v_max=TINY),
        lambda: VehicleParams(v_max=MAX_SPEED),
        lambda: NoiseParams(sigma=0.0),
        lambda: NoiseParams(sigma=MAX_SIGMA, offset=-MAX_SIGMA, slope=MAX_SIGMA),
        lambda: NoiseParams(form="proportional"),
        lambda: PhysicsParams(mass=MAX_MASS, radius=TINY, substeps=1),
        lambda: PhysicsParams(servo_gain=2.0, lateral_gain=2.0),
        lambda: PhysicsParams(servo_gain=TINY, lateral_gain=0.0),
        lambda: PhysicsParams(friction_limit=0.0, elasticity=0.0, contact_friction=0.0),
        lambda: PhysicsParams(max_drive_force=TINY),
    ],
)
def test_values_at_the_edge_are_accepted(make):
    make()


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: VehicleParams(delta=0.0), "vehicle.delta must be a positive number, got 0.0"),
        (
            lambda: VehicleParams(wheelbase=-1.0),
            "vehicle.wheelbase must be a positive number, got -1.0",
        ),
        (
            lambda: VehicleParams(delta=math.nan),
            "vehicle.delta must be a positive number, got nan",
        ),
        (
            lambda: VehicleParams(delta=math.inf),
            "vehicle.delta must be a positive number, got inf",
        ),
        (
            lambda: VehicleParams(delta=1001.0),
            "vehicle.delta must be at most 1000 in size, got 1001.0",
        ),
        (
            lambda: VehicleParams(wheelbase=1001.0),
            "vehicle.wheelbase must be at most 1000 in size, got 1001.0",
        ),
        (lambda: VehicleParams(v_max=0.0), "vehicle.v_max must be a positive number, got 0.0"),
        (
            lambda: VehicleParams(v_max=1001.0),
            "vehicle.v_max must be at most 1000 in size, got 1001.0",
        ),
        (
            lambda: NoiseParams(sigma=-1e-300),
            "noise.sigma must be >= 0 (a finite number), got -1e-300",
        ),
        (
            lambda: NoiseParams(sigma=math.inf),
            "noise.sigma must be >= 0 (a finite number), got inf",
        ),
        (
            lambda: NoiseParams(sigma=1000.5),
            "noise.sigma must be at most 1000 in size, got 1000.5",
        ),
        (
            lambda: NoiseParams(offset=-1000.5),
            "noise.offset must be at most 1000 in size, got -1000.5",
        ),
        (
            lambda: NoiseParams(slope=1000.5),
            "noise.slope must be at most 1000 in size, got 1000.5",
        ),
        (
            lambda: NoiseParams(form="linear"),  # type: ignore[arg-type]
            "noise.form must be constant, proportional or affine, got 'linear'",
        ),
        (lambda: PhysicsParams(mass=0.0), "physics.mass must be a positive number, got 0.0"),
        (
            lambda: PhysicsParams(mass=2e6),
            "physics.mass must be at most 1e+06 in size, got 2000000.0",
        ),
        (lambda: PhysicsParams(radius=0.0), "physics.radius must be a positive number, got 0.0"),
        (
            lambda: PhysicsParams(radius=10.5),  # MAX_RADIUS: the stimulus's arena, 10 units
            "physics.radius must be at most 10 in size, got 10.5",
        ),
        (
            lambda: PhysicsParams(substeps=0),
            "physics.substeps must be in 1..1000 (a sub-step shorter than h / 1000 resolves "
            "nothing the servo does), got 0",
        ),
        (
            lambda: PhysicsParams(servo_gain=0.0),
            "physics.servo_gain must be in (0, 2] (stability), got 0.0",
        ),
        (
            lambda: PhysicsParams(servo_gain=2.0000001),
            "physics.servo_gain must be in (0, 2] (stability), got 2.0000001",
        ),
        (
            lambda: PhysicsParams(lateral_gain=-0.1),
            "physics.lateral_gain must be in [0, 2], got -0.1",
        ),
        (
            lambda: PhysicsParams(lateral_gain=2.1),
            "physics.lateral_gain must be in [0, 2], got 2.1",
        ),
        (
            lambda: PhysicsParams(friction_limit=-1.0),
            "physics.friction_limit must be >= 0 (a finite number), got -1.0",
        ),
        (
            lambda: PhysicsParams(max_drive_force=0.0),
            "physics.max_drive_force must be a positive number, got 0.0",
        ),
        (
            lambda: PhysicsParams(elasticity=-0.5),
            "physics.elasticity must be >= 0 (a finite number), got -0.5",
        ),
        (
            lambda: PhysicsParams(contact_friction=-0.5),
            "physics.contact_friction must be >= 0 (a finite number), got -0.5",
        ),
    ],
)
def test_a_bad_value_is_refused_with_its_line(make, message):
    with pytest.raises(BvphysError, match=f"^{re.escape(message)}$"):
        make()


def test_the_validators_at_their_edges():
    positive("x", TINY)
    non_negative("x", 0.0)
    at_most("x", -2.0, 2.0)
    at_most("x", 2.0, 2.0)
    choice("thing", "b", ("a", "b"))
    with pytest.raises(BvphysError, match=r"^unknown thing 'c'; choose one of a, b$"):
        choice("thing", "c", ("a", "b"))
    with pytest.raises(BvphysError, match=r"^x must be at most 2 in size, got nan$"):
        at_most("x", math.nan, 2.0)


def test_noise_forms_and_their_shapes():
    """g(s) = offset + slope s for each form; g'(s) the slope, shaped like s."""
    s = np.array([0.0, 1.5, 4.0])
    assert NoiseParams().coefficients == (1.0, 0.0)
    assert NoiseParams(form="proportional", offset=7.0, slope=9.0).coefficients == (0.0, 1.0)
    affine = NoiseParams(form="affine", offset=0.5, slope=0.25)
    assert affine.coefficients == (0.5, 0.25)
    np.testing.assert_array_equal(affine.shape(s), [0.5, 0.875, 1.5])
    np.testing.assert_array_equal(affine.dshape(s), [0.25, 0.25, 0.25])
    assert affine.dshape(s).shape == s.shape and affine.shape(s).shape == s.shape
    ints = np.array([1, 2])  # integer readings: float results, not truncated ones
    np.testing.assert_array_equal(affine.dshape(ints), [0.25, 0.25])
    np.testing.assert_array_equal(affine.shape(ints), [0.75, 1.0])
    np.testing.assert_array_equal(NoiseParams().shape(s), [1.0, 1.0, 1.0])


def test_wheel_speeds_clip_at_zero_and_at_the_top_speed():
    """``wheel_speeds`` is ``clip(F(readings))``: max(F, 0), at most v_max where set, or
    F itself unclipped (MODEL.md: no backward motion)."""
    line = LinearController()  # F(s) = 4 - s
    r = np.array([[5.0, 3.0], [-1.0, 4.0]])  # F = (-1, 1), (5, 0)
    np.testing.assert_array_equal(VehicleParams().wheel_speeds(line, r), [[0, 1], [5, 0]])
    np.testing.assert_array_equal(VehicleParams(v_max=4.0).wheel_speeds(line, r), [[0, 1], [4, 0]])
    np.testing.assert_array_equal(
        VehicleParams(clip_wheels=False).wheel_speeds(line, r), [[-1, 1], [5, 0]]
    )


def test_steps_for_rounds_and_refuses_too_many():
    assert steps_for(8.0, 0.05) == 160
    assert steps_for(0.074, 0.05) == 1  # round(1.48)
    assert steps_for(0.076, 0.05) == 2  # round(1.52)
    assert steps_for(1e-9, 0.05) == 1  # at least one
    assert steps_for(MAX_STEPS * 0.05, 0.05) == MAX_STEPS
    with pytest.raises(
        BvphysError,
        match=r"^duration 1000000 with step h = 0\.0001 is 1e\+10 steps, more than the "
        r"10000000 one run may take; use a larger h or a shorter duration$",
    ):
        steps_for(1000000, 0.0001)


def test_the_largest_body_and_batch_are_accepted_and_one_more_refused():
    """MAX_RADIUS (10 length units: a disc over the arena of the stimulus is no vehicle)
    and MAX_BATCH (10 million vehicles at once) at their edges, written out (a limit
    moved in params.py alone is caught: the constants pass's MAX_RADIUS and MAX_BATCH
    survived the symbolic checks)."""
    from bvphys.io.training import TrainParams

    assert PhysicsParams(radius=10.0).radius == 10.0
    assert PhysicsParams(substeps=1000).substeps == 1000  # MAX_SUBSTEPS itself is allowed
    # CMA-ES's population of 16 plus its mean, 588235 episodes each: 9,999,995 vehicles
    assert TrainParams(episodes=588_235).episodes == 588_235
    with pytest.raises(
        BvphysError,
        match=r"^training runs \(population \+ 1\) x episodes = 10000012 vehicles at once, "
        r"more than 10000000; use fewer episodes or a smaller population$",
    ):
        TrainParams(episodes=588_236)

"""Collisions that hold (physics backend): random obstacle sets in an arena, noise, wheel
speeds up to 4, starts near walls and corners. After every control step no chassis
centre is inside an obstacle or outside the arena, no chassis overlaps an obstacle by
more than the contact model allows, and the contact counter agrees with geometry.

The allowance is derived: pymunk resolves a contact in the sub-step after the one in
which it appears, so a chassis can end a sub-step at most one sub-step's travel,
``v_max h / substeps`` (plus the collision slop), inside a surface. The physics backend
refuses sub-steps long enough for that travel to reach the chassis radius (the centre
could then end inside a wall); a test shows the refusal.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bvphys.io.scenario import builtin_dir, load_scenario
from bvphys.model.controllers import LinearController
from bvphys.model.obstacles import Box, Circle, Obstacle, Polygon, Segment, arena_walls, distance
from bvphys.model.params import PhysicsParams
from bvphys.model.world import World
from bvphys.sim.contact import COLLISION_SLOP, top_speed
from bvphys.sim.physics import Space
from tests.sim.physics_steps import Stepper

H = 0.05
V_MAX = 4.0
#: F = 4 - s: wheel speeds up to 4 far from the source.
FAST = LinearController(1.0, V_MAX)
#: F ~ 4 everywhere: full speed, no steering (F' ~ 0), so a vehicle goes where aimed.
STRAIGHT = LinearController(V_MAX * 1e-6, 1e6)


def _clearance(world: World, xy: np.ndarray) -> np.ndarray:
    """``(n_obstacles, B)`` signed distances from the chassis centres to the surfaces."""
    return np.stack([distance(ob, xy) for ob in world.obstacles])


def _starts(world: World, rng: np.random.Generator, b: int, half: float) -> np.ndarray:
    """Start positions outside every obstacle (chassis clear by 1 mm), a third of them
    close to the arena's corners and walls."""
    r = world.physics.radius
    out = []
    while len(out) < b:
        if rng.random() < 1 / 3:  # near a corner or a wall
            xy = np.array([rng.choice([-1, 1]), rng.uniform(-1, 1)]) * (half - 0.06 - r)
            xy = xy[::-1] if rng.random() < 0.5 else xy
        else:
            xy = rng.uniform(-half + 0.1, half - 0.1, size=2)
        if np.all(_clearance(world, xy[None]) > r + 1e-3):
            out.append([xy[0], xy[1], rng.uniform(-math.pi, math.pi)])
    return np.array(out)


def _run_and_check(
    world: World,
    poses0: np.ndarray,
    sigma: float,
    steps: int,
    seed: int,
    ctrl: LinearController = FAST,
):
    b = poses0.shape[0]
    stepper = Stepper(world, ctrl, np.full(b, sigma), H, poses0, horizon=steps * H, seed=seed)
    batch = stepper.batch
    r = world.physics.radius
    poses = poses0.copy()
    counted = np.zeros(b, dtype=np.int64)
    touch_end = np.zeros(b, dtype=np.int64)
    near = np.zeros(b, dtype=np.int64)
    worst = 0.0
    for _ in range(steps):
        before = _clearance(world, poses[:, :2]).min(axis=0)
        poses, _, wheels = stepper.step()
        tol = float(wheels.max()) * batch.dt + COLLISION_SLOP  # one sub-step's travel
        c = _clearance(world, poses[:, :2])
        closest = c.min(axis=0)
        worst = max(worst, float(np.max(r - closest)))
        assert np.all(closest > 0), "a chassis centre ended a step inside an obstacle"
        assert np.all(closest >= r - tol), f"overlap {np.max(r - closest):.4f} > {tol:.4f}"
        step_counts = batch.contact_counts() - counted
        counted += step_counts
        touching = closest < r  # overlapping: pymunk holds a contact for it
        # touching at the end of a step is counted in that step ...
        assert np.all(step_counts[touching] == 1)
        touch_end += touching
        # ... and a step is counted only if the chassis came within one step's travel
        could = np.minimum(before, closest) <= r + float(wheels.max()) * H + COLLISION_SLOP
        assert np.all(step_counts[~could] == 0)
        near += could
    return counted, touch_end, near, worst


def _polygon(cx: float, cy: float, rad: float, n: int, rot: float) -> Polygon:
    a = rot + 2 * math.pi * np.arange(n) / n
    return Polygon(tuple((cx + rad * math.cos(t), cy + rad * math.sin(t)) for t in a))


@st.composite
def worlds(draw: st.DrawFn) -> tuple[World, float]:
    half = draw(st.floats(1.5, 3.5))
    inner = half - 0.8
    obstacles: list[Obstacle] = list(arena_walls(half, half, draw(st.floats(0.02, 0.08))))
    for _ in range(draw(st.integers(1, 4))):
        cx, cy = draw(st.floats(-inner, inner)), draw(st.floats(-inner, inner))
        kind = draw(st.sampled_from(["segment", "box", "circle", "polygon"]))
        if kind == "segment":
            ang, ln = draw(st.floats(0, math.pi)), draw(st.floats(0.2, 1.2))
            dx, dy = 0.5 * ln * math.cos(ang), 0.5 * ln * math.sin(ang)
            obstacles.append(Segment((cx - dx, cy - dy), (cx + dx, cy + dy), 0.02))
        elif kind == "box":
            size = (draw(st.floats(0.1, 0.8)), draw(st.floats(0.1, 0.8)))
            obstacles.append(Box((cx, cy), size, draw(st.floats(0, math.pi))))
        elif kind == "circle":
            obstacles.append(Circle((cx, cy), draw(st.floats(0.05, 0.5))))
        else:
            n = draw(st.integers(3, 7))
            obstacles.append(_polygon(cx, cy, draw(st.floats(0.1, 0.5)), n, draw(st.floats(0, 1))))
    physics = PhysicsParams(substeps=draw(st.sampled_from([5, 10])))
    return World(obstacles=tuple(obstacles), physics=physics), half


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(), st.floats(0.0, 0.1), st.integers(0, 2**31 - 1))
def test_random_worlds_hold_their_vehicles(world_half, sigma, seed) -> None:
    world, half = world_half
    poses0 = _starts(world, np.random.default_rng(seed), 24, half)
    _run_and_check(world, poses0, sigma, 60, seed)
    _run_and_check(world, poses0, sigma, 40, seed, STRAIGHT)  # full speed into walls


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(), st.floats(0.0, 0.1), st.integers(0, 2**31 - 1))
def test_random_worlds_hold_their_vehicles_many(world_half, sigma, seed) -> None:
    world, half = world_half
    _run_and_check(world, _starts(world, np.random.default_rng(seed), 32, half), sigma, 100, seed)


def test_head_on_oblique_and_corner_hits_are_counted() -> None:
    """A square arena; vehicles aimed at a wall head on, obliquely and into a corner at
    full speed all touch (counted), none leaves, and the counter matches geometry."""
    world = World(obstacles=tuple(arena_walls(1.0, 1.0, 0.05)))
    poses0 = np.array(
        [
            [0.5, 0.0, 0.0],  # head on, +x wall
            [0.3, 0.2, 0.6],  # oblique
            [0.6, 0.6, math.pi / 4],  # into the corner
            [-0.5, -0.5, -3 * math.pi / 4],  # the opposite corner
        ]
    )
    counted, touch_end, _, _ = _run_and_check(world, poses0, 0.0, 40, 0, STRAIGHT)
    assert np.all(counted > 0) and np.all(touch_end > 0)


@pytest.mark.parametrize(
    "name", sorted(p.stem for p in (builtin_dir() / "obstacles").glob("*.toml"))
)
def test_every_shipped_obstacle_scenario_holds(name: str) -> None:
    sc = load_scenario(f"obstacles/{name}")
    assert sc.world.obstacles
    b = 40
    poses0 = np.tile(np.asarray(sc.experiment.start, float), (b, 1))
    sigma = max(sc.world.noise.sigma, 0.05)
    counted, _, _, _ = _run_and_check(sc.world, poses0, sigma, 200, 1)
    assert counted.sum() > 0, f"{name}: no vehicle ever touched an obstacle in 10 s"


def test_sub_steps_shorten_for_fast_vehicles_among_obstacles() -> None:
    """At speed 4 and h = 0.05, 5 sub-steps would move the chassis 0.04 > its radius 0.03
    per sub-step: the backend takes 7 (0.0286); a slow controller keeps the 5 asked for,
    and without obstacles nothing changes."""
    walls = tuple(arena_walls(1.0, 1.0))
    five = PhysicsParams(substeps=5)

    def space(world, ctrl):  # type: ignore[no-untyped-def]
        return Space(world, top_speed(world, ctrl, np.zeros(1), H), H, np.zeros((1, 3)))

    fast = space(World(obstacles=walls, physics=five), STRAIGHT)
    assert fast.substeps == 7 and fast.top_speed * fast.dt < five.radius
    slow = LinearController(0.25, 4.0)
    assert space(World(obstacles=walls, physics=five), slow).substeps == 5
    assert space(World(physics=five), STRAIGHT).substeps == 5

"""The training starts (`bvphys.sim.episodes.start_poses`) against their docstring:
uniforms mapped as ``low + (high - low) u`` (numpy's ``Generator.uniform``), a square
or a ring of equal area density about the world's centre, headings about the direction
to the centre. Expected poses are computed here from the stated mapping. Deterministic."""

from __future__ import annotations

import math

import numpy as np

from bvphys.model.stimulus import Source, Stimulus
from bvphys.model.world import World
from bvphys.sim.episodes import start_poses, start_poses_from

SHIFTED = World(stimulus=Stimulus((Source(centre=(0.8, -0.6)),)))
U = np.array([[0.0, 0.25, 0.5], [0.75, 0.5, 0.0], [0.5, 1.0, 0.9]])


def test_a_square_start_maps_each_uniform_onto_its_coordinate():
    got = start_poses_from(U, SHIFTED, half_width=2.0, heading_spread=0.4)
    dx, dy = -2.0 + 4.0 * U[:, 0], -2.0 + 4.0 * U[:, 1]
    np.testing.assert_array_equal(got[:, 0], dx + 0.8)
    np.testing.assert_array_equal(got[:, 1], dy - 0.6)
    towards = np.arctan2(-dy, -dx)
    np.testing.assert_allclose(got[:, 2], towards + (-0.4 + 0.8 * U[:, 2]), atol=1e-15)
    # the default square is [-3, 3]^2 and the default spread pi / 2
    d = start_poses_from(U, World())
    np.testing.assert_allclose(d[:, 0], -3.0 + 6.0 * U[:, 0], atol=0)
    np.testing.assert_allclose(
        d[:, 2], np.arctan2(-d[:, 1], -d[:, 0]) + (-math.pi / 2 + math.pi * U[:, 2]), atol=1e-15
    )


def test_a_ring_start_is_uniform_in_area_between_its_radii():
    # radii 1.5 and 2.5 (at 1 and 2, r^3 = r^2 and 2 r = r^2 would hide a wrong power)
    got = start_poses_from(U, SHIFTED, ring=(1.5, 2.5), heading_spread=0.0)
    r = np.sqrt(2.25 + 4.0 * U[:, 0])  # r^2 uniform on [2.25, 6.25]
    phi = -math.pi + 2 * math.pi * U[:, 1]
    np.testing.assert_allclose(got[:, 0], r * np.cos(phi) + 0.8, atol=1e-15)
    np.testing.assert_allclose(got[:, 1], r * np.sin(phi) - 0.6, atol=1e-15)
    np.testing.assert_allclose(np.hypot(got[:, 0] - 0.8, got[:, 1] + 0.6), r, atol=1e-15)
    # no spread: every start faces the centre
    np.testing.assert_allclose(got[:, 2], np.arctan2(-(got[:, 1] + 0.6), -(got[:, 0] - 0.8)))


def test_start_poses_draws_its_uniforms_in_the_stated_order():
    for ring in (None, (0.5, 1.5)):
        rng = np.random.default_rng(4)
        if ring is None:
            u = rng.random((5, 2))
        else:
            u = np.column_stack([rng.random(5), rng.random(5)])
        u = np.column_stack([u, rng.random(5)])
        want = start_poses_from(u, SHIFTED, half_width=2.5, ring=ring, heading_spread=0.3)
        got = start_poses(4, 5, SHIFTED, half_width=2.5, ring=ring, heading_spread=0.3)
        np.testing.assert_array_equal(got, want)
    default = start_poses(4, 5, World())
    np.testing.assert_array_equal(
        default,
        start_poses_from(
            np.column_stack(
                [np.random.default_rng(4).random((5, 2)), np.random.default_rng(4).random(15)[10:]]
            ),
            World(),
        ),
    )

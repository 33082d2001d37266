"""At low noise the moment equations predict a *learnt* controller: the mean and the full
covariance of its sde-backend ensemble (eq. 5, whose linear-noise approximation they
are) from the Table II start, and its equilibrium (Newton on F) is where its noise-free
vehicle comes to rest. (The kinematic backend's mean differs from eq. 5's at second
order in the noise for a curved F: E F(s + noise) != F(s); MODEL.md.)

Tolerances: 4 standard errors of the ensemble statistics (two-sided false alarm about
6e-5 each), nothing more (at sigma = 0.003 the linear-noise approximation's own error is
below them); the rest point within 1e-4 in S of the derived one after 60 s (the approach to F = 0 is
exponential; 1e-4 only allows for the approach, 20 times below the sensor-offset effect
of 2e-3 that the derivation accounts for).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bvphys.analysis.equilibrium import equilibrium
from bvphys.analysis.moments import moments
from bvphys.io.scenario import parse_scenario
from bvphys.learn.trainer import Trainer
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

Z = 4.0
START = np.array([-2.8, 1.2, 0.0])
#: a short run of our `best` recipe (success at 8 s and 20 s from ring starts)
TRAIN = {"preset": "quick-best"}


def test_moments_and_equilibrium_of_a_learnt_controller(tmp_path: Path) -> None:
    sc = parse_scenario({"noise": {"sigma": 0.08}, "training": TRAIN})
    ctrl = Trainer(sc, sc.training, 3, tmp_path).run()
    world, n, sigma = World(), 16000, 0.003
    _, mean, cov = moments(world, ctrl, START, sigma, 4.0, 0.05, order=2)
    roll = simulate(
        world,
        ctrl,
        np.tile(START, (n, 1)),
        4.0,
        0.05,
        np.random.default_rng(4),
        sigma=sigma,
        backend="sde",
    )
    for t in (2.0, 4.0):
        k = int(round(t / 0.05))
        x, P = roll.poses[k], cov[k]
        C = np.cov(x.T)
        mu = mean[k]
        assert np.all(np.abs(x.mean(axis=0) - mu) <= Z * np.sqrt(np.diag(C) / n)), t
        d = np.sqrt(np.diag(P))
        assert np.all(np.abs(C - P) <= Z * np.sqrt((np.outer(d, d) ** 2 + P**2) / n)), t
    eq = equilibrium(ctrl)
    assert eq.s is not None
    rest = simulate(world, ctrl, START[None], 60.0, 0.05, np.random.default_rng(0), sigma=0.0)
    f = rest.final_poses[0]
    # at rest both *sensors* read S* (F = 0 there); they sit delta / 2 to either side of
    # the centre, across the radius, so the centre is nearer the source: S(r_c) with
    # r_c^2 = r_s^2 - delta^2 / 4 and S(r_s) = S* (g0 / (1 + eta r^2), the paper's light)
    r_s2 = (4.0 / eq.s - 1.0) / 0.25
    s_centre = 4.0 / (1.0 + 0.25 * (r_s2 - 0.1**2 / 4))
    assert abs(world.stimulus.value(f[0], f[1]) - s_centre) < 1e-4
    assert world.stimulus.value(f[0], f[1]) > eq.s  # planted: the naive reading would fail

"""Planted errors: every cross-check run against deliberately wrong models (``-m power``).

A cross-check that cannot fail guards nothing. Each check below is run on the shipped
model (it must pass) and on seven planted errors: six put into the simulator under test
(kinematic; ``h doubled`` in it alone): the wheelbase 20% off, sigma 5% off, the sensor
separation 20% off, the wheel clipping removed, the sensors swapped left for right, the
step h doubled; and one in the shared SDE coefficients of eq. (5) (``D2 flipped``: D2's
sign, which swaps D+ and D-, wherever the sde backend, the moment equations and the
reference checks take them). Every planted error must be caught by at least one check,
and the table of catches is printed (``pytest -m power -s``).

Checks (each fails at Z = 4 standard errors: two-sided false alarm about 6e-5 each):

* ``paired_sde``: the unclipped simulator against the unclipped sde backend of the
  shipped model, same draws: mean difference of final S within Z paired SE.
* ``clip_gap``: the simulator against the shipped sde backend, same draws: the mean
  difference of final S equals MODEL.md's clipping gap (about +0.035 at sigma = 0.1,
  read as +-0.005) within Z combined SE.
* ``moments``: 16000 vehicles from the oblique start (-2.5, 0.8, 0.6) at sigma = 0.002
  and 0.004, at t = 1 s and 2 s, against the shipped model: the full covariance
  (x-y, x-theta, y-theta included) against the linear-noise approximation within Z SE
  of a sample covariance, ``sqrt((P_ii P_jj + P_ij^2) / n)``; the mean against the
  shipped kinematic noise-free path plus the approximation's noise-induced shift, within
  Z SE of the mean. At these noise levels the approximation's own error is below the
  sampling error (at sigma = 0.02 the heading spreads by ~0.1 rad a step and it is not:
  the ensemble then differs from it by tens of standard errors), so nothing is allowed
  beyond Z SE.
* ``naive_vs_paper``: Table I (naive, 4000 trajectories, 8 s) against the paper: the
  RMSE at most MODEL.md's fit (about 0.1 for d = 0.045) plus Z times its delta-method
  standard error.
* ``heading_var``: the heading's variance after one step from a common start against
  eq. (5)'s diffusion of the shipped model, ``h (D+^2 + D-^2) / d^2``
  (``tests/regression/test_heading_spread.py``: 40000 vehicles, Z SE plus 1% for the
  O(delta^2) terms; it resolves a 4% change): it sees 1/d^2, h and sigma^2.

* ``heading_printed``: the same one-step heading variance against eq. (5) written out
  from the paper's printed equations (F = 4 - s, constant noise: ``2 h sigma^2 / d^2``,
  exact for a linear F after one step; Z SE only, resolving 2.8%): a reference that
  never calls the code's coefficients; it sees 1/d^2, h and sigma^2.
* ``eq4_terms``: the code's eq. (4)-(5) coefficients for a curved F and affine noise
  against finite differences (``tests/model/test_sde_terms.py``, rtol 1e-5: it resolves
  1e-4 relative); it sees the shared coefficients only.
* ``cov_fwd_turn``: one step of the simulator under test with that curved F and affine
  noise (40000 vehicles at sigma 0.002) against eq. (5)'s cov(forward, turn) = h (D-^2 -
  D+^2) / (2 d) from the code's coefficients (``tests/regression/
  test_heading_spread.py``, 4 SE plus 5%: it resolves about 13%): D2's sign is the
  covariance's, and it scales with h and 1 / d. With the naive line, as every other check
  runs, D2 = 0 and a flipped D2 is invisible.

* ``table2_chi2``: Table II (naive) against the paper's own 50 trials a row, a
  chi-square over both binomial errors (no target from our runs). The paper's numbers
  resolve only gross errors: of the plants only the swapped sensors (the vehicle turns
  away); a wheelbase 20% off, sigma 5% off, delta 20% off, no clipping or a doubled step
  stay inside 50 trials' sampling error (about 7 points a row), and a flipped D2 is zero
  for the naive line the paper's tables use.

The whole table is computed twice, with the simulator under test on ``engine="numpy"``
and on the default engine (the compiled kernels); on the kernels the swapped sensors are
planted as a negative separation (the kernels read it from the world) and D2's sign stays
in the numpy references that take it (the kernels' own D2 terms are planted in
``tests/kernels/test_planted_kernels.py``).

The expected table of catches is pinned (:data:`PINNED`), the same on both engines:
each planted error is caught by the checks named for it and passes the others, so a
check that stops catching what it caught (or starts failing the shipped model) fails
the suite. The wheelbase, the
step, sigma and a flipped D2 are each caught by at least two checks, one of them with a
reference independent of the code's SDE coefficients (``heading_printed``,
``eq4_terms``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

import bvphys.model.sde as sde_model
import bvphys.model.sensors as sensors
from bvphys.analysis.evaluate import evaluate
from bvphys.io.scenario import load_scenario
from bvphys.model.controllers import LinearController
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from tests.regression.stated import CLIPPING_GAP
from tests.regression.test_moments_vs_ensembles import NOISE, OBLIQUE, agrees, predicted
from tests.regression.test_moments_vs_ensembles import N as N_MOMENTS

pytestmark = pytest.mark.power

Z = 4.0
H = 0.05
#: MODEL.md ("Clipping and the SDE"): the clipped vehicle ends closer, mean final S about
#: +0.035 at sigma = 0.1 (`tests.regression.stated`, the one source of it).
GAP, GAP_SE = CLIPPING_GAP[0.1]
#: MODEL.md ("Wheelbase"): d = 0.045 fits the paper's Table I with an RMSE of about 0.1.
RMSE_CALIBRATED = 0.1


def _d2_flipped(stimulus, controller, vehicle, noise, sigma, poses):
    """Eq. (5)'s coefficients with D2's sign flipped (D+ and D- swapped): the plant in
    the shared SDE coefficients."""
    f, G = sde_model.vehicle_coefficients(stimulus, controller, vehicle, noise, sigma, poses)
    out = G.copy()
    out[:, :2, 0], out[:, :2, 1] = G[:, :2, 1], G[:, :2, 0]
    out[:, 2, 0], out[:, 2, 1] = -G[:, 2, 1], -G[:, 2, 0]
    return f, out


#: where the shared coefficients are used by name: the sde backend, the moment
#: equations, and the reference checks of this suite
_SDE_USERS = (
    "bvphys.sim.sde",
    "bvphys.analysis.moments",
    "tests.model.test_sde_terms",
    "tests.regression.test_heading_spread",
)


class Model:
    """The simulator under test: a world, a sigma factor, a step, sensors swapped, or
    (``d2_flipped``) the shared SDE coefficients with D2's sign flipped."""

    def __init__(
        self, world=None, sigma_factor=1.0, h=H, swapped=False, d2_flipped=False, engine="numpy"
    ):
        self.world = world or World()
        self.sigma_factor, self.h, self.swapped = sigma_factor, h, swapped
        self.d2_flipped, self.engine = d2_flipped, engine

    def on(self, engine: str) -> Model:
        """The same plant run on another engine."""
        return Model(self.world, self.sigma_factor, self.h, self.swapped, self.d2_flipped, engine)

    def world_for(self, world: World) -> World:
        """``world`` as the simulator under test runs it: on the compiled engine the
        swapped sensors are a negative separation (the kernels read the sensors' offsets
        from the world, not from ``sensor_positions``; ``x -+ (delta / 2) e_p`` with
        -delta puts each sensor where the other was), set past the validation."""
        if not self.swapped or self.engine == "numpy":
            return world
        vehicle = replace(world.vehicle)
        object.__setattr__(vehicle, "delta", -vehicle.delta)
        return replace(world, vehicle=vehicle)

    def plant(self, mp) -> None:
        """Swap the left and right sensor positions, or flip D2 where eq. (5)'s
        coefficients are used (undone by ``mp.undo()``)."""
        if self.d2_flipped:
            import importlib

            for name in _SDE_USERS:
                mp.setattr(importlib.import_module(name), "vehicle_coefficients", _d2_flipped)
        if not self.swapped or self.engine != "numpy":
            return
        real = sensors.sensor_positions

        def swapped(x, y, th, delta):
            xl, yl, xr, yr = real(x, y, th, delta)
            return xr, yr, xl, yl

        mp.setattr(sensors, "sensor_positions", swapped)

    def run(self, p0, t, sigma, seed, backend="kinematic", record=False, world=None, mp=None):
        w = self.world_for(world or self.world)
        if mp is not None:
            self.plant(mp)
        try:
            return simulate(
                w,
                LinearController(),
                p0,
                t,
                self.h,
                np.random.default_rng(seed),
                sigma=sigma * self.sigma_factor,
                backend=backend,
                record=record,
                engine=self.engine,
            )
        finally:
            if mp is not None:
                mp.undo()


def _final_s(world, roll):
    f = roll.final_poses
    return world.stimulus.value(f[:, 0], f[:, 1])


def paired_sde(m: Model, mp) -> bool:
    unclipped = World(vehicle=replace(m.world.vehicle, clip_wheels=False))
    ref = World(vehicle=VehicleParams(clip_wheels=False))
    p0 = np.tile([-2.8, 0.0, 0.0], (4000, 1))
    a = _final_s(ref, m.run(p0, 8.0, 0.1, 7, world=unclipped, mp=mp))
    b = _final_s(ref, Model(ref).run(p0, 8.0, 0.1, 7, backend="sde"))
    d = a - b
    return abs(d.mean()) <= Z * d.std(ddof=1) / np.sqrt(d.size) + 1e-12


def clip_gap(m: Model, mp) -> bool:
    p0 = np.tile([-2.8, 0.0, 0.0], (4000, 1))
    a = _final_s(World(), m.run(p0, 8.0, 0.1, 8, mp=mp))
    b = _final_s(World(), Model().run(p0, 8.0, 0.1, 8, backend="sde"))
    d = a - b
    se = d.std(ddof=1) / np.sqrt(d.size)
    return abs(d.mean() - GAP) <= Z * np.hypot(se, GAP_SE)


def moment_check(m: Model, mp) -> bool:
    """The checks of ``test_moments_vs_ensembles`` on the simulator under test."""
    for sigma, seed in NOISE:
        roll = m.run(np.tile(OBLIQUE, (N_MOMENTS, 1)), 2.0, sigma, seed, record=True, mp=mp)
        for t, (mean, cov) in predicted(sigma, "kinematic").items():
            if not agrees(roll.poses[int(round(t / m.h))], mean, cov):
                return False
    return True


def _naive_table(m: Model, mp, scenario: str, n: int, seed: int):
    """The naive controller's rows of a paper table on the simulator under test."""
    sc = load_scenario(scenario)
    m.plant(mp)
    try:
        rows = evaluate(
            m.world_for(m.world),
            LinearController(),
            [s * m.sigma_factor for s in sc.experiment.sigmas],
            start=tuple(sc.experiment.start),
            trajectories=n,
            duration=8.0,
            h=m.h,
            rng=np.random.default_rng(seed),
            engine=m.engine,
        )
    finally:
        mp.undo()
    return np.array(sc.paper["naive"]), rows


def naive_vs_paper(m: Model, mp) -> bool:
    paper, rows = _naive_table(m, mp, "paper/table1", 4000, 3)
    ours = np.array([r["stimulus_at_mean_final_position"] for r in rows])
    se = np.array([r["stimulus_at_mean_final_position_se"] for r in rows])
    diff = ours - paper
    rmse = float(np.sqrt(np.mean(diff**2)))
    sd = float(np.sqrt(np.sum((diff / (diff.size * rmse)) ** 2 * se**2)))
    return rmse <= RMSE_CALIBRATED + Z * sd


def table2_chi2(m: Model, mp) -> bool:
    """Table II (naive, 2000 trials, 8 s) against the paper's 50 trials per row: chi-square
    of the rows' differences over both sampling errors, ``pi (1 - pi) (1/50 + 1/2000)``
    with the pooled rate pi (rows where both are 0% or 100% carry no information), at the
    false-alarm rate of Z = 4 (6.3e-5). No target from our own runs: only the paper's
    numbers and the binomial error of each side."""
    from scipy import stats

    percent, rows = _naive_table(m, mp, "paper/table2_naive", 2000, 4)
    paper = percent / 100.0
    ours = np.array([r["success_rate"] for r in rows])
    pooled = (50 * paper + 2000 * ours) / 2050
    var = pooled * (1 - pooled) * (1 / 50 + 1 / 2000)
    use = var > 0
    chi2 = float(np.sum((paper[use] - ours[use]) ** 2 / var[use]))
    return bool(stats.chi2.sf(chi2, int(use.sum())) > 6.3e-5)


def heading_var(m: Model, mp) -> bool:
    """One step of the simulator under test against eq. (5) of the shipped model."""
    from tests.regression.test_heading_spread import POSE, SIGMA, predicted_var
    from tests.regression.test_heading_spread import N as N_HEAD
    from tests.regression.test_heading_spread import agrees as var_agrees

    roll = m.run(np.tile(POSE, (N_HEAD, 1)), m.h, SIGMA, 8, mp=mp)
    measured = float(np.var(roll.final_poses[:, 2], ddof=1))
    return var_agrees(measured, predicted_var(World(), H))


#: The paper's naive line F(s) = 4 - s (Sec. III), so F' = -1 and F'' = 0, with its
#: constant noise sigma(s) = sigma; MODEL.md's wheelbase d = 0.045. Written out here, not
#: read from the code.
PAPER_F_SLOPE, MODEL_WHEELBASE = -1.0, 0.045


def heading_var_printed(m: Model, mp) -> bool:
    """One step of the simulator under test against eq. (5)'s heading variance written
    out from the paper's printed equations, not from the code's coefficients: eq. (4) with
    F' = -1, F'' = 0 and sigma' = 0 gives D1 = -sigma, D2 = 0, so D+ = D- = -sigma and eq.
    (5)'s heading row gives ``Var(theta_h) = h (D+^2 + D-^2) / d^2 = 2 h sigma^2 / d^2``.
    For a linear F and constant noise this is exact after one step from a common start
    (the heading's change is linear in the two readings' noise, the clip off: F ~ 1.6
    here), so the allowance is Z standard errors of a variance, ``Var sqrt(2 / (N - 1))``
    (0.7%; it resolves a 2.8% change: sigma 5% off moves it 10%, the wheelbase 20% off
    31%, a doubled step 100%)."""
    from tests.regression.test_heading_spread import POSE, SIGMA
    from tests.regression.test_heading_spread import N as N_HEAD

    roll = m.run(np.tile(POSE, (N_HEAD, 1)), m.h, SIGMA, 8, mp=mp)
    measured = float(np.var(roll.final_poses[:, 2], ddof=1))
    printed = 2.0 * H * (PAPER_F_SLOPE * SIGMA) ** 2 / MODEL_WHEELBASE**2
    return abs(measured - printed) <= Z * printed * np.sqrt(2.0 / (N_HEAD - 1))


def eq4_terms(m: Model, mp) -> bool:
    """Eq. (4)-(5)'s coefficients as the code computes them (a curved F, affine noise)
    against finite differences of F, S and sigma(s) (``tests/model/test_sde_terms.py``:
    rtol 1e-5, resolving 1e-4 relative): sees the shared coefficients, not the
    simulator."""
    from tests.model import test_sde_terms as terms

    m.plant(mp)
    try:
        poses = terms._poses()
        return terms._agree(terms._code(poses), terms.reference(poses))
    finally:
        mp.undo()


def cov_forward_turn(m: Model, mp) -> bool:
    """One step of the simulator under test (a curved F, affine noise, 40000 vehicles)
    against eq. (5)'s cov(forward, turn) = h (D-^2 - D+^2) / (2 d), from the code's
    coefficients (``tests/regression/test_heading_spread.py``: 4 SE plus 5% for the
    O(delta^2) terms; it resolves about 13%): the sign of D2 sets the covariance's."""
    from tests.regression import test_heading_spread as hs

    m.plant(mp)
    try:
        roll = simulate(
            m.world_for(replace(m.world, noise=hs.AFFINE)),
            hs.RIPPLED,
            np.tile(hs.CURVED_POSE, (hs.N, 1)),
            m.h,
            m.h,
            np.random.default_rng(9),
            sigma=hs.SIGMA_CURVED * m.sigma_factor,
            record=False,
            engine=m.engine,
        )
        shipped = World(noise=hs.AFFINE)
        dp, dm = hs._d_pm(shipped, hs.RIPPLED)
    finally:
        mp.undo()
    d = roll.final_poses - hs.CURVED_POSE
    c, s_ = np.cos(hs.CURVED_POSE[2]), np.sin(hs.CURVED_POSE[2])
    fwd, turn = d[:, 0] * c + d[:, 1] * s_, d[:, 2]
    cov = float(np.cov(fwd, turn)[0, 1])
    se = float(np.std((fwd - fwd.mean()) * (turn - turn.mean()), ddof=1) / np.sqrt(hs.N))
    pred = H * (dm * dm - dp * dp) / (2 * shipped.vehicle.wheelbase)
    return abs(cov - pred) <= Z * se + 0.05 * abs(pred)


CHECKS: dict[str, Callable[[Model, pytest.MonkeyPatch], bool]] = {
    "paired_sde": paired_sde,
    "clip_gap": clip_gap,
    "moments": moment_check,
    "naive_vs_paper": naive_vs_paper,
    "heading_var": heading_var,
    "heading_printed": heading_var_printed,
    "table2_chi2": table2_chi2,
    "eq4_terms": eq4_terms,
    "cov_fwd_turn": cov_forward_turn,
}
PLANTED = {
    "wheelbase +20%": Model(World(vehicle=VehicleParams(wheelbase=0.054))),
    "sigma +5%": Model(sigma_factor=1.05),
    "delta +20%": Model(World(vehicle=VehicleParams(delta=0.12))),
    "clipping removed": Model(World(vehicle=VehicleParams(clip_wheels=False))),
    "sensors swapped": Model(swapped=True),
    "h doubled": Model(h=0.1),
    "D2 flipped": Model(d2_flipped=True),
}


#: The pinned table: for each planted error, the checks that must catch it (every other
#: check must pass it). Measured 2026-12-16 and kept: a change is a change of a check.
PINNED: dict[str, set[str]] = {
    "shipped model": set(),
    "wheelbase +20%": {"moments", "heading_var", "heading_printed", "cov_fwd_turn"},
    "sigma +5%": {"paired_sde", "clip_gap", "moments", "heading_var", "heading_printed"},
    "delta +20%": {"paired_sde", "clip_gap", "moments", "naive_vs_paper", "cov_fwd_turn"},
    "clipping removed": {"clip_gap"},
    "sensors swapped": {
        "paired_sde",
        "clip_gap",
        "moments",
        "naive_vs_paper",
        "table2_chi2",
        "cov_fwd_turn",
    },
    "h doubled": {"moments", "heading_var", "heading_printed", "cov_fwd_turn"},
    "D2 flipped": {"eq4_terms", "cov_fwd_turn"},
}


@pytest.fixture(scope="module", params=["numpy", "auto"])
def catches(request):
    """The table of catches with the simulator under test on ``engine`` (numpy, and the
    default, which runs the compiled kernels)."""
    engine = request.param
    mp = pytest.MonkeyPatch()
    table = {"shipped model": {c: fn(Model(engine=engine), mp) for c, fn in CHECKS.items()}}
    for name, model in PLANTED.items():
        table[name] = {c: fn(model.on(engine), mp) for c, fn in CHECKS.items()}
    print(f"\nengine={engine}")
    width = max(map(len, table)) + 2
    print("\n" + "planted error".ljust(width) + "  ".join(c.rjust(14) for c in CHECKS))
    for name, row in table.items():
        cells = ["pass" if row[c] else "CAUGHT" for c in CHECKS]
        print(name.ljust(width) + "  ".join(v.rjust(14) for v in cells))
    return table


def test_the_shipped_model_passes_every_check(catches):
    assert all(catches["shipped model"].values()), catches["shipped model"]


@pytest.mark.parametrize("planted", list(PLANTED))
def test_every_planted_error_is_caught(catches, planted):
    assert not all(catches[planted].values()), f"{planted} passes every check"


def test_the_catch_table_is_the_pinned_one(catches):
    got = {name: {c for c, ok in row.items() if not ok} for name, row in catches.items()}
    assert got == PINNED


@pytest.mark.parametrize("planted", ["wheelbase +20%", "h doubled", "sigma +5%", "D2 flipped"])
def test_the_named_plants_are_caught_by_two_checks(catches, planted):
    assert sum(not ok for ok in catches[planted].values()) >= 2


#: The checks whose reference never calls the code's SDE coefficients
#: (`bvphys.model.sde.vehicle_coefficients`): eq. (5) written out from the paper, and
#: finite differences of F, S and sigma(s).
INDEPENDENT = {"heading_printed", "eq4_terms"}


@pytest.mark.parametrize("planted", ["wheelbase +20%", "h doubled", "sigma +5%", "D2 flipped"])
def test_the_named_plants_are_caught_by_an_independent_reference(catches, planted):
    assert any(not catches[planted][c] for c in INDEPENDENT), catches[planted]


def test_every_check_catches_something(catches):
    for c in CHECKS:
        assert any(not catches[p][c] for p in PLANTED), f"{c} catches no planted error"


def test_the_checks_run_the_paper_noise_form():
    """The checks above run the constant noise form of the paper (MODEL.md)."""
    assert NoiseParams().form == "constant"


@pytest.mark.parametrize("d", [0.03, 0.06, 0.1])
def test_naive_vs_paper_separates_the_calibrated_wheelbase(d):
    """MODEL.md's wheelbase 0.045 passes the Table I check (above); 0.03, 0.06 and 0.1
    fail. With the specification's RMSE (about 0.1) rather than the 0.0976 this code
    once measured, 0.035-0.05 all pass: the paper's Table I pins d to that range, as
    MODEL.md says ("0.04-0.05 nearly as well"), not to 0.045 alone (measured
    2026-12-16: 0.035, 0.04, 0.05 pass; 0.03, 0.06, 0.08, 0.1 fail)."""
    mp = pytest.MonkeyPatch()
    assert not naive_vs_paper(Model(World(vehicle=VehicleParams(wheelbase=d))), mp)

"""The float64 contract (issue 35): every entry of the numeric core casts its inputs to
float64 at the boundary (`bvphys.model.floats.as_float64`), so a float32 or integer input
gives float64 results, bit for bit those of the same values given as float64.

Deterministic (no draws). The inputs are float32 values and small integers: each is
exactly a float64, so "the same values as float64" is well defined and any float32
arithmetic inside (NumPy 2 keeps float32 where every operand is float32 or a Python
scalar) shows as a float32 result or a changed bit. The planted twin at the end removes
the cast from one module and sees the check fail.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from bvphys.analysis.moments import moments
from bvphys.model import floats
from bvphys.model.controllers import LinearController, RBFBatch, RBFController
from bvphys.model.filters import filter_gains, settled_memory
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.sde import vehicle_coefficients
from bvphys.model.sensors import add_noise, sensor_positions, true_readings
from bvphys.model.stimulus import Source, Stimulus
from bvphys.model.world import World

RNG = np.random.default_rng(0)
POSES32 = np.column_stack(
    [RNG.uniform(-3, 3, 7), RNG.uniform(-3, 3, 7), RNG.uniform(-3, 3, 7)]
).astype(np.float32)
READ32 = RNG.uniform(-1, 6, (7, 2)).astype(np.float32)
SIGMA32 = RNG.uniform(0.05, 0.4, 7).astype(np.float32)
STIM = Stimulus((Source(), Source(centre=(1.0, -0.5), A=((1.0, 0.3), (0.3, 2.0)))))
RBF = RBFController.fit_line(11)


def leaves(out: Any) -> list[np.ndarray]:
    if isinstance(out, tuple):
        return [np.asarray(o) for o in out]
    return [np.asarray(out)]


def check(f: Callable[..., Any], *args: Any) -> None:
    """``f(*args)`` is float64 and equal to ``f`` of the same values as float64."""
    wide = [
        a.astype(np.float64) if isinstance(a, np.ndarray) and a.dtype.kind in "fiu" else a
        for a in args
    ]
    got, want = leaves(f(*args)), leaves(f(*wide))
    for g, w in zip(got, want, strict=True):
        assert g.dtype == np.float64, (f, g.dtype)
        np.testing.assert_array_equal(g, w)


ENTRIES: dict[str, Callable[[np.ndarray], None]] = {
    "Stimulus.__call__": lambda p: check(STIM, p[:, :2]),
    "Stimulus.value": lambda p: check(STIM.value, p[:, 0], p[:, 1]),
    "Stimulus.grad": lambda p: check(STIM.grad, p[:, 0], p[:, 1]),
    "Stimulus.hessian": lambda p: check(STIM.hessian, p[:, 0], p[:, 1]),
    "sensor_positions": lambda p: check(
        lambda x, y, t: sensor_positions(x, y, t, 0.1), p[:, 0], p[:, 1], p[:, 2]
    ),
    "true_readings": lambda p: check(lambda q: true_readings(STIM, q, 0.1), p),
    "LinearController.F": lambda p: check(LinearController().F, p),
    "LinearController.dF": lambda p: check(LinearController().dF, p),
    "LinearController.d2F": lambda p: check(LinearController().d2F, p),
    "RBFController.F": lambda p: check(RBF.F, p),
    "RBFController.dF": lambda p: check(RBF.dF, p),
    "RBFController.d2F": lambda p: check(RBF.d2F, p),
    "vehicle_coefficients": lambda p: check(
        lambda q, s: vehicle_coefficients(
            STIM, RBF, VehicleParams(), NoiseParams(form="affine", slope=0.2), s, q
        ),
        p,
        np.abs(p[:, 0]) * np.float32(0.1),
    ),
}


@pytest.mark.parametrize("kind", ["float32", "int"])
@pytest.mark.parametrize("entry", sorted(ENTRIES))
def test_an_entry_computes_in_float64(entry: str, kind: str) -> None:
    poses = POSES32 if kind == "float32" else np.rint(POSES32).astype(np.int64)
    ENTRIES[entry](poses)


def test_noise_and_filters_compute_in_float64() -> None:
    noise = NoiseParams(form="affine", slope=0.3)
    eps = RNG.standard_normal((7, 2))
    s32 = READ32.astype(np.float64)
    check(lambda s: add_noise(s32, s, noise, eps, 0.05), SIGMA32)
    check(lambda t: filter_gains(t, 0.05), np.array([1, 2, 3]))
    check(lambda t: filter_gains(t, 0.05), SIGMA32 * 10)
    gains = filter_gains(np.full(7, 0.5), 0.05)
    check(lambda s: settled_memory(s32, s, noise, eps, gains, 0.05), SIGMA32)


def test_parameters_given_in_float32_are_stored_as_float64() -> None:
    """A source, an RBF and a batch built from float32 values run as the float64 ones."""
    a32 = np.array([[1.0, 0.3], [0.3, 2.0]], dtype=np.float32)
    src = Source(centre=np.array([1.0, -0.5], dtype=np.float32), A=a32)
    wide = Source(centre=(1.0, -0.5), A=a32.astype(np.float64))
    pts = POSES32[:, :2].astype(np.float64)
    np.testing.assert_array_equal(Stimulus((src,))(pts), Stimulus((wide,))(pts))
    assert Stimulus((src,)).params_array().dtype == np.float64
    w32 = (RBF.weights_array + 0.1).astype(np.float32)
    r32 = RBF.with_weights(w32)
    assert r32.weights_array.dtype == np.float64
    s = READ32.astype(np.float64)
    np.testing.assert_array_equal(r32.F(s), RBF.with_weights(w32.astype(np.float64)).F(s))
    batch = RBFBatch.stack(RBF, np.tile(w32, (3, 1)), taus=np.float32([0.3, 0.4, 0.5]))
    assert batch.filter_taus(3) is not None
    assert batch.filter_taus(3).dtype == np.float64


def test_moments_compute_in_float64() -> None:
    world = World()
    start = np.array([-2.8, 1.2, 0.0], dtype=np.float32)
    got = moments(
        world, LinearController(), start, 0.1, 0.5, 0.05, cov0=np.eye(3, dtype=np.float32) * 1e-3
    )
    want = moments(
        world, LinearController(), start.astype(np.float64), 0.1, 0.5, 0.05,
        cov0=np.eye(3) * np.float64(np.float32(1e-3)),
    )  # fmt: skip
    for g, w in zip(got, want, strict=True):
        assert np.asarray(g).dtype == np.float64
        np.testing.assert_array_equal(g, w)


def test_the_contract_check_catches_an_uncast_entry(monkeypatch: pytest.MonkeyPatch) -> None:
    """Planted twin: the field without its cast computes float32 and fails the check."""
    import bvphys.model.stimulus as stimulus

    monkeypatch.setattr(stimulus, "as_float64", np.asarray)
    with pytest.raises(AssertionError):
        ENTRIES["Stimulus.value"](POSES32)
    assert floats.as_float64(POSES32).dtype == np.float64


@pytest.mark.parametrize("engine", ["numpy", "compiled"])
@pytest.mark.parametrize("backend", ["kinematic", "sde"])
def test_a_run_from_float32_starts_is_the_float64_run(backend: str, engine: str) -> None:
    """`simulate` casts its starts and noise intensities: the same run bit for bit."""
    from bvphys.sim.rollout import simulate

    kw = dict(backend=backend, engine=engine, record=True)
    got = simulate(World(), RBF, POSES32, 1.0, 0.05, 3, sigma=SIGMA32, **kw)
    want = simulate(
        World(),
        RBF,
        POSES32.astype(np.float64),
        1.0,
        0.05,
        3,
        sigma=SIGMA32.astype(np.float64),
        **kw,
    )
    assert got.poses.dtype == np.float64
    np.testing.assert_array_equal(got.poses, want.poses)
    np.testing.assert_array_equal(got.readings, want.readings)

"""Which code runs (issue 35): ``engine="numpy"`` executes the numpy loop and nothing
compiled, ``engine="compiled"`` (and ``auto``, where the kernels apply) the kernels.

Counters wrap the entry points of each path (the numpy loop's block, the numpy step
noise; the block kernels, the compiled step noise, the compiled actors' factories: the
seeker's, the recurrent vehicle's), so no equivalence argument needs to assume which
path a test compared. Deterministic.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
import pytest

import bvphys.kernels as kernels
import bvphys.kernels.noise as knoise
import bvphys.kernels.twins as twins
import bvphys.sim.loop as loop
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.filters import SensorFilter
from bvphys.model.params import VehicleParams
from bvphys.model.recurrent import RecurrentController
from bvphys.model.seeker import BayesSeeker
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from bvphys.sim.state import SimState


@pytest.fixture
def calls(monkeypatch: pytest.MonkeyPatch) -> Counter[str]:
    """Counts of the calls of each path's entry points during a test."""
    seen: Counter[str] = Counter()

    def spy(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any, **kwargs: Any) -> Any:
            seen[name] += 1
            return fn(*args, **kwargs)

        return call

    monkeypatch.setattr(loop, "block", spy("numpy loop", loop.block))
    monkeypatch.setattr(SimState, "normals", spy("numpy noise", SimState.normals))
    monkeypatch.setattr(kernels, "run_block", spy("block kernels", kernels.run_block))
    monkeypatch.setattr(knoise, "step_normals", spy("compiled noise", knoise.step_normals))
    for cls, make in list(twins.ACTORS.items()):
        monkeypatch.setitem(twins.ACTORS, cls, spy("compiled actor", make))
    return seen


def _run(ctrl: Any, engine: str, backend: str = "kinematic", world: World | None = None) -> Any:
    p0 = np.tile([-2.8, 1.2, 0.0], (8, 1))
    return simulate(
        world or World(), ctrl, p0, 1.0, 0.05, np.random.default_rng(0),
        backend=backend, sigma=0.05, engine=engine,
    )  # fmt: skip


LINE = LinearController()
RBF = RBFController.fit_line()
FILTERED = LinearController(a=0.5, filter=SensorFilter(0.5))


@pytest.mark.parametrize("backend", ["kinematic", "sde"])
@pytest.mark.parametrize("ctrl", [LINE, RBF, FILTERED], ids=["line", "rbf", "filtered"])
def test_the_numpy_engine_runs_numpy_alone(calls: Counter[str], ctrl: Any, backend: str) -> None:
    _run(ctrl, "numpy", backend)
    assert calls["numpy loop"] > 0 and calls["numpy noise"] > 0
    assert calls["block kernels"] == calls["compiled noise"] == calls["compiled actor"] == 0


@pytest.mark.parametrize("engine", ["compiled", "auto"])
@pytest.mark.parametrize("backend", ["kinematic", "sde"])
@pytest.mark.parametrize("ctrl", [LINE, RBF, FILTERED], ids=["line", "rbf", "filtered"])
def test_the_compiled_engine_runs_the_kernels(
    calls: Counter[str], ctrl: Any, backend: str, engine: str
) -> None:
    """The whole run in the block kernels: the numpy loop never steps (a settled
    filter's start is drawn outside the step noise, so no numpy noise either)."""
    _run(ctrl, engine, backend)
    assert calls["block kernels"] > 0
    assert calls["numpy loop"] == 0 and calls["numpy noise"] == 0


def test_the_seeker_runs_its_compiled_update_only_when_asked(calls: Counter[str]) -> None:
    world = World(vehicle=VehicleParams(v_max=4.0))
    seeker = BayesSeeker.for_world(world, grid=9)
    _run(seeker, "numpy", world=world)
    assert calls["compiled actor"] == calls["compiled noise"] == 0 and calls["numpy noise"] > 0
    calls.clear()
    _run(seeker, "compiled", world=world)
    assert calls["compiled actor"] == 1 and calls["compiled noise"] > 0
    assert calls["numpy noise"] == 0  # the numpy loop, with the compiled twins in it


@pytest.mark.parametrize("rows", [False, True], ids=["one network", "a row each"])
def test_the_recurrent_vehicle_runs_its_compiled_step_only_when_asked(
    calls: Counter[str], rows: bool
) -> None:
    world = World(vehicle=VehicleParams(v_max=4.0))
    ctrl: Any = RecurrentController.for_world(world, hidden=4, feedback=True)
    if rows:
        ctrl = ctrl.stack(np.tile(ctrl.theta, (2, 1)), 4)
    _run(ctrl, "numpy", world=world)
    assert calls["compiled actor"] == calls["compiled noise"] == 0 and calls["numpy noise"] > 0
    for engine in ("compiled", "auto"):
        calls.clear()
        _run(ctrl, engine, world=world)
        assert calls["compiled actor"] == 1 and calls["compiled noise"] > 0
        assert calls["numpy noise"] == 0 and calls["block kernels"] == 0


# -- one compiled type per kernel -------------------------------------------------------
def _typeof(a: Any) -> Any:
    import numba

    return numba.typeof(a)


CANONICAL = np.zeros(4)
SIGMAS = {
    "scalar": 0.05,
    "list": [0.05, 0.06, 0.07, 0.08],
    "read-only": np.linspace(0.05, 0.08, 4),
    "broadcast view": np.broadcast_to(np.float64(0.05), (4,)),
    "float32": np.linspace(0.05, 0.08, 4, dtype=np.float32),
    "strided": np.linspace(0.05, 0.08, 8)[::2],
}
SIGMAS["read-only"].flags.writeable = False


@pytest.mark.parametrize("sigma", list(SIGMAS), ids=list(SIGMAS))
def test_every_sigma_reaches_the_kernels_as_one_type(sigma: str) -> None:
    """Numba compiles a kernel once per argument type, and read-only is part of the
    type: a read-only sigma once compiled the SIMD kernels a second time (two minutes
    in a fresh clone). Whatever the caller's sigma, the plan's arrays have one type."""
    from bvphys.sim.rollout import _sigma_array

    sig = _sigma_array(SIGMAS[sigma], World().noise, 4)
    p = kernels.plan("kinematic", World(), RBF, sig, 0.05, False, gains=np.full(4, 0.5))
    assert _typeof(p.sigma) == _typeof(CANONICAL)
    assert _typeof(p.gains) == _typeof(CANONICAL)
    assert _typeof(p.noise_columns(np.arange(4)[::-1], 4)) == _typeof(np.zeros(4, np.uint64))
    raw = kernels.plan("kinematic", World(), RBF, np.asarray(SIGMAS["read-only"]), 0.05, False)
    assert _typeof(raw.sigma) == _typeof(CANONICAL)  # the plan owns its arrays itself


def test_the_type_check_can_fail() -> None:
    """Twin of the test above: a read-only or strided array is another numba type."""
    assert _typeof(SIGMAS["read-only"]) != _typeof(CANONICAL)
    assert _typeof(SIGMAS["broadcast view"]) != _typeof(CANONICAL)
    assert _typeof(SIGMAS["strided"]) != _typeof(CANONICAL)


@pytest.mark.skipif(bool(numba.config.DISABLE_JIT), reason="NUMBA_DISABLE_JIT: nothing is compiled")
def test_a_run_compiles_the_simd_kernel_for_one_type_only() -> None:
    """After runs with a scalar and a read-only per-vehicle sigma, every signature the
    serial SIMD kernel holds in this process has the writable, contiguous sigma."""
    from bvphys.kernels import simd

    p0 = np.tile([-2.8, 1.2, 0.0], (4, 1))
    for sigma in (0.05, SIGMAS["read-only"]):
        simulate(World(), RBF, p0, 0.2, 0.05, 0, sigma=sigma, record=False, engine="compiled")
    assert simd.block_serial.signatures
    for signature in simd.block_serial.signatures:
        assert signature[0][5] == _typeof(CANONICAL), signature[0][5]

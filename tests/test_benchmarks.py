"""The benchmark scripts still run against the current API (they are not run by CI in
full: their figures take minutes). Every script imports; the physics one, whose
``PhysicsBatch.step`` went away in the one-state refactor unnoticed, runs its smallest
case; the kinematic one times two short steps."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path
from types import ModuleType

import pytest

from bvphys.model.controllers import LinearController

BENCH_DIR = Path(__file__).parent.parent / "benchmarks"
BENCHMARKS = sorted(BENCH_DIR.glob("bench_*.py"))


def _load(path: Path) -> ModuleType:
    """Import a script by path; the environment variables it sets for itself (thread
    counts) are put back, so the tests after it run as before."""
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    saved = dict(os.environ)
    try:
        spec.loader.exec_module(module)
    finally:
        os.environ.clear()
        os.environ.update(saved)
    return module


@pytest.mark.parametrize("path", BENCHMARKS, ids=lambda p: p.stem)
def test_every_benchmark_imports_and_has_a_main(path: Path) -> None:
    assert callable(_load(path).main)


def test_the_physics_and_kinematic_rates_run() -> None:
    physics = _load(BENCH_DIR / "bench_physics.py")
    assert physics.batched_rate(20, 2) > 0
    assert physics.plain_rate(5, 1) > 0
    kinematic = _load(BENCH_DIR / "bench_kinematic.py")
    assert kinematic.rate("kinematic", LinearController(), 50, 2) > 0

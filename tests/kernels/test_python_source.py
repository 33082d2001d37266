"""The kernels' Python source, run as Python (``NUMBA_DISABLE_JIT=1``), against the numpy
reference (issue 35).

Mutation testing reaches the compiled kernels only through their Python source: mutmut
rewrites each function into a trampoline, which numba cannot compile, so the kernels'
mutants run with compilation off (``.ci/mutation``). That needs the source to run as
Python and compute what the compiled code computes: the two llvmlite bitcasts have
Python twins there (`bvphys.kernels.vecmath`), numba's wrapping int64 arithmetic is
masked, and no kernel evaluates an ``exp`` that overflows and is then unused (numba
gives inf, Python raises). This test keeps that true: in a fresh process with
compilation off, the SIMD kernels (one source, unrecorded), the scalar kernels (two
sources, recorded, a filtered RBF), the sde backend, the seeker's compiled update and
the recurrent vehicle's compiled step each equal ``engine="numpy"`` at 1e-9 in every
pose over 20 steps (the same allowance as the compiled kernels: rounding in a few ulp
per step, ``test_kernels.py``); the planted twin (the reference run with another
seed) must differ, so the comparison can fail.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

SCRIPT = r"""
import json, sys
import numba
import numpy as np
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.filters import SensorFilter
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.recurrent import RecurrentController
from bvphys.model.seeker import BayesSeeker
from bvphys.model.stimulus import Source, Stimulus
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

assert numba.config.DISABLE_JIT
other = int(sys.argv[1])
rbf = RBFController.fit_line(16)
rbf = rbf.with_weights(rbf.weights_array + np.linspace(-0.2, 0.3, 16))
two = World(
    stimulus=Stimulus((Source(), Source(centre=(1.0, -0.5), A=((1.0, 0.3), (0.3, 2.0))))),
    noise=NoiseParams(form="affine", offset=1.0, slope=0.3),
)
cases = {
    "simd kinematic": (World(), rbf, "kinematic", False),
    "simd sde": (World(), LinearController(), "sde", False),
    "scalar two sources": (two, rbf, "kinematic", True),
    "filtered": (
        World(),
        RBFController(rbf.centres, rbf.width, rbf.weights, filter=SensorFilter(0.6)),
        "kinematic",
        True,
    ),
    "seeker": (World(vehicle=VehicleParams(v_max=4.0)), None, "kinematic", True),
    "recurrent": (World(vehicle=VehicleParams(v_max=4.0)), "recurrent", "kinematic", True),
}
out = {}
rng = np.random.default_rng(3)
p0 = np.column_stack([rng.uniform(-3, 0, 9), rng.uniform(-1, 1, 9), rng.uniform(-3, 3, 9)])
for name, (world, ctrl, backend, record) in cases.items():
    if ctrl is None:
        ctrl = BayesSeeker.for_world(world, grid=9)
    if ctrl == "recurrent":
        ctrl = RecurrentController.for_world(world, hidden=6, feedback=True)
        ctrl = ctrl.with_theta(ctrl.theta + np.linspace(-0.4, 0.4, ctrl.theta.size))
    kw = dict(backend=backend, sigma=0.1, record=record)
    a = simulate(world, ctrl, p0, 1.0, 0.05, 5 + other, engine="numpy", **kw)
    f = simulate(world, ctrl, p0, 1.0, 0.05, 5, engine="compiled", **kw)
    out[name] = float(np.abs(f.state.poses - a.state.poses).max())
print(json.dumps(out))
"""


def run_python_source(other: int) -> dict[str, float]:
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(other)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    result: dict[str, float] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def test_the_kernels_python_source_runs_as_the_reference() -> None:
    errors = run_python_source(0)
    assert len(errors) == 6
    assert max(errors.values()) <= 1e-9, errors


@pytest.mark.slow
def test_the_python_source_check_can_fail() -> None:
    """Planted twin: the reference on other draws is far from the kernels' run."""
    errors = run_python_source(1)
    assert min(errors.values()) > 1e-3, errors

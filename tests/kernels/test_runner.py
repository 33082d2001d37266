"""The kernels' host code by hand (`bvphys.kernels.runner`, issue 35): what `supported`
admits, what `plan` packs (the SIMD kernels' parameter vector, the split step of a
filtered sde run, its refusals), the noise columns' cache, the thread count and the
filtered block's refusal. The numbers the kernels compute from these are held to the
numpy reference by the kernel tests; here each host decision is checked on its own, so
that a mutant of it is not left to a closed loop that may not reach it. Deterministic."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

import bvphys.kernels as kernels
from bvphys.kernels.runner import _kernel_threads
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.filters import SensorFilter
from bvphys.model.params import NoiseParams, VehicleParams
from bvphys.model.seeker import BayesSeeker
from bvphys.model.stimulus import Source, Stimulus
from bvphys.model.world import World

LINE = LinearController()
RBF = RBFController.fit_line()
FILTERED = LinearController(a=0.5, filter=SensorFilter(0.5))
TWO = World(stimulus=Stimulus((Source(), Source(centre=(1.0, 0.5)))))
SIG = np.full(4, 0.05)


def test_supported_admits_the_kernels_controllers_in_their_worlds() -> None:
    assert kernels.supported(LINE, World()) and kernels.supported(RBF, World())
    assert kernels.supported(LINE, TWO)  # unfiltered: the scalar kernels take K sources
    assert kernels.supported(FILTERED, World())  # filtered: the SIMD kernels, one source
    assert not kernels.supported(FILTERED, TWO)
    assert not kernels.supported(LINE, TWO, filtered=True)  # the argument overrides
    assert kernels.supported(FILTERED, TWO, filtered=False)
    uneven = RBFController((0.0, 0.5, 2.0, 4.0), 1.0, (4.0, 3.0, 1.0, -1.0))
    assert not kernels.supported(uneven, World())  # no compiled form


def test_supported_sends_bodies_the_kernels_cannot_clip_to_numpy() -> None:
    world = World()
    assert not kernels.supported(BayesSeeker.for_world(world, grid=5), world)
    assert not kernels.supported(LINE, World(vehicle=VehicleParams(clip_wheels=False)))
    assert not kernels.supported(LINE, World(vehicle=VehicleParams(v_max=4.0)))


def test_the_plan_packs_the_simd_parameters_in_their_order() -> None:
    world = World(
        vehicle=VehicleParams(delta=0.12, wheelbase=0.05),
        noise=NoiseParams(form="affine", offset=0.7, slope=0.2),
    )
    h = 0.04
    p = kernels.plan("kinematic", world, RBF, SIG, h, True, threads=3, moving_only=False)
    want = [0.7, 0.2, 0.12, 0.05, h, math.sqrt(h), 1.0 / math.sqrt(h), 0.0]
    np.testing.assert_array_equal(p.par, want)
    assert (p.nc0, p.nc1, p.delta, p.d, p.h) == (0.7, 0.2, 0.12, 0.05, h)
    assert (p.terminate, p.moving_only, p.threads, p.sde) == (True, False, 3, False)
    assert p.vectorised and p.gains is None
    np.testing.assert_array_equal(p.sigma, SIG)
    np.testing.assert_array_equal(p.st, world.stimulus.params_array())


def test_a_filtered_sde_plan_is_the_split_step() -> None:
    """A filtered sde run is the kinematic update with F(q) itself (wheel floor -inf),
    not the sde kernels; an unfiltered one is the sde kernels with the floor 0."""
    gains = np.full(4, 0.5)
    split = kernels.plan("sde", World(), FILTERED, SIG, 0.05, False, gains=gains)
    assert not split.sde and split.par[7] == -math.inf
    np.testing.assert_array_equal(split.gains, gains)
    plain = kernels.plan("sde", World(), LINE, SIG, 0.05, False)
    assert plain.sde and plain.par[7] == 0.0
    kin = kernels.plan("kinematic", World(), FILTERED, SIG, 0.05, False, gains=gains)
    assert not kin.sde and kin.par[7] == 0.0


def test_several_sources_take_the_scalar_kernels() -> None:
    p = kernels.plan("kinematic", TWO, LINE, SIG, 0.05, False)
    assert p.poly is None and not p.vectorised and not p.short
    assert p.st.shape == (2, 7)


def test_the_plan_refuses_what_the_kernels_would_get_wrong() -> None:
    uneven = RBFController((0.0, 0.5, 2.0, 4.0), 1.0, (4.0, 3.0, 1.0, -1.0))
    with pytest.raises(ValueError, match="^controller not supported by the compiled kernels$"):
        kernels.plan("kinematic", World(), uneven, SIG, 0.05, False)
    with pytest.raises(
        ValueError, match=r"^filtered controllers run in the SIMD kernels only \(one source\)$"
    ):
        kernels.plan("kinematic", TWO, FILTERED, SIG, 0.05, False, gains=np.full(4, 0.5))


def test_noise_columns_are_each_vehicles_own_unless_given_and_follow_their_argument() -> None:
    p = kernels.plan("kinematic", World(), LINE, SIG, 0.05, False)
    own = p.noise_columns(None, 4)
    assert own.dtype == np.uint64 and own.tolist() == [0, 1, 2, 3]
    assert p.noise_columns(None, 4) is own  # cached while the key holds
    assert p.noise_columns(np.array([3, 3, 0, 1]), 4).tolist() == [3, 3, 0, 1]
    assert p.noise_columns(np.array([2, 2, 2, 2]), 4).tolist() == [2, 2, 2, 2]  # new columns
    assert p.noise_columns(None, 6).tolist() == list(range(6))  # a new batch size
    assert p.noise_columns(None, 4).tolist() == [0, 1, 2, 3]


def test_the_thread_count_is_at_least_one_and_at_most_numbas() -> None:
    top = int(numba.config.NUMBA_NUM_THREADS)
    assert _kernel_threads(0) == 1 and _kernel_threads(-2) == 1 and _kernel_threads(1) == 1
    assert _kernel_threads(top + 7) == top
    if top >= 2:
        numba.set_num_threads(1)
        assert _kernel_threads(2) == 2 and numba.get_num_threads() == 2  # and set


def test_a_filtered_block_needs_its_filter_state() -> None:
    p = kernels.plan("kinematic", World(), FILTERED, SIG, 0.05, False, gains=np.full(4, 0.5))
    state = kernels.BlockState(np.zeros((4, 3)), np.ones(4, bool), np.zeros(4, bool), np.zeros(4))
    draws = kernels.Noise(np.zeros(2, np.uint32), 0, 1)
    with pytest.raises(ValueError, match="^a filtered plan needs the filter state$"):
        kernels.run_block(p, state, draws)

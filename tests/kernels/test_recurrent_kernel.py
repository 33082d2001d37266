"""The recurrent vehicle's compiled step against its numpy reference (issue 36), at
1e-9.

The twin computes the reference's terms with its sums over units in another order, so
one step agrees to a few ulp of the values' size (checked at 1e-12 over drawn networks,
memories and readings), and a closed loop of 3 s to rounding grown by the roaming
dynamics (checked at 1e-9, the numpy step noise in both runs so that only the step
differs). Deterministic: Hypothesis draws its examples derandomized (no database), so
there is no false-alarm rate to state. Planted twins: a network with one weight moved
by 1e-6 is far from the reference's step, and the kernels' carry of the last turn
negated in a copy of the source (``test_planted_kernels.py``, slow) fails these tests.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bvphys.analysis.evaluate import TABLE2_START
from bvphys.errors import BvphysError
from bvphys.kernels.recurrent import CHUNK, CompiledRecurrent, offsets
from bvphys.kernels.twins import actor_twin
from bvphys.model.params import VehicleParams
from bvphys.model.recurrent import RecurrentBatch, RecurrentController, layout, theta_size
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

#: 200 examples; a tenth when the kernels run as Python (the kernel mutation pass)
STEP = settings(
    max_examples=20 if os.environ.get("NUMBA_DISABLE_JIT") == "1" else 200,
    derandomize=True,
    database=None,
    deadline=None,
)


def _network(rng: np.random.Generator, hidden: int, odd: int, fb: bool, v_max: Any) -> Any:
    base = RecurrentController(hidden, odd, feedback=fb, v_max=v_max)
    return base.with_theta(base.theta + rng.normal(0.0, 0.7, theta_size(hidden, odd, fb)))


def _memory(rng: np.random.Generator, ctrl: Any, b: int) -> Any:
    state = ctrl.init(np.zeros((b, 2)), 0.05)
    c = rng.uniform(-1.0, 5.0, (b, 2)) if getattr(ctrl, "base", ctrl).feedback else None
    return type(state)(rng.normal(0, 0.6, state.e.shape), rng.normal(0, 3, state.q.shape), c)


@given(
    hidden=st.integers(1, 20),
    odd=st.integers(1, 4),
    fb=st.booleans(),
    rows=st.booleans(),
    top=st.sampled_from([4.0, 2.5, None]),
    b=st.integers(1, 2 * CHUNK + 3),
    seed=st.integers(0, 2**32 - 1),
)
@STEP
def test_one_compiled_step_is_the_references(
    hidden: int, odd: int, fb: bool, rows: bool, top: Any, b: int, seed: int
) -> None:
    """Any size (both sides of the four-unit passes, more than one chunk), with and
    without feedback, one network or a row each, any top speed: commands and the new
    memory within 1e-12 of the reference's scale."""
    rng = np.random.default_rng(seed)
    ctrl = _network(rng, hidden, odd, fb, top)
    if rows:
        thetas = ctrl.theta + rng.normal(0, 0.3, (b, ctrl.theta.size))
        ctrl = ctrl.stack(thetas, 1)
    state = _memory(rng, ctrl, b)
    s = rng.uniform(-0.5, 4.5, (b, 2))
    ref_cmd, ref = ctrl.act(state, s, 0.05)
    cmd, out = CompiledRecurrent(ctrl).act(state, s, 0.05)
    for got, want in ((cmd, ref_cmd), (out.e, ref.e), (out.q, ref.q)):
        assert got.shape == want.shape
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * max(1.0, np.abs(want).max()))
    assert (out.c is None) == (ref.c is None)
    if fb:
        np.testing.assert_allclose(out.c, ref.c, rtol=0, atol=1e-12 * max(1.0, np.abs(ref.c).max()))


def test_the_step_check_can_fail() -> None:
    """Planted twin: one weight moved by 1e-6 (in every block in turn) moves the step by
    far more than the check's 1e-12."""
    rng = np.random.default_rng(4)
    ctrl = _network(rng, 6, 2, True, 4.0)
    state, s = _memory(rng, ctrl, 40), rng.uniform(0, 4, (40, 2))
    ref_cmd, ref = ctrl.act(state, s, 0.05)
    at = 0
    for _name, shape in layout(6, 2, True):
        theta = ctrl.theta.copy()
        theta[at] += 1e-6
        at += int(np.prod(shape))
        cmd, out = CompiledRecurrent(ctrl.with_theta(theta)).act(state, s, 0.05)
        moved = max(np.abs(cmd - ref_cmd).max(), np.abs(out.e - ref.e).max())
        moved = max(moved, np.abs(out.q - ref.q).max(), np.abs(out.c - ref.c).max())
        assert moved > 1e-11, _name


def test_the_offsets_are_the_layouts() -> None:
    """Each block's start as `layout` orders them (the feedback's two blocks at the end,
    pointing past the vector without feedback)."""
    for fb in (False, True):
        at = offsets(5, 3, fb)
        ends = np.cumsum([0] + [int(np.prod(s)) for _, s in layout(5, 3, fb)])
        assert list(at[: len(ends) - 1]) == list(ends[:-1])
        if not fb:
            assert list(at[-2:]) == [theta_size(5, 3), theta_size(5, 3)]


def test_the_compiled_step_leaves_the_memory_it_was_handed() -> None:
    """A fresh memory each step: the loop may keep any earlier state."""
    rng = np.random.default_rng(5)
    ctrl = _network(rng, 8, 2, True, 4.0)
    state = _memory(rng, ctrl, 30)
    copies = [a.copy() for a in (state.e, state.q, state.c)]
    CompiledRecurrent(ctrl).act(state, rng.uniform(0, 4, (30, 2)), 0.05)
    for a, b in zip((state.e, state.q, state.c), copies, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_batch_twin_refuses_another_number_of_vehicles() -> None:
    ctrl = RecurrentController(4, 2).stack(np.zeros((3, theta_size(4, 2))), 2)
    twin = CompiledRecurrent(ctrl)
    with pytest.raises(BvphysError, match="a recurrent batch of 6 rows got 5 vehicles"):
        twin.act(ctrl.base.init(np.zeros((5, 2)), 0.05), np.zeros((5, 2)), 0.05)


def test_both_classes_have_the_twin() -> None:
    ctrl = RecurrentController()
    assert isinstance(actor_twin(ctrl), CompiledRecurrent)
    batch = ctrl.stack(np.zeros((2, ctrl.theta.size)), 3)
    assert isinstance(batch, RecurrentBatch) and isinstance(actor_twin(batch), CompiledRecurrent)


@pytest.mark.parametrize("fb", [False, True], ids=["plain", "feedback"])
@pytest.mark.parametrize("rows", [False, True], ids=["one network", "a row each"])
@pytest.mark.parametrize("top", [4.0, None], ids=["v_max 4", "no v_max"])
@pytest.mark.parametrize("planted", [False, True], ids=["twin", "planted"])
def test_compiled_recurrent_runs_as_numpy(
    fb: bool, rows: bool, top: Any, planted: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The closed loop (kinematic body, 3 s of 0.05, sigma 0.2, terminate on) on the
    compiled and the numpy engine, the numpy step noise in both: every pose and wheel
    within 1e-9. Planted: the compiled run's network with its first turn gain moved by
    1e-6 (the smallest error resolved: a turn rate off by 1e-6 q)."""
    import bvphys.sim.backends as be

    monkeypatch.setattr(
        be, "step_noise", lambda spec, state, nb: state.normals(nb, spec.noise_index)
    )
    rng = np.random.default_rng(11)
    world = World(vehicle=VehicleParams(v_max=top))
    ctrl = RecurrentController.for_world(world, hidden=7, odd=2, feedback=fb)
    ctrl = ctrl.with_theta(ctrl.theta + rng.normal(0, 0.15, ctrl.theta.size))
    kk = int(offsets(7, 2, fb)[15])  # the first turn gain's bias
    moved = ctrl.with_theta(ctrl.theta + 1e-6 * (np.arange(ctrl.theta.size) == kk))
    start = np.tile(TABLE2_START, (24, 1)) + rng.normal(0, 0.3, (24, 3))
    if rows:
        thetas = ctrl.theta + rng.normal(0, 0.05, (6, ctrl.theta.size))
        ctrl, moved = ctrl.stack(thetas, 4), moved.stack(thetas + (moved.theta - ctrl.theta), 4)
    kw = dict(sigma=0.2, record=True, terminate=True)
    ref = simulate(world, ctrl, start, 3.0, 0.05, np.random.default_rng(7), engine="numpy", **kw)
    twin = moved if planted else ctrl
    out = simulate(world, twin, start, 3.0, 0.05, np.random.default_rng(7), engine="compiled", **kw)
    err = np.nanmax(np.abs(out.poses - ref.poses))
    if planted:
        assert err > 1e-8  # ten times the allowance
    else:
        assert err <= 1e-9
        np.testing.assert_array_equal(out.alive, ref.alive)
        np.testing.assert_allclose(out.wheel_speeds, ref.wheel_speeds, rtol=0, atol=1e-9)

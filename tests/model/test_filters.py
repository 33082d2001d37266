"""The first-order low-pass sensor filter: gain, stationary noise, settled and raw starts."""

import math

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.model.controllers import LinearController
from bvphys.model.filters import SensorFilter, filter_of, filter_update
from bvphys.model.params import NoiseParams
from bvphys.model.protocol import Start

H = 0.05
SIGMA = 0.1
N = 20_000
#: false-alarm rate of the statistical checks: 4 standard errors (two-sided p ~ 6e-5)
Z = 4.0


def run_filter(f: SensorFilter, steps: int, seed: int) -> np.ndarray:
    """Filtered readings ``(steps + 1, N, 2)`` of N sensors at a constant true reading 2."""
    rng = np.random.default_rng(seed)
    noise = NoiseParams()
    s_true = np.full((N, 2), 2.0)
    scale = SIGMA / math.sqrt(H)
    raw = s_true + scale * rng.standard_normal((N, 2))
    # through the controller protocol, as every backend drives it
    ctrl = LinearController(filter=f)
    settle = lambda: rng.standard_normal((N, 2))  # noqa: E731
    start = Start(raw, s_true, np.zeros((N, 3)), np.full(N, SIGMA), noise, H, settle)
    mem = ctrl.init_start(start)
    if f.start == "raw":  # no reading yet: the first one is taken as it is
        assert np.all(np.isnan(mem.values))
        _, mem = ctrl.act(mem, raw, H)
    out = [mem.values]
    for _ in range(steps):
        raw = s_true + scale * rng.standard_normal((N, 2))
        _, mem = ctrl.act(mem, raw, H)
        out.append(mem.values)
    return np.array(out)


def sd_agrees(sample: np.ndarray, sd: float) -> bool:
    """The sample's standard deviation equals ``sd`` within Z standard errors; the SE of a
    Gaussian sample's sd is ``sd / sqrt(2 (n - 1))``."""
    n = sample.size
    return abs(sample.std(ddof=1) - sd) <= Z * sd / math.sqrt(2 * (n - 1))


def test_gain_and_no_filter_below_the_step():
    assert SensorFilter(0.5).gain(H) == pytest.approx(0.1)
    assert SensorFilter(0.01).gain(H) == 1.0  # tau <= h: the reading itself
    assert SensorFilter(0.01).stationary_scale(H) == 1.0


def test_settled_start_has_the_stationary_noise_from_the_first_step():
    """Seed 1. The AR(1) stationary sd sigma sqrt(K / ((2 - K) h)) (0.1026 for tau 0.5 s)
    holds at step 0 (settled start) and still at step 40: the start is stationary."""
    f = SensorFilter(0.5)
    k = f.gain(H)
    sd = SIGMA * math.sqrt(k / ((2 - k) * H))
    out = run_filter(f, 40, seed=1)
    assert sd_agrees(out[0] - 2.0, sd) and sd_agrees(out[40] - 2.0, sd)


def test_planted_raw_start_fails_the_stationary_check():
    """Twin of the test above (seed 1): started from one raw reading the filter carries
    that reading's full noise sigma / sqrt(h) = 0.447, so the stationary check fails."""
    out = run_filter(SensorFilter(0.5, start="raw"), 40, seed=1)
    k = 0.1
    sd = SIGMA * math.sqrt(k / ((2 - k) * H))
    assert not sd_agrees(out[0] - 2.0, sd)
    assert sd_agrees(out[0] - 2.0, SIGMA / math.sqrt(H))  # it is the raw reading's noise
    assert sd_agrees(out[40] - 2.0, sd)  # 40 steps = 4 tau later it has settled


def test_the_update_is_the_first_order_recursion():
    prev, s = np.array([[1.0, 2.0], [np.nan, np.nan]]), np.array([[3.0, 0.0], [5.0, 6.0]])
    k = np.array([SensorFilter(0.25).gain(H), 0.2])
    out = filter_update(prev, s, k)
    np.testing.assert_allclose(out[0], prev[0] + 0.2 * (s[0] - prev[0]), rtol=1e-15)
    np.testing.assert_array_equal(out[1], s[1])  # no reading yet (raw start): the reading
    np.testing.assert_array_equal(filter_update(prev[:1], s[:1], np.ones(1)), s[:1])  # K = 1


@pytest.mark.parametrize("tau", [-0.5, 0.0, float("nan"), float("inf"), "0.8", True, 1e9])
def test_bad_tau_is_refused(tau):
    with pytest.raises(BvphysError, match="tau"):
        SensorFilter(tau)


def test_bad_start_names_the_choices():
    with pytest.raises(BvphysError, match="settled, raw"):
        SensorFilter(0.5, start="cold")


def test_filter_of_zero_or_none_is_no_filter():
    assert filter_of(None) is None and filter_of(0) is None and filter_of(0.0) is None
    assert filter_of(0.5) == SensorFilter(0.5)
    with pytest.raises(BvphysError):
        filter_of(-1.0)


def test_tau_bounds_and_the_start_are_kept_exactly():
    """The largest tau accepted is MAX_TAU itself; ``filter_of`` passes the start on; the
    stationary scale is sqrt(K / (2 - K)) (K = 1/2: sqrt(1/3); K = 1: 1)."""
    from bvphys.model.filters import MAX_TAU

    assert SensorFilter(MAX_TAU).tau == MAX_TAU
    with pytest.raises(BvphysError, match="<= 10000 seconds"):
        SensorFilter(MAX_TAU * (1 + 1e-12))
    assert filter_of(0.8, "raw") == SensorFilter(0.8, "raw")
    assert filter_of(0.8) == SensorFilter(0.8, "settled")
    assert SensorFilter(2 * H).stationary_scale(H) == pytest.approx(math.sqrt(1 / 3), rel=1e-15)
    assert SensorFilter(H).stationary_scale(H) == 1.0


@pytest.mark.parametrize(
    "taus",
    [
        np.array([[0.8]]),
        np.array([0.8, np.nan]),
        np.array([0.8, np.inf]),
        np.array([0.8, 0.0]),
        np.array([-0.1, 0.8]),
    ],
)
def test_bad_time_constants_are_refused_with_the_line(taus):
    from bvphys.model.filters import filter_gains

    with pytest.raises(
        BvphysError, match=r"^filter time constants must be a \(B,\) array of numbers > 0$"
    ):
        filter_gains(taus, H)


def test_the_gain_is_h_over_tau_capped_at_one():
    from bvphys.model.filters import filter_gains

    np.testing.assert_array_equal(filter_gains([0.5, 0.05, 0.01, 1e-300], H), [0.1, 1, 1, 1])


def test_a_batch_with_time_constants_filters_and_keeps_its_start():
    from bvphys.model.controllers import RBFBatch, RBFController
    from bvphys.model.filters import has_filter

    base = RBFController.fit_line()
    w = np.tile(base.weights_array, (3, 1))
    assert not has_filter(RBFBatch.stack(base, w))
    assert has_filter(RBFBatch.stack(base, w, np.array([0.5, 0.8, 1.0])))
    raw = RBFController(base.centres, base.width, base.weights, filter=SensorFilter(0.8, "raw"))
    batch = RBFBatch.stack(raw, w)
    assert has_filter(batch) and batch.filter_start == "raw"
    np.testing.assert_array_equal(batch.filter_taus(3), [0.8, 0.8, 0.8])
    assert RBFBatch.stack(base, w, np.ones(3)).filter_start == "settled"
    with pytest.raises(BvphysError, match=r"^batch weights must be \(B, 11\), got \(3, 10\)$"):
        RBFBatch.stack(base, w[:, :10])
    with pytest.raises(BvphysError, match=r"^batch weights must be \(B, 11\), got \(11,\)$"):
        RBFBatch.stack(base, w[0])


def test_a_raw_start_is_written_in_the_controllers_json():
    assert LinearController(filter=SensorFilter(0.8)).to_json()["filter"] == {"tau": 0.8}
    assert LinearController(filter=SensorFilter(0.8, "raw")).to_json()["filter"] == {
        "tau": 0.8,
        "start": "raw",
    }


def test_any_object_without_a_filter_has_none():
    from bvphys.model.filters import has_filter

    assert not has_filter(object()) and not has_filter(LinearController())
    assert has_filter(LinearController(filter=SensorFilter(0.8)))

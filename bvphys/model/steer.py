"""Decoupled speed and steering on filtered readings: the ladder's third and fourth rungs.

MODEL.md ("Decoupled speed and steering"): the controller forms the mean and the
difference of its filtered readings ``s~l, s~r`` (stimulus units) and commands

    v = V(s~m),    omega = K(s~m) (s~l - s~r) / delta,    s~m = (s~l + s~r) / 2,

wheels ``(v - omega d / 2, v + omega d / 2)`` (speed units), clipped by the body as every
wheel is (`bvphys.model.params.VehicleParams.clip`). ``V`` (speed units) and ``K``
(rad per time unit per stimulus unit per length unit, times delta) are RBF networks of
eq. (6) on the same centres. With ``V(s) = 4 - s`` and ``K = delta / d`` it is the
paper's naive line 3a exactly (before clipping): ``F(s_l), F(s_r)`` has mean ``4 - s_m``
and difference ``s_l - s_r = omega d``. A user can therefore see what decoupling buys:
the speed no longer has to be the turning's by-product.

**Two timescales** (the fourth rung, "more memory"): with ``speed_tau`` (seconds) the
speed reads a second, slower filter of the mean reading, ``V(s^m)`` with ``s^m = s^m +
K2 (s_m - s^m)``, ``K2 = min(h / speed_tau, 1)``, while the steering keeps the fast one:
the stop at the source needs a long average, the turn towards it a quick one. Its
memory is ``(B, 3)``: the two fast filtered readings and the slow mean; it starts at the
fast filter's start (settled or raw), its mean for the slow column. With ``trend_gain``
``U`` (speed units per stimulus unit) the speed also follows the reading's trend, ``v =
V(s^m) + U (s~m - s^m)``: the fast mean above the slow one means the reading is rising
(the source ahead), below it falling (passed); a vehicle can keep its speed while it
still gains and stop once it no longer does. With ``trend_turn`` ``Q`` (per stimulus
unit) the turn gain grows while the reading falls, ``K + Q max(s^m - s~m, 0)``: it turns
harder towards the brighter side once it is no longer gaining. The turn stays a
multiple of ``s~l - s~r``, so every steering class is mirror-symmetric (the mirror image
of a run, sensors swapped, is the mirrored run): none can learn a handedness from the
one training start. (A first version added a turn ``Q max(...)`` of its own, without
the difference: trained from the Table II start it learnt "turn right while gaining",
100% from that start and 0% from its mirror image, (-2.8, -1.2).)

Nothing here knows the field's formula: ``V``, ``K``, the time constants are learnt
(`bvphys.learn.ladder`). `SteerBatch` holds one parameter row per vehicle
(a CMA-ES generation in one batch).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.controllers import MAX_PARAMETER, RBFController, check_top, rbf_terms
from bvphys.model.filters import (
    Filtered,
    FilterState,
    SensorFilter,
    filter_gains,
    filter_update,
)
from bvphys.model.floats import as_float64
from bvphys.model.jsonform import (
    check_keys,
    filter_from_json,
    need,
    number,
    numbers,
    optional_number,
    provenance,
)
from bvphys.model.params import VehicleParams, positive
from bvphys.model.protocol import Start

FloatArray = NDArray[np.float64]


def steer_commands(
    fast: FloatArray,
    speed_in: FloatArray,
    centres: FloatArray,
    width: float,
    v_weights: FloatArray,
    k_weights: FloatArray,
    ratio: float,
    trend: FloatArray | float = 0.0,
    k_extra: FloatArray | float = 0.0,
) -> FloatArray:
    """The wheel commands ``(B, 2)`` (speed units) from the steering's readings ``fast (B,
    2)`` and the speed's input ``speed_in (B,)`` (stimulus units); ``v_weights, k_weights``
    ``(N,)`` or ``(B, N)`` on ``centres (N,)``; ``ratio = d / delta`` (so that ``omega d / 2
    = K (s~l - s~r) ratio / 2``); ``trend`` (speed units, ``(B,)`` or a number) is added
    to the speed, ``k_extra`` (``(B,)`` or a number) to the turn gain K."""
    v = np.sum(rbf_terms(speed_in, centres, width, 0) * v_weights, axis=-1) + trend
    k = np.sum(rbf_terms(0.5 * (fast[:, 0] + fast[:, 1]), centres, width, 0) * k_weights, axis=-1)
    half = 0.5 * ratio * (k + k_extra) * (fast[:, 0] - fast[:, 1])
    return np.stack([v - half, v + half], axis=1)


@dataclass(frozen=True)
class SteerState:
    """The state of a steering controller with two timescales.

    Attributes:
        fast: ``(B, 2)`` the fast filter's readings (stimulus units; NaN before a raw
            start's first reading).
        slow: ``(B, 1)`` the slow filter of the mean reading (stimulus units).
    """

    fast: FloatArray
    slow: FloatArray


class _Steer(Filtered):
    """The state and act of both steering classes (module docstring); a subclass gives
    the RBF rows and the time constants. The state is None (no filter), a
    `FilterState` (the fast filter alone) or a
    `SteerState` (with the speed's slower filter)."""

    centres: tuple[float, ...]
    width: float
    delta: float
    wheelbase: float
    v_max: float | None = None

    def _rows(self) -> tuple[FloatArray, FloatArray]:  # pragma: no cover - subclasses
        raise NotImplementedError

    def speed_taus(self, b: int) -> FloatArray | None:  # pragma: no cover - subclasses
        raise NotImplementedError

    def trend_gains(
        self, b: int
    ) -> tuple[FloatArray | float, FloatArray | float]:  # pragma: no cover - subclasses
        raise NotImplementedError

    @property
    def ratio(self) -> float:
        return self.wheelbase / self.delta

    def _gains(self, b: int, h: float) -> tuple[FloatArray, FloatArray | None] | None:
        """The fast filter's gains ``(B,)`` (1 without a filter) and the slow one's, or
        None when nothing is remembered."""
        taus, slow = self.filter_taus(b), self.speed_taus(b)
        fast = None if taus is None else filter_gains(taus, h)
        slow_g = None if slow is None else filter_gains(slow, h)
        if slow_g is None and (fast is None or np.all(fast == 1.0)):
            return None
        return (np.ones(b) if fast is None else fast), slow_g

    def init(self, readings: FloatArray, h: float) -> FilterState | SteerState | None:
        """The protocol's start from the first readings alone: a raw start."""
        return self._first(None, readings.shape[0], h)

    def init_start(self, start: Start) -> FilterState | SteerState | None:
        """The fast filter's start (settled: one ``start.settle()`` draw; raw: NaN), with
        the slow mean appended when the speed has its own filter (capability ``start``)."""
        return self._first(start, start.batch_size, start.h)

    def _first(self, start: Start | None, b: int, h: float) -> FilterState | SteerState | None:
        gains = self._gains(b, h)
        if gains is None:
            return None
        fast, slow = gains
        first = self.first_filtered(start, b, fast)
        if slow is None:
            return FilterState(first)
        return SteerState(first, 0.5 * (first[:, :1] + first[:, 1:]))

    def act(
        self, state: FilterState | SteerState | None, readings: FloatArray, h: float
    ) -> tuple[FloatArray, FilterState | SteerState | None]:
        """``(commands (B, 2), new state)`` from this step's readings ``(B, 2)``."""
        vw, kw = self._rows()
        c = np.asarray(self.centres)
        if state is None:
            mean = 0.5 * (readings[:, 0] + readings[:, 1])
            return steer_commands(readings, mean, c, self.width, vw, kw, self.ratio), None
        gains = self._gains(readings.shape[0], h)
        if gains is None:  # pragma: no cover - a state is only made with gains
            raise BvphysError("this controller keeps no memory at this step size")
        if isinstance(state, FilterState):
            fast = filter_update(state.values, readings, gains[0])
            speed_in = 0.5 * (fast[:, 0] + fast[:, 1])
            out = steer_commands(fast, speed_in, c, self.width, vw, kw, self.ratio)
            return out, FilterState(fast)
        assert gains[1] is not None
        fast = filter_update(state.fast, readings, gains[0])
        mean = 0.5 * (readings[:, :1] + readings[:, 1:])
        slow = filter_update(state.slow, mean, gains[1])
        gain, turn = self.trend_gains(readings.shape[0])
        rise = 0.5 * (fast[:, 0] + fast[:, 1]) - slow[:, 0]
        commands = steer_commands(
            fast,
            slow[:, 0],
            c,
            self.width,
            vw,
            kw,
            self.ratio,
            gain * rise,
            turn * np.maximum(-rise, 0.0),
        )
        return commands, SteerState(fast, slow)

    def top_speed(self, lo: float, hi: float) -> float:
        """A bound on the wheel speeds it commands for readings in ``[lo, hi]``: ``V`` and
        ``omega d / 2`` bounded by their RBFs' absolute weights (capability
        ``top_speed``)."""
        rows = np.atleast_2d(np.abs(np.asarray(self._rows()[0]))).max(axis=0)
        krow = np.atleast_2d(np.abs(np.asarray(self._rows()[1]))).max(axis=0)
        turn = 0.5 * self.ratio * (hi - lo)
        return float(np.sum(rows) + turn * np.sum(krow))

    def body_needs(self) -> dict[str, float]:
        """The body its turn gain is written for (``delta``, ``wheelbase``) and its top
        speed where set (capability ``body``)."""
        out = {"delta": self.delta, "wheelbase": self.wheelbase}
        return out | ({} if self.v_max is None else {"v_max": self.v_max})


def _check_body(delta: float, wheelbase: float) -> None:
    positive("steer delta", delta)
    positive("steer wheelbase", wheelbase)


@dataclass(frozen=True)
class SteerController(_Steer):
    """Decoupled speed and steering (module docstring).

    Attributes:
        centres: ``(N,)`` RBF centres on ``s~m`` (stimulus units), shared by V and K.
        width: kernel width (stimulus units).
        v_weights: ``(N,)`` weights of V (speed units).
        k_weights: ``(N,)`` weights of K (dimensionless turn gain; ``delta / d`` turns
            as the naive line does).
        filter: the sensors' low-pass filter (the steering's, and the speed's without
            ``speed_tau``), or None.
        speed_tau: the speed's own slower filter of the mean reading (seconds), or None.
        delta, wheelbase: the body the gain is written for (length units).
        meta: provenance, not part of the function.
        trend_gain: the speed's gain on the reading's trend (speed per stimulus unit;
            with ``speed_tau`` only).
        trend_turn: the turn gain added per unit fall of the reading (per stimulus
            unit; with ``speed_tau`` only).
    """

    centres: tuple[float, ...]
    width: float
    v_weights: tuple[float, ...]
    k_weights: tuple[float, ...]
    filter: SensorFilter | None = None
    speed_tau: float | None = None
    delta: float = VehicleParams.delta
    wheelbase: float = VehicleParams.wheelbase
    meta: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)
    trend_gain: float = 0.0
    trend_turn: float = 0.0
    #: the top wheel speed of the body it was made for (speed units), or None
    v_max: float | None = None

    def __post_init__(self) -> None:
        check_top(self.v_max)
        base = RBFController(self.centres, self.width, self.v_weights)  # checks the basis
        k = as_float64(self.k_weights)
        if k.shape != (base.n,) or not np.all(np.abs(k) <= MAX_PARAMETER):
            raise BvphysError(
                f"steer k_weights must be {base.n} finite numbers (one per centre), got {k.size}"
            )
        if self.speed_tau is not None:
            SensorFilter(self.speed_tau)  # the same checks as any time constant
        for key in ("trend_gain", "trend_turn"):
            v = getattr(self, key)
            if not abs(v) <= MAX_PARAMETER:
                raise BvphysError(f"steer {key} must be a finite number, got {v}")
            if v != 0.0 and self.speed_tau is None:
                raise BvphysError(f"steer {key} needs speed_tau (the trend is fast - slow)")
        _check_body(self.delta, self.wheelbase)
        object.__setattr__(self, "centres", base.centres)
        object.__setattr__(self, "v_weights", base.weights)
        object.__setattr__(self, "k_weights", tuple(float(x) for x in k))

    @classmethod
    def naive(
        cls,
        vehicle: VehicleParams | None = None,
        filter: SensorFilter | None = None,
        speed_tau: float | None = None,
    ) -> SteerController:
        """The naive line 3a written as speed and steering: ``V = 4 - s`` (the RBF's
        least-squares fit), ``K = delta / d`` (the constant's fit); the learning's start."""
        body = vehicle or VehicleParams()
        line = RBFController.fit_line()
        flat = np.linalg.lstsq(line.basis(np.linspace(0.0, 4.0, 401)), np.ones(401), rcond=None)[0]
        k = flat * (body.delta / body.wheelbase)
        return cls(
            line.centres,
            line.width,
            line.weights,
            tuple(k),
            filter,
            speed_tau,
            body.delta,
            body.wheelbase,
            v_max=body.v_max,
        )

    def _rows(self) -> tuple[FloatArray, FloatArray]:
        return np.asarray(self.v_weights), np.asarray(self.k_weights)

    @classmethod
    def from_json(cls, data: dict[str, Any], world: Any = None) -> SteerController:
        """``{"type": "steer", "centres", "width", "v_weights", "k_weights"}`` with optional
        ``filter``, ``speed_tau``, ``trend_gain``, ``trend_turn``, ``delta``,
        ``wheelbase``, ``v_max``; provenance keys kept as ``meta``."""
        source = ""
        need_keys = ("centres", "width", "v_weights", "k_weights")
        optional = ("filter", "speed_tau", "delta", "wheelbase", "trend_gain", "trend_turn")
        check_keys(data, (*need_keys, *optional, "v_max"), source, "steer")
        need(data, need_keys, source, "steer")
        return cls(
            numbers(data["centres"], source, "centres"),
            number(data["width"], source, "width"),
            numbers(data["v_weights"], source, "v_weights"),
            numbers(data["k_weights"], source, "k_weights"),
            filter_from_json(data["filter"], source) if "filter" in data else None,
            optional_number(data, "speed_tau", source),
            number(data.get("delta", 0.1), source, "delta"),
            number(data.get("wheelbase", 0.045), source, "wheelbase"),
            provenance(data),
            number(data.get("trend_gain", 0.0), source, "trend_gain"),
            number(data.get("trend_turn", 0.0), source, "trend_turn"),
            optional_number(data, "v_max", source),
        )

    def speed_taus(self, b: int) -> FloatArray | None:
        return None if self.speed_tau is None else np.full(b, self.speed_tau)

    def trend_gains(self, b: int) -> tuple[FloatArray | float, FloatArray | float]:
        return self.trend_gain, self.trend_turn

    @property
    def name(self) -> str:
        if (self.trend_gain, self.trend_turn) != (0.0, 0.0):
            return "trend"
        return "steer2" if self.speed_tau is not None else "steer"

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "type": "steer",
            "centres": list(self.centres),
            "width": self.width,
            "v_weights": list(self.v_weights),
            "k_weights": list(self.k_weights),
            "delta": self.delta,
            "wheelbase": self.wheelbase,
        }
        if self.v_max is not None:
            out["v_max"] = self.v_max
        if self.speed_tau is not None:
            out["speed_tau"] = self.speed_tau
        for key in ("trend_gain", "trend_turn"):
            if getattr(self, key) != 0.0:
                out[key] = getattr(self, key)
        if self.filter is not None:
            f = self.filter
            out["filter"] = (
                {"tau": f.tau} if f.start == "settled" else {"tau": f.tau, "start": f.start}
            )
        out.update({k: v for k, v in self.meta.items() if k not in out})
        return out


@dataclass(frozen=True)
class SteerBatch(_Steer):
    """B steering controllers on shared centres: rows ``v_weights, k_weights (B, N)``,
    time constants ``taus (B,)`` (seconds), optional ``speed_taus (B,)`` and trend gains
    ``trend_gains_, trend_turns_ (B,)``."""

    centres: tuple[float, ...]
    width: float
    v_weights: NDArray[np.float64] = field(compare=False)
    k_weights: NDArray[np.float64] = field(compare=False)
    taus: NDArray[np.float64] | None = field(default=None, compare=False)
    speed_taus_: NDArray[np.float64] | None = field(default=None, compare=False)
    delta: float = VehicleParams.delta
    wheelbase: float = VehicleParams.wheelbase
    taus_start: str = "settled"
    trend_gains_: NDArray[np.float64] | None = field(default=None, compare=False)
    trend_turns_: NDArray[np.float64] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        n = len(self.centres)
        v, k = np.asarray(self.v_weights), np.asarray(self.k_weights)
        if v.ndim != 2 or v.shape[1] != n or k.shape != v.shape:
            raise BvphysError(f"steer batch weights must be (B, {n}) each")
        for t in (self.taus, self.speed_taus_, self.trend_gains_, self.trend_turns_):
            if t is not None and np.shape(t) != (v.shape[0],):
                raise BvphysError(f"steer batch time constants must be ({v.shape[0]},)")
        _check_body(self.delta, self.wheelbase)

    def _rows(self) -> tuple[FloatArray, FloatArray]:
        return self.v_weights, self.k_weights

    def filter_taus(self, b: int) -> FloatArray | None:
        return None if self.taus is None else np.broadcast_to(self.taus, (b,))

    def speed_taus(self, b: int) -> FloatArray | None:
        return None if self.speed_taus_ is None else np.broadcast_to(self.speed_taus_, (b,))

    def trend_gains(self, b: int) -> tuple[FloatArray | float, FloatArray | float]:
        def rows(t: NDArray[np.float64] | None) -> FloatArray | float:
            return 0.0 if t is None else np.broadcast_to(t, (b,))

        return rows(self.trend_gains_), rows(self.trend_turns_)

    @property
    def filter_start(self) -> str:
        return self.taus_start

    @property
    def name(self) -> str:
        return "steer-batch"

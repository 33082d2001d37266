"""Connection functions v = F(s) from a sensor reading to its own (ipsilateral) wheel.

* `LinearController` — ``F(s) = a (s0 - s)``; ``a = 1, s0 = 4`` is the paper's
  naive controller ``F(s) = 4 - s`` (Section III-C).
* `RBFController` — eq. (6): ``F(s) = sum_i w_i exp(-(s - c_i)^2 / (2 width^2))``
  with N = 11 centres equally spaced on ``[0, S(0)] = [0, 4]`` and ``width`` = spacing
  (MODEL.md). ``F'`` and ``F''`` are analytic.

All methods take an array ``s`` of any shape (stimulus units) and return that shape
(speed units). Wheels never turn backwards: `speed` is ``max(F(s), 0)``.

Each controller has ``to_json``; files are read back by `bvphys.io.controllers`.

**Controllers are parameters plus state** (the protocol of `bvphys.model.protocol`).
A controller object is frozen: its parameters. What it remembers between steps, its
*state*, lives in the simulation state (`bvphys.sim.state.SimState`) and goes
through the protocol's pure methods: ``init`` / ``init_start`` make it, ``act(state,
readings (B, 2), h) -> (commands (B, 2), state)`` advances it (the commands are the wheel
speeds before the body clips them, speed units). A memoryless F has the state None.

Beyond the paper, any controller may carry a sensor ``filter``
(`bvphys.model.filters.SensorFilter`; an `RBFBatch` per-vehicle ``taus``):
its state is then a `FilterState`, the filtered readings
``s~ (B, 2)``, and F acts on them instead of the raw ones. In JSON it is the optional
key ``"filter": {"tau": 0.8}`` (seconds; ``"start": "raw"`` to start from one raw
reading instead of settled). The analytic ``F, F', F''`` (capability ``connection``)
stay for the SDE and moment code. ``v_max`` (optional, speed units) is the top wheel
speed of the body a controller was made for (the ladder's 4): it travels with the
controller and the body it drives must agree (capability ``body``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.filters import Filtered, FilterState, SensorFilter, filter_update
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
from bvphys.model.protocol import Start

FloatArray = NDArray[np.float64]

#: Largest size of a controller parameter (speeds, stimulus values): beyond it F
#: overflows or means nothing physical.
MAX_PARAMETER = 1e6
#: Paper RBF: 11 neurons on [0, 4] (Section III).
PAPER_NEURONS = 11
PAPER_S_MAX = 4.0


def rbf_terms(s: FloatArray, centres: FloatArray, width: float, order: int) -> FloatArray:
    """The terms of eq. (6) and its derivatives before the weights, shape ``s.shape + (N,)``:
    order 0 ``phi_i(s) = exp(-(s - c_i)^2 / (2 w^2))``, order 1 ``phi_i' = -phi_i (s - c_i)
    / w^2``, order 2 ``phi_i'' = phi_i ((s - c_i)^2 / w^4 - 1 / w^2)``."""
    d = as_float64(s)[..., None] - centres
    if order == 0:
        z = d / width
        return np.exp(-0.5 * z * z)
    if order == 1:
        phi = np.exp(-0.5 * (d / width) ** 2)
        return phi * (-d / width**2)
    w2 = width**2
    phi = np.exp(-0.5 * d * d / w2)
    return phi * (d * d / (w2 * w2) - 1.0 / w2)


#: Braitenberg's wirings: each sensor drives its own wheel (ipsilateral: vehicles 2a, 3a)
#: or the other one (contralateral: 2b, 3b). F decreasing (inhibitory, 3a/3b) or
#: increasing (excitatory, 2a/2b) is the controller's own shape.
WIRINGS = ("ipsilateral", "contralateral")


def check_wiring(wiring: str) -> None:
    if wiring not in WIRINGS:
        raise BvphysError(f"wiring must be one of {', '.join(WIRINGS)}, got {wiring!r}")


class Connection(Filtered):
    """The state and act of the connection functions (module docstring): a subclass
    gives ``F`` (with ``dF``, ``d2F``) and its filter (``filter`` or per-vehicle
    ``taus``), and may be wired contralaterally (``wiring``: the left reading drives the
    right wheel). Its state is None (no filter) or a
    `FilterState`."""

    #: the default wiring (a subclass with a ``wiring`` field overrides it per instance)
    wiring: str = "ipsilateral"
    #: the top wheel speed of the body it was made for (speed units), or None (any body)
    v_max: float | None = None

    @property
    def ipsilateral(self) -> bool:
        """Whether each sensor drives its own wheel (the paper's vehicle 3a)."""
        return self.wiring == "ipsilateral"

    def F(self, s: FloatArray) -> FloatArray:  # pragma: no cover - every subclass has one
        raise NotImplementedError

    def speed(self, s: FloatArray) -> FloatArray:
        """``max(F(s), 0)``: the wheel never turns backwards."""
        return np.maximum(self.F(s), 0.0)

    def init(self, readings: FloatArray, h: float) -> FilterState | None:
        """The protocol's start from the first readings ``(B, 2)`` alone: None without a
        filter, else a raw start (the first ``act`` takes its reading as it is)."""
        gains = self.filter_gains(readings.shape[0], h)
        return None if gains is None else FilterState(self.first_filtered(None, len(gains), gains))

    def init_start(self, start: Start) -> FilterState | None:
        """The start from what the vehicle knows (capability ``start``): None without a
        filter, else the filter started as `filter_start` says (settled: one
        ``start.settle()`` draw; raw: NaN until the first reading)."""
        gains = self.filter_gains(start.batch_size, start.h)
        return None if gains is None else FilterState(self.first_filtered(start, len(gains), gains))

    def act(
        self, state: FilterState | None, readings: FloatArray, h: float
    ) -> tuple[FloatArray, FilterState | None]:
        """``(commands F(s~) (B, 2), new state)`` from this step's noisy readings ``(B,
        2)``; without a filter the commands are ``F(s)`` of the readings themselves."""
        if state is None:
            return self._wired(self.F(readings)), None
        seen = self.filtered(state.values, readings, h)
        return self._wired(self.F(seen)), FilterState(seen)

    def filtered(self, values: FloatArray, readings: FloatArray, h: float) -> FloatArray:
        """The filtered readings ``(B, 2)``: one step of the filter from ``values (B, 2)``
        with this step's ``readings (B, 2)``."""
        gains = self.filter_gains(readings.shape[0], h)
        if gains is None:  # pragma: no cover - a state is only made with gains
            raise BvphysError("this controller filters nothing at this step size")
        return filter_update(values, readings, gains)

    def top_speed(self, lo: float, hi: float) -> float:
        """The largest wheel speed (speed units) it commands for readings in ``[lo,
        hi]``: ``max(F(s), 0)`` on 201 points (capability ``top_speed``)."""
        return float(np.max(self.speed(np.linspace(lo, hi, 201))))

    def body_needs(self) -> dict[str, float]:
        """The body it was made for (capability ``body``): ``v_max`` where it is set."""
        return {} if self.v_max is None else {"v_max": self.v_max}

    def _wired(self, commands: FloatArray) -> FloatArray:
        """The commands per wheel ``(B, 2)``: as computed per sensor (ipsilateral), or
        crossed over (contralateral: the left sensor's F drives the right wheel)."""
        return commands if self.ipsilateral else np.ascontiguousarray(commands[:, ::-1])


@dataclass(frozen=True)
class LinearController(Connection):
    """``F(s) = a (s0 - s)``. The default is the paper's naive line ``4 - s``."""

    a: float = 1.0
    s0: float = 4.0
    #: optional low-pass filter of the readings F acts on (beyond the paper)
    filter: SensorFilter | None = None
    #: ``ipsilateral`` (the paper's 3a) or ``contralateral`` (Braitenberg's 2b / 3b)
    wiring: str = "ipsilateral"
    #: the top wheel speed of the body it was made for (speed units), or None
    v_max: float | None = None

    def __post_init__(self) -> None:
        check_wiring(self.wiring)
        check_top(self.v_max)
        if not (abs(self.a) <= MAX_PARAMETER and abs(self.s0) <= MAX_PARAMETER):
            raise BvphysError(
                f"a line needs finite a and s0 of at most {MAX_PARAMETER:g} in size, "
                f"got a = {self.a}, s0 = {self.s0}"
            )

    def F(self, s: FloatArray) -> FloatArray:
        """Wheel speed command before clipping."""
        return self.a * (self.s0 - as_float64(s))

    def dF(self, s: FloatArray) -> FloatArray:
        """``F'(s) = -a``."""
        return np.full_like(as_float64(s), -self.a)

    def d2F(self, s: FloatArray) -> FloatArray:
        """``F''(s) = 0``."""
        return np.zeros_like(as_float64(s))

    def speed(self, s: FloatArray) -> FloatArray:
        """``max(F(s), 0)``: the wheel never turns backwards."""
        return np.maximum(self.a * (self.s0 - s), 0.0)

    @property
    def name(self) -> str:
        return "naive" if (self.a, self.s0) == (1.0, 4.0) else f"line(a={self.a:g})"

    @classmethod
    def from_json(cls, data: dict[str, Any], world: Any = None) -> LinearController:
        """``{"type": "naive"}`` (the paper's ``4 - s``) or ``{"type": "line", "a": ...,
        "s0": ...}``, each with optional ``filter``, ``wiring``, ``v_max``."""
        source = ""
        kind = data.get("type", "line")
        common = ("filter", "wiring", "v_max")
        check_keys(data, common if kind == "naive" else ("a", "s0", *common), source, kind)
        filt = filter_from_json(data["filter"], source) if "filter" in data else None
        a = 1.0 if kind == "naive" else number(data.get("a", 1.0), source, "a")
        s0 = 4.0 if kind == "naive" else number(data.get("s0", 4.0), source, "s0")
        wiring = data.get("wiring", "ipsilateral")
        return cls(a, s0, filt, wiring, optional_number(data, "v_max", source))

    def to_json(self) -> dict[str, Any]:
        if (self.a, self.s0) == (1.0, 4.0):
            return _with_body(with_filter({"type": "naive"}, self.filter), self)
        out = {"type": "line", "a": self.a, "s0": self.s0}
        return _with_body(with_filter(out, self.filter), self)


def check_top(v_max: float | None) -> None:
    """A controller's ``v_max``: None or a speed in ``(0, MAX_PARAMETER]``."""
    if v_max is not None and not (0 < v_max <= MAX_PARAMETER):
        raise BvphysError(f"v_max must be a speed > 0 and <= {MAX_PARAMETER:g}, got {v_max}")


def _with_body(out: dict[str, Any], ctrl: Connection) -> dict[str, Any]:
    """``out`` with the ``wiring`` key of a contralateral controller and the ``v_max``
    of a controller made for a body with a top speed."""
    if ctrl.wiring != "ipsilateral":
        out["wiring"] = ctrl.wiring
    if ctrl.v_max is not None:
        out["v_max"] = ctrl.v_max
    return out


def with_filter(out: dict[str, Any], f: SensorFilter | None) -> dict[str, Any]:
    """``out`` with the ``filter`` key of a filtered controller."""
    if f is not None:
        out["filter"] = {"tau": f.tau} if f.start == "settled" else {"tau": f.tau, "start": f.start}
    return out


@dataclass(frozen=True)
class RBFController(Connection):
    """The RBF network of eq. (6).

    Attributes:
        centres: ``(N,)`` centres ``c_i`` (stimulus units).
        width: kernel width ``w`` in ``exp(-(s - c)^2 / (2 w^2))`` (stimulus units).
        weights: ``(N,)`` weights ``w_i`` (speed units).
        meta: provenance (scenario, seed, ...), not part of the function.
        filter: optional low-pass filter of the readings (beyond the paper).
    """

    centres: tuple[float, ...]
    width: float
    weights: tuple[float, ...]
    meta: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)
    filter: SensorFilter | None = None
    wiring: str = "ipsilateral"
    v_max: float | None = None

    def __post_init__(self) -> None:
        check_wiring(self.wiring)
        check_top(self.v_max)
        c = as_float64(self.centres)
        w = as_float64(self.weights)
        if c.ndim != 1 or c.size == 0:
            raise BvphysError("RBF centres must be a non-empty list of numbers")
        if w.shape != c.shape:
            raise BvphysError(
                f"RBF weights must have one entry per centre: {w.size} weights, {c.size} centres"
            )
        if not (np.all(np.abs(c) <= MAX_PARAMETER) and np.all(np.abs(w) <= MAX_PARAMETER)):
            raise BvphysError(
                f"RBF centres and weights must be finite numbers of at most {MAX_PARAMETER:g}"
            )
        if not (1.0 / MAX_PARAMETER <= self.width <= MAX_PARAMETER):
            raise BvphysError(
                f"RBF width must be in [{1 / MAX_PARAMETER:g}, {MAX_PARAMETER:g}], got {self.width}"
            )
        object.__setattr__(self, "centres", tuple(float(x) for x in c))
        object.__setattr__(self, "weights", tuple(float(x) for x in w))

    # -- constructors ---------------------------------------------------------------
    @staticmethod
    def grid(n: int = PAPER_NEURONS, s_max: float = PAPER_S_MAX) -> tuple[FloatArray, float]:
        """``n`` equally spaced centres on ``[0, s_max]`` and the width (= spacing)."""
        if n < 2:
            raise BvphysError(f"an RBF needs at least 2 neurons, got {n}")
        centres = np.linspace(0.0, s_max, n)
        return centres, float(centres[1] - centres[0])

    @classmethod
    def fit_line(
        cls,
        n: int = PAPER_NEURONS,
        s_max: float = PAPER_S_MAX,
        line: LinearController | None = None,
    ) -> RBFController:
        """The least-squares fit of the RBF to a line on ``[0, s_max]`` (MODEL.md's
        initial weights; the default line is the naive ``4 - s``)."""
        line = line or LinearController()
        centres, width = cls.grid(n, s_max)
        s = np.linspace(0.0, s_max, 401)
        phi = np.exp(-((s[:, None] - centres[None, :]) ** 2) / (2 * width**2))
        w, *_ = np.linalg.lstsq(phi, line.F(s), rcond=None)
        return cls(tuple(centres), width, tuple(w))

    def with_weights(self, weights: FloatArray) -> RBFController:
        """Same centres, width, filter, wiring and body, new weights ``(N,)``."""
        w = tuple(as_float64(weights))
        return RBFController(
            self.centres, self.width, w, filter=self.filter, wiring=self.wiring, v_max=self.v_max
        )

    # -- evaluation ----------------------------------------------------------------
    @property
    def centres_array(self) -> FloatArray:
        return np.asarray(self.centres)

    @property
    def weights_array(self) -> FloatArray:
        return np.asarray(self.weights)

    @property
    def n(self) -> int:
        return len(self.centres)

    def basis(self, s: FloatArray) -> FloatArray:
        """``phi_i(s)``, shape ``s.shape + (N,)``."""
        return rbf_terms(s, self.centres_array, self.width, 0)

    def F(self, s: FloatArray) -> FloatArray:
        """Eq. (6)."""
        return rbf_terms(s, self.centres_array, self.width, 0) @ self.weights_array

    def dF(self, s: FloatArray) -> FloatArray:
        """``F'(s) = -sum_i w_i phi_i (s - c_i) / w^2``."""
        return rbf_terms(s, self.centres_array, self.width, 1) @ self.weights_array

    def d2F(self, s: FloatArray) -> FloatArray:
        """``F''(s) = sum_i w_i phi_i ((s - c_i)^2 / w^4 - 1 / w^2)``."""
        return rbf_terms(s, self.centres_array, self.width, 2) @ self.weights_array

    def speed(self, s: FloatArray) -> FloatArray:
        """``max(F(s), 0)``."""
        return np.maximum(self.F(s), 0.0)

    @property
    def name(self) -> str:
        return "rbf"

    @classmethod
    def from_json(cls, data: dict[str, Any], world: Any = None) -> RBFController:
        """``{"type": "rbf", "centres": [...], "width": w, "weights": [...]}`` with
        optional ``filter``, ``wiring``, ``v_max``; provenance keys kept as ``meta``."""
        source = ""
        keys = ("centres", "width", "weights", "filter", "wiring", "v_max")
        check_keys(data, keys, source, "rbf")
        need(data, ("centres", "width", "weights"), source, "rbf")
        return cls(
            numbers(data["centres"], source, "centres"),
            number(data["width"], source, "width"),
            numbers(data["weights"], source, "weights"),
            provenance(data),
            filter_from_json(data["filter"], source) if "filter" in data else None,
            data.get("wiring", "ipsilateral"),
            optional_number(data, "v_max", source),
        )

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "type": "rbf",
            "centres": list(self.centres),
            "width": self.width,
            "weights": list(self.weights),
        }
        out.update({k: v for k, v in self.meta.items() if k not in out and k != "filter"})
        return _with_body(with_filter(out, self.filter), self)


@dataclass(frozen=True)
class RBFBatch(Connection):
    """B RBF networks with shared centres and width and their own weights ``(B, N)``:
    vehicle b uses row b. Lets one ``simulate`` call run the SPSA plus and minus
    perturbations side by side. Methods take ``s`` of shape ``(B, ...)``. With ``taus
    (B,)`` each vehicle filters its readings with its own time constant (seconds), all
    started as ``taus_start`` says (a learnt tau per candidate)."""

    centres: tuple[float, ...]
    width: float
    weights: NDArray[np.float64] = field(compare=False)
    taus: NDArray[np.float64] | None = field(default=None, compare=False)
    taus_start: str = "settled"

    @classmethod
    def stack(
        cls, base: RBFController, weights: FloatArray, taus: FloatArray | None = None
    ) -> RBFBatch:
        """Rows of ``weights (B, N)`` on ``base``'s centres; ``taus (B,)`` or, when
        ``base`` has a filter, its tau for every row."""
        w = np.ascontiguousarray(weights, dtype=np.float64)
        if w.ndim != 2 or w.shape[1] != base.n:
            raise BvphysError(f"batch weights must be (B, {base.n}), got {w.shape}")
        start = base.filter.start if base.filter is not None else "settled"
        if taus is None and base.filter is not None:
            taus = np.full(w.shape[0], base.filter.tau)
        if taus is not None:
            taus = np.ascontiguousarray(taus, dtype=np.float64)
            if taus.shape != (w.shape[0],):
                raise BvphysError(f"batch taus must be ({w.shape[0]},), got {taus.shape}")
        return cls(base.centres, base.width, w, taus, start)

    def filter_taus(self, b: int) -> FloatArray | None:
        """``(B,)`` each vehicle's time constant (seconds), or None."""
        if self.taus is None:
            return None
        return np.broadcast_to(as_float64(self.taus), (b,))

    @property
    def filter_start(self) -> str:
        return self.taus_start

    @property
    def centres_array(self) -> FloatArray:
        return np.asarray(self.centres)

    @property
    def n(self) -> int:
        return len(self.centres)

    def _w(self, s: FloatArray) -> FloatArray:
        b = self.weights.shape[0]
        return self.weights.reshape((b,) + (1,) * (np.ndim(s) - 1) + (self.n,))

    def _sum(self, s: FloatArray, order: int) -> FloatArray:
        return np.sum(rbf_terms(s, self.centres_array, self.width, order) * self._w(s), axis=-1)

    def F(self, s: FloatArray) -> FloatArray:
        """Eq. (6), vehicle b with its own weights; ``s (B, ...)``."""
        return self._sum(s, 0)

    def dF(self, s: FloatArray) -> FloatArray:
        """``F'(s)`` per vehicle."""
        return self._sum(s, 1)

    def d2F(self, s: FloatArray) -> FloatArray:
        """``F''(s)`` per vehicle."""
        return self._sum(s, 2)

    def speed(self, s: FloatArray) -> FloatArray:
        return np.maximum(self.F(s), 0.0)

    def top_speed(self, lo: float, hi: float) -> float:
        """The largest wheel speed any row commands for readings in ``[lo, hi]``."""
        s = np.linspace(lo, hi, 201)
        f = rbf_terms(s, self.centres_array, self.width, 0) @ self.weights.T  # (201, B)
        return float(np.max(np.maximum(f, 0.0)))

    @property
    def name(self) -> str:
        return "rbf-batch"


Controller = LinearController | RBFController | RBFBatch

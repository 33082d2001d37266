"""A vehicle whose memory is learnt: a small gated recurrent network (beyond the paper,
the ladder's learnt-memory rung; issue 36).

The two noisy readings ``(s_l, s_r)`` (stimulus units) are split into their mirror-even
and mirror-odd parts, the mean ``m = (s_l + s_r) / 2`` and the difference ``g = (s_l -
s_r) / delta`` (a gradient estimate, stimulus per length unit):

* an **even memory**: a GRU of ``H`` units on ``x = (tanh((m - 2) / 2), tanh(g / 4)^2)``
  (both unchanged when the sensors swap), ``z = sig(W_z x + U_z e + b_z)``, ``r =
  sig(W_r x + U_r e + b_r)``, ``n = tanh(W_n x + r * (U_n e) + b_n)``, ``e' = (1 - z) n +
  z e``;
* an **odd memory**: ``K`` leaky integrators of the gradient estimate, ``q' = a q + (1 -
  a) g`` with learnt gates ``a = sig(A e + c)`` that the even memory sets (linear in ``g``
  with even gates, so ``q`` changes sign with the mirror image);
* the **wheels**: forward speed ``v = v_top sig(w_v . e + u_v . x + b_v)`` (even) and turn rate
  ``omega = sum_k (G_k . e + k_k) q_k`` (odd), driving ``(v - omega d / 2, v + omega d /
  2)`` (speed units), which the body clips to ``[0, v_max]`` like every ladder class.

Swapping the sensors therefore leaves ``e`` and ``v`` as they are and negates ``q`` and
``omega``: the wheels swap exactly (bit for bit: the features are exact under the swap),
the mirror symmetry a steering class has, by construction, not learnt (a learnt
handedness fooled one rung before). It knows nothing of the field's formula, sigma or
where the source is. Its parameters ``theta`` (one flat vector, `theta_size`) are
what CMA-ES learns through the trainer (capability ``parameters``); its start
(`RecurrentController.start`) is a plain steering vehicle: constant speed, turning
towards the brighter side on a filtered gradient, the recurrent weights zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.controllers import check_top
from bvphys.model.floats import as_float64
from bvphys.model.jsonform import check_keys, number, numbers, optional_number
from bvphys.model.params import VehicleParams

FloatArray = NDArray[np.float64]

#: Even inputs per step (the two mirror-even features).
INPUTS = 2


def layout(hidden: int, odd: int) -> tuple[tuple[str, tuple[int, ...]], ...]:
    """The flat parameter vector's blocks in order, ``(name, shape)`` each: the GRU's
    ``wz, uz, bz, wr, ur, br, wn, un, bn`` (``(H, 2), (H, H), (H,)`` three times), the
    odd gates ``ga (K, H), ca (K,)``, the speed ``wv (H,), uv (2,), bv (1,)`` and the
    turn gains ``gk (K, H), kk (K,)``. The one source of the order for every
    implementation (the numpy reference here, the imitation trainer's torch copy)."""
    h, k, i = hidden, odd, INPUTS
    gru = (("w", (h, i)), ("u", (h, h)), ("b", (h,)))
    out = tuple((n + g, shape) for g in "zrn" for n, shape in gru)
    return out + (
        ("ga", (k, h)),
        ("ca", (k,)),
        ("wv", (h,)),
        ("uv", (i,)),
        ("bv", (1,)),
        ("gk", (k, h)),
        ("kk", (k,)),
    )


def theta_size(hidden: int, odd: int) -> int:
    """Parameters of a network of ``hidden`` even units and ``odd`` integrators: the
    GRU ``3 H (2 + H + 1)``, the gates ``K (H + 1)``, the speed ``H + 2 + 1``, the
    turn gains ``K (H + 1)`` (`layout`)."""
    return sum(int(np.prod(shape)) for _, shape in layout(hidden, odd))


@dataclass(frozen=True)
class _Weights:
    wz: FloatArray
    uz: FloatArray
    bz: FloatArray
    wr: FloatArray
    ur: FloatArray
    br: FloatArray
    wn: FloatArray
    un: FloatArray
    bn: FloatArray
    ga: FloatArray  # (K, H) the odd gates' weights
    ca: FloatArray  # (K,)
    wv: FloatArray  # (H,)
    uv: FloatArray  # (2,) the speed's direct input weights
    bv: float
    gk: FloatArray  # (K, H) the turn gains' weights
    kk: FloatArray  # (K,)


def split(theta: Any, hidden: int, odd: int) -> dict[str, Any]:
    """The blocks of ``theta (P,)`` by name (`layout`), views reshaped; ``theta`` a
    numpy array or anything with ``reshape`` and slices (a torch tensor)."""
    at, out = 0, {}
    for name, shape in layout(hidden, odd):
        n = int(np.prod(shape))
        out[name] = theta[at : at + n].reshape(shape)
        at += n
    return out


def _split(theta: FloatArray, hidden: int, odd: int) -> _Weights:
    blocks: dict[str, Any] = split(theta, hidden, odd)
    blocks["bv"] = float(blocks["bv"][0])
    return _Weights(**blocks)


def _sig(x: FloatArray) -> FloatArray:
    return 0.5 * (1.0 + np.tanh(0.5 * x))  # the logistic function, overflow-free


@dataclass(frozen=True)
class RecurrentState:
    """The memory of B vehicles: the even GRU state ``e (B, H)`` and the odd
    integrators ``q (B, K)``."""

    e: FloatArray
    q: FloatArray


@dataclass(frozen=True)
class RecurrentController:
    """A learnt-memory vehicle (module docstring): ``hidden`` even GRU units, ``odd``
    gradient integrators, parameters ``weights`` (`theta_size` of them; default:
    the plain steering start), ``delta`` and ``wheelbase`` the body its features and
    turn are written for (length units), ``v_top`` its speed scale and ``v_max`` the
    body's top wheel speed (speed units; the ladder's body: 4)."""

    hidden: int = 4
    odd: int = 2
    weights: tuple[float, ...] = ()
    delta: float = 0.1
    wheelbase: float = 0.045
    v_top: float = 4.0
    v_max: float | None = 4.0
    name: str = "recurrent"
    meta: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if not (1 <= self.hidden <= 64 and 1 <= self.odd <= 8):
            raise BvphysError(
                f"a recurrent controller has 1-64 hidden units and 1-8 integrators, got "
                f"{self.hidden} and {self.odd}"
            )
        n = theta_size(self.hidden, self.odd)
        if not self.weights:
            object.__setattr__(self, "weights", tuple(self.start(self.hidden, self.odd)))
        if len(self.weights) != n:
            raise BvphysError(
                f"a recurrent controller of {self.hidden} units and {self.odd} integrators "
                f"has {n} weights, got {len(self.weights)}"
            )
        if not np.all(np.isfinite(self.weights)):
            raise BvphysError("a recurrent controller's weights must be finite numbers")
        if not (self.delta > 0 and self.wheelbase > 0 and self.v_top > 0):
            raise BvphysError("delta, wheelbase and v_top must be > 0")
        check_top(self.v_max)
        object.__setattr__(self, "_w", _split(as_float64(self.weights), self.hidden, self.odd))

    @staticmethod
    def start(hidden: int = 4, odd: int = 2) -> FloatArray:
        """The designed start: the GRU's weights zero (its state stays 0), the first
        integrator a low-pass of the gradient (gate ``sig(1) = 0.73`` per step), the
        speed falling with the mean reading, ``v_top sig(-4 tanh((m - 2) / 2))`` (3.8 in
        the dark, 0.4 at S = 3.3, 0.2 at the peak 4), the turn ``omega = 4 q_1`` (towards
        the brighter side); the other integrators idle."""
        w = np.zeros(theta_size(hidden, odd))
        ca = 3 * hidden * (INPUTS + hidden + 1) + odd * hidden
        w[ca] = 1.0  # the first gate's bias
        uv = ca + odd + hidden
        w[uv] = -4.0  # the speed on the mean reading
        kk = uv + INPUTS + 1 + odd * hidden
        w[kk] = 4.0
        return w

    # -- the protocol ---------------------------------------------------------------
    def init(self, readings: FloatArray, h: float) -> RecurrentState:
        """The memory before the first step: ``e = 0``, ``q = 0`` (``B`` from readings)."""
        b = np.asarray(readings).shape[0]
        return RecurrentState(np.zeros((b, self.hidden)), np.zeros((b, self.odd)))

    def act(
        self, state: RecurrentState, readings: FloatArray, h: float
    ) -> tuple[FloatArray, RecurrentState]:
        """Wheel commands ``(B, 2)`` from the readings ``(B, 2)`` and the new memory."""
        w = self._w  # type: ignore[attr-defined]
        s = as_float64(readings)
        m = 0.5 * (s[:, 0] + s[:, 1])
        g = (s[:, 0] - s[:, 1]) / self.delta
        x = np.stack([np.tanh(0.5 * (m - 2.0)), np.tanh(0.25 * g) ** 2], axis=1)
        e = state.e
        z = _sig(x @ w.wz.T + e @ w.uz.T + w.bz)
        r = _sig(x @ w.wr.T + e @ w.ur.T + w.br)
        n = np.tanh(x @ w.wn.T + r * (e @ w.un.T) + w.bn)
        e = (1.0 - z) * n + z * e
        a = _sig(e @ w.ga.T + w.ca)
        q = a * state.q + (1.0 - a) * g[:, None]
        v = self.v_top * _sig(e @ w.wv + x @ w.uv + w.bv)
        omega = np.sum((e @ w.gk.T + w.kk) * q, axis=1)
        half = 0.5 * self.wheelbase * omega
        return np.stack([v - half, v + half], axis=1), RecurrentState(e, q)

    # -- capabilities -----------------------------------------------------------------
    @property
    def theta(self) -> FloatArray:
        """The learnt parameters ``(P,)`` (capability ``parameters``)."""
        return as_float64(self.weights)

    @property
    def bounds(self) -> FloatArray:
        """``(P, 2)``: every weight in ``[-8, 8]`` (a sigmoid or tanh saturates well
        inside it)."""
        return np.tile([-8.0, 8.0], (len(self.weights), 1))

    def with_theta(self, theta: FloatArray) -> RecurrentController:
        """The same network with parameters ``theta (P,)``."""
        return RecurrentController(
            self.hidden,
            self.odd,
            tuple(float(v) for v in as_float64(theta)),
            self.delta,
            self.wheelbase,
            self.v_top,
            self.v_max,
            self.name,
            dict(self.meta),
        )

    def top_speed(self, lo: float, hi: float) -> float:
        """The fastest wheel command it can give (speed units; capability
        ``top_speed``): the body's ``v_max`` bounds it anyway."""
        return float(self.v_max if self.v_max is not None else 2 * self.v_top)

    def body_needs(self) -> dict[str, float]:
        """The body its features and turn are written for (capability ``body``)."""
        out = {"delta": self.delta, "wheelbase": self.wheelbase}
        return out | ({} if self.v_max is None else {"v_max": self.v_max})

    def state_bytes(self, b: int) -> int:
        """Bytes of the memory of ``b`` vehicles (capability ``state_bytes``)."""
        return 8 * b * (self.hidden + self.odd)

    def to_json(self) -> dict[str, Any]:
        """The controller file's form (capability ``json``)."""
        out: dict[str, Any] = {
            "type": "recurrent",
            "hidden": self.hidden,
            "odd": self.odd,
            "weights": list(self.weights),
            "delta": self.delta,
            "wheelbase": self.wheelbase,
            "v_top": self.v_top,
            "v_max": self.v_max,
        }
        return out | ({"meta": self.meta} if self.meta else {})

    @classmethod
    def from_json(cls, data: dict[str, Any], world: Any = None) -> RecurrentController:
        """``{"type": "recurrent", "hidden", "odd", "weights", ...}`` (`to_json`);
        without ``weights``, the designed start (`start`); the body from ``world``
        where the file does not say it."""
        keys = ("hidden", "odd", "weights", "delta", "wheelbase", "v_top", "v_max")
        check_keys(data, keys, "", "recurrent")
        hidden, odd = data.get("hidden", cls.hidden), data.get("odd", cls.odd)
        for key, val in (("hidden", hidden), ("odd", odd)):
            if isinstance(val, bool) or not isinstance(val, int):
                raise BvphysError(f"{key} must be an integer, got {val!r}")
        body = world.vehicle if world is not None else VehicleParams()
        return cls(
            hidden,
            odd,
            numbers(data["weights"], "", "weights") if "weights" in data else (),
            number(data.get("delta", body.delta), "", "delta"),
            number(data.get("wheelbase", body.wheelbase), "", "wheelbase"),
            number(data.get("v_top", cls.v_top), "", "v_top"),
            optional_number(data, "v_max", "") if "v_max" in data else cls.v_max,
            meta=dict(data.get("meta", {})),
        )

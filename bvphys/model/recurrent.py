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
  2)`` (speed units), which the body clips to ``[0, v_max]`` like every ladder class;
* with **feedback** (``feedback = True``), its own last wheels ``c = (c_l, c_r)`` (clipped
  as the body clips them) are inputs too: the forward speed ``(c_l + c_r) / (2 v_top)``
  and ``tanh(g / 4) tanh(dtheta)`` (a product of two odd parts: even) join ``x``, and
  the last step's turn ``dtheta = (c_r - c_l) h / d`` (rad; odd) is carried into the
  integrators, ``q' += (G_r e + c_r) dtheta`` (even gains times an odd turn), so that
  the memory can follow its own rotation (path integration is learnt, not written in).

Swapping the sensors therefore leaves ``e`` and ``v`` as they are and negates ``q`` and
``omega`` (and ``dtheta``, which swaps the last wheels): the wheels swap exactly (bit
for bit: the features are exact under the swap), the mirror symmetry a steering class
has, by construction, not learnt (a learnt handedness fooled one rung before). It knows
nothing of the field's formula, sigma or where the source is. Its parameters ``theta``
(one flat vector, `theta_size`) are what CMA-ES learns through the trainer
(capability ``parameters``) and what `bvphys.learn.imitation` fits to the seeker's
wheels; its start (`RecurrentController.start`) is a plain steering vehicle: constant
speed, turning towards the brighter side on a filtered gradient, the recurrent weights
zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.controllers import check_top
from bvphys.model.floats import as_float64
from bvphys.model.jsonform import check_keys, number, numbers, optional_number
from bvphys.model.params import VehicleParams

FloatArray = NDArray[np.float64]

#: Even inputs per step (the two mirror-even features of the readings); with feedback,
#: two more (the last forward speed, and the product of the gradient's and the last
#: turn's odd features).
INPUTS = 2
FEEDBACK_INPUTS = 4


def layout(
    hidden: int, odd: int, feedback: bool = False
) -> tuple[tuple[str, tuple[int, ...]], ...]:
    """The flat parameter vector's blocks in order, ``(name, shape)`` each: the GRU's
    ``wz, uz, bz, wr, ur, br, wn, un, bn`` (``(H, I), (H, H), (H,)`` three times, ``I``
    the even inputs), the odd gates ``ga (K, H), ca (K,)``, the speed ``wv (H,), uv
    (I,), bv (1,)``, the turn gains ``gk (K, H), kk (K,)`` and, with ``feedback``, the
    turn's carry into the integrators ``gr (K, H), cr (K,)``. The one source of the
    order for every implementation (`step` on numpy or torch arrays)."""
    h, k = hidden, odd
    i = FEEDBACK_INPUTS if feedback else INPUTS
    gru = (("w", (h, i)), ("u", (h, h)), ("b", (h,)))
    out = tuple((n + g, shape) for g in "zrn" for n, shape in gru)
    out += (
        ("ga", (k, h)),
        ("ca", (k,)),
        ("wv", (h,)),
        ("uv", (i,)),
        ("bv", (1,)),
        ("gk", (k, h)),
        ("kk", (k,)),
    )
    return out + ((("gr", (k, h)), ("cr", (k,))) if feedback else ())


def theta_size(hidden: int, odd: int, feedback: bool = False) -> int:
    """Parameters of a network of ``hidden`` even units and ``odd`` integrators: the
    GRU ``3 H (I + H + 1)``, the gates ``K (H + 1)``, the speed ``H + I + 1``, the
    turn gains ``K (H + 1)`` and, with ``feedback``, the carry ``K (H + 1)``; ``I`` = 2,
    or 4 with feedback (`layout`)."""
    return sum(int(np.prod(shape)) for _, shape in layout(hidden, odd, feedback))


def split(theta: Any, hidden: int, odd: int, feedback: bool = False) -> dict[str, Any]:
    """The blocks of ``theta (P,)`` by name (`layout`), views reshaped, or of rows
    ``theta (B, P)`` (one vehicle's parameters a row: each block ``(B, *shape)``);
    ``theta`` a numpy array or anything with ``reshape`` and slices (a torch tensor)."""
    at, out = 0, {}
    lead = tuple(theta.shape[:-1])
    for name, shape in layout(hidden, odd, feedback):
        n = int(np.prod(shape))
        out[name] = theta[..., at : at + n].reshape(lead + shape)
        at += n
    return out


def step(
    xp: Any,
    w: dict[str, Any],
    ctrl: RecurrentController,
    state: RecurrentState,
    s: Any,
    h: float,
) -> tuple[Any, RecurrentState]:
    """One step of the network (module docstring) on the arrays of ``xp`` (``numpy``,
    or ``torch`` for the imitation trainer's gradients): readings ``s (B, 2)``, blocks
    ``w`` (`split`: shared by every vehicle, or a row each), memory ``state``; returns
    the commands ``(B, 2)`` (before the body's clip) and the new memory. The one
    implementation of the step."""

    def sig(x: Any) -> Any:
        return 0.5 * (1.0 + xp.tanh(0.5 * x))  # the logistic function, overflow-free

    def lin(x: Any, a: Any) -> Any:  # x (B, I) through a (O, I), or each row its own (B, O, I)
        return x @ a.T if a.ndim == 2 else xp.einsum("bi,boi->bo", x, a)

    def dot(x: Any, a: Any) -> Any:  # x (B, I) with a (I,), or each row its own (B, I)
        return x @ a if a.ndim == 1 else (x * a).sum(1)

    m = 0.5 * (s[:, 0] + s[:, 1])
    g = (s[:, 0] - s[:, 1]) / ctrl.delta
    tg = xp.tanh(0.25 * g)
    feats = [xp.tanh(0.5 * (m - 2.0)), tg * tg]
    if ctrl.feedback:
        c: Any = state.c
        turned = (c[:, 1] - c[:, 0]) * (h / ctrl.wheelbase)  # the last step's turn (rad)
        feats += [0.5 * (c[:, 0] + c[:, 1]) / ctrl.v_top, tg * xp.tanh(turned)]
    x = xp.stack(feats, 1)
    e = state.e
    z = sig(lin(x, w["wz"]) + lin(e, w["uz"]) + w["bz"])
    r = sig(lin(x, w["wr"]) + lin(e, w["ur"]) + w["br"])
    n = xp.tanh(lin(x, w["wn"]) + r * lin(e, w["un"]) + w["bn"])
    e = (1.0 - z) * n + z * e
    a = sig(lin(e, w["ga"]) + w["ca"])
    q = a * state.q + (1.0 - a) * g[:, None]
    if ctrl.feedback:
        q = q + (lin(e, w["gr"]) + w["cr"]) * turned[:, None]
    v = ctrl.v_top * sig(dot(e, w["wv"]) + dot(x, w["uv"]) + w["bv"][..., 0])
    omega = ((lin(e, w["gk"]) + w["kk"]) * q).sum(1)
    half = 0.5 * ctrl.wheelbase * omega
    commands = xp.stack([v - half, v + half], 1)
    carried = None
    if ctrl.feedback:
        carried = xp.clip(commands, 0.0, ctrl.v_max)  # the wheels the body turns
    return commands, RecurrentState(e, q, carried)


def _check_finite(weights: Any) -> None:
    """Refuse weights that are not all finite (one network's, or a stack of rows)."""
    if not np.all(np.isfinite(weights)):
        raise BvphysError("a recurrent controller's weights must be finite numbers")


@dataclass(frozen=True)
class RecurrentState:
    """The memory of B vehicles: the even GRU state ``e (B, H)``, the odd
    integrators ``q (B, K)`` and, with feedback, the last wheels ``c (B, 2)`` (speed
    units, clipped as the body clips them; else None)."""

    e: FloatArray
    q: FloatArray
    c: FloatArray | None = None


@dataclass(frozen=True)
class RecurrentController:
    """A learnt-memory vehicle (module docstring): ``hidden`` even GRU units, ``odd``
    gradient integrators, parameters ``weights`` (`theta_size` of them; default:
    the plain steering start), ``delta`` and ``wheelbase`` the body its features and
    turn are written for (length units), ``v_top`` its speed scale and ``v_max`` the
    body's top wheel speed (speed units; the ladder's body: 4); with ``feedback``, its
    own last wheels are inputs too (the forward speed an even feature, the turn carried
    into the odd integrators: ``q' += (G_r e + c_r) dtheta``, ``dtheta`` the last
    step's turn in rad)."""

    hidden: int = 4
    odd: int = 2
    weights: tuple[float, ...] = ()
    delta: float = 0.1
    wheelbase: float = 0.045
    v_top: float = 4.0
    v_max: float | None = 4.0
    name: str = "recurrent"
    meta: dict[str, Any] = field(default_factory=dict, compare=False)
    feedback: bool = False

    def __post_init__(self) -> None:
        if not (1 <= self.hidden <= 64 and 1 <= self.odd <= 8):
            raise BvphysError(
                f"a recurrent controller has 1-64 hidden units and 1-8 integrators, got "
                f"{self.hidden} and {self.odd}"
            )
        if not isinstance(self.feedback, bool):
            raise BvphysError(f"feedback must be true or false, got {self.feedback!r}")
        n = theta_size(self.hidden, self.odd, self.feedback)
        if not self.weights:
            start = self.start(self.hidden, self.odd, self.feedback)
            object.__setattr__(self, "weights", tuple(start))
        if len(self.weights) != n:
            raise BvphysError(
                f"a recurrent controller of {self.hidden} units and {self.odd} integrators "
                f"{'with' if self.feedback else 'without'} feedback has {n} weights, got "
                f"{len(self.weights)}"
            )
        _check_finite(self.weights)
        if not (self.delta > 0 and self.wheelbase > 0 and self.v_top > 0):
            raise BvphysError("delta, wheelbase and v_top must be > 0")
        check_top(self.v_max)
        blocks = split(as_float64(self.weights), self.hidden, self.odd, self.feedback)
        object.__setattr__(self, "_w", blocks)

    @classmethod
    def for_world(cls, world: Any, **overrides: Any) -> RecurrentController:
        """The network written for ``world``'s body: its ``delta`` and ``wheelbase``, and
        its ``v_max`` where it sets one (else the class's, 4); ``overrides`` replace any
        field (``hidden``, ``odd``, ``feedback``, ``weights``)."""
        veh = world.vehicle
        body: dict[str, Any] = {"delta": veh.delta, "wheelbase": veh.wheelbase}
        if veh.v_max is not None:
            body["v_max"] = veh.v_max
        return cls(**(body | overrides))

    @staticmethod
    def start(hidden: int = 4, odd: int = 2, feedback: bool = False) -> FloatArray:
        """The designed start: the GRU's weights zero (its state stays 0), the first
        integrator a low-pass of the gradient (gate ``sig(1) = 0.73`` per step), the
        speed falling with the mean reading, ``v_top sig(-4 tanh((m - 2) / 2))`` (3.8 in
        the dark, 0.4 at S = 3.3, 0.2 at the peak 4), the turn ``omega = 4 q_1`` (towards
        the brighter side); the other integrators idle, no feedback weight."""
        w = np.zeros(theta_size(hidden, odd, feedback))
        blocks = split(w, hidden, odd, feedback)  # views of w
        blocks["ca"][0] = 1.0  # the first gate's bias
        blocks["uv"][0] = -4.0  # the speed on the mean reading
        blocks["kk"][0] = 4.0  # the turn on the first integrator
        return w

    # -- the protocol ---------------------------------------------------------------
    def init(self, readings: FloatArray, h: float) -> RecurrentState:
        """The memory before the first step: ``e = 0``, ``q = 0`` and, with feedback,
        the wheels at rest ``c = 0`` (``B`` from readings)."""
        b = np.asarray(readings).shape[0]
        c = np.zeros((b, 2)) if self.feedback else None
        return RecurrentState(np.zeros((b, self.hidden)), np.zeros((b, self.odd)), c)

    def act(
        self, state: RecurrentState, readings: FloatArray, h: float
    ) -> tuple[FloatArray, RecurrentState]:
        """Wheel commands ``(B, 2)`` from the readings ``(B, 2)`` and the new memory
        (`step` on numpy arrays)."""
        return step(np, self._w, self, state, as_float64(readings), h)  # type: ignore[attr-defined]

    # -- capabilities -----------------------------------------------------------------
    def stack(self, thetas: FloatArray, repeats: int) -> RecurrentBatch:
        """``M * repeats`` vehicles of this network, candidate ``m``'s parameters
        ``thetas[m] (P,)`` on rows ``m * repeats ...`` (capability ``stack``: one CMA-ES
        generation as one run)."""
        t = as_float64(thetas)
        n = theta_size(self.hidden, self.odd, self.feedback)
        if t.ndim != 2 or t.shape[1] != n:
            raise BvphysError(f"stacked recurrent parameters must be (M, {n}), got {t.shape}")
        _check_finite(t)
        return RecurrentBatch(self, np.repeat(t, repeats, axis=0))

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
        weights = tuple(float(v) for v in as_float64(theta))
        return replace(self, weights=weights, meta=dict(self.meta))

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
        return 8 * b * (self.hidden + self.odd + (2 if self.feedback else 0))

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
        out |= {"feedback": True} if self.feedback else {}
        return out | ({"meta": self.meta} if self.meta else {})

    @classmethod
    def from_json(cls, data: dict[str, Any], world: Any = None) -> RecurrentController:
        """``{"type": "recurrent", "hidden", "odd", "weights", ...}`` (`to_json`);
        without ``weights``, the designed start (`start`); the body from ``world``
        where the file does not say it."""
        keys = ("hidden", "odd", "weights", "delta", "wheelbase", "v_top", "v_max", "feedback")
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
            feedback=data.get("feedback", False),  # checked as the constructor checks it
        )


@dataclass(frozen=True)
class RecurrentBatch:
    """B recurrent vehicles of one architecture (``base``), each its own parameters, a
    row of ``thetas (B, P)`` (`RecurrentController.stack`); it steps as ``base`` does,
    row by row (`step` with a row of blocks each)."""

    base: RecurrentController
    thetas: FloatArray = field(compare=False)

    def __post_init__(self) -> None:
        b = self.base
        object.__setattr__(self, "_w", split(self.thetas, b.hidden, b.odd, b.feedback))

    @property
    def name(self) -> str:
        return self.base.name

    def init(self, readings: FloatArray, h: float) -> RecurrentState:
        """As `RecurrentController.init`; the rows of ``readings (B, 2)`` are the
        batch's."""
        if np.asarray(readings).shape[0] != self.thetas.shape[0]:
            raise BvphysError(
                f"a recurrent batch of {self.thetas.shape[0]} rows got "
                f"{np.asarray(readings).shape[0]} vehicles"
            )
        return self.base.init(readings, h)

    def act(
        self, state: RecurrentState, readings: FloatArray, h: float
    ) -> tuple[FloatArray, RecurrentState]:
        """Wheel commands ``(B, 2)``, each row by its own parameters, and the memory."""
        return step(np, self._w, self.base, state, as_float64(readings), h)  # type: ignore[attr-defined]

    def top_speed(self, lo: float, hi: float) -> float:
        return self.base.top_speed(lo, hi)

    def body_needs(self) -> dict[str, float]:
        return self.base.body_needs()

    def state_bytes(self, b: int) -> int:
        return self.base.state_bytes(b)

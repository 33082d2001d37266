"""The controller protocol: the contract a vehicle's decision implements, and the
capabilities a class may add (gymnax / brax shape: frozen parameters, an explicit state).

A controller is an object with two methods, nothing else required (no base class)::

    init(readings (B, 2), h) -> state
    act(state, readings (B, 2), h) -> (wheels (B, 2), state)

``readings`` are the noisy readings ``(left, right)`` of B vehicles (stimulus units, eqs.
1-2), ``h`` the control step (time units), ``wheels`` the commanded wheel speeds ``(left,
right)`` (speed units) before the body clips them to ``[0, v_max]``. ``init`` gets the
readings of the first step (the same ones the first ``act`` gets) and returns the
class's own state: None for a memoryless F(s), an array, or a frozen dataclass (or
tuple, dict) of batch-first arrays (`bvphys.model.tree`); nothing outside the class
looks inside it. ``act`` must not change the state it is given unless the class owns it
(a compiled twin may update its own buffers in place, `bvphys.kernels.seeker`).

**Capabilities** are declared by having the methods (or attributes) below and are looked
up with `has` / `require`, never with ``isinstance``; a class that lacks what
a caller needs is refused with one line naming the capability.

- `start` (what the class has ``init_start(Start) -> state``): a start that knows more than
  the first readings (a settled filter; the seeker's dead reckoning); preferred over
  ``init`` where present
- `connection` (what the class has ``F, dF, d2F`` of ``s`` (any shape)): the sde backend,
  the moment equations, the equilibrium of Fig. 2
- `top_speed` (what the class has ``top_speed(lo, hi) -> float``): the physics backend's
  lanes and sub-steps with obstacles
- `parameters` (what the class has ``theta (P,)``, ``bounds (P, 2)``, ``with_theta(theta) ->
  controller``): the trainer's CMA-ES
- `stack` (what the class has ``stack(thetas (M, P), repeats)``): one batch for M candidates
  (else each candidate runs on its own)
- `json` (what the class has ``to_json() -> dict``): controller files
- `body` (what the class has ``body_needs() -> dict``): the body it was made for (``v_max``,
  ``delta``, ``wheelbase``), used and checked wherever it drives
- `dead_` (what the class has ``dead_reckoned(state) -> (B, 2)``): the ladder's
  dead-reckoning error
- `reckoning`: (its estimate against the truth)
- `state_bytes` (what the class has ``state_bytes(B) -> int``): a command's memory estimate,
  checked before it runs

An optional attribute ``wiring`` (``"ipsilateral"``, the default, or
``"contralateral"``) says how readings map to wheels (the sde backend needs
ipsilateral); ``name`` is the label a report shows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.floats import as_float64
from bvphys.model.params import NoiseParams

FloatArray = NDArray[np.float64]


class Controller(Protocol):
    """What a controller implements (module docstring): ``init`` and ``act``."""

    def init(self, readings: FloatArray, h: float) -> Any:
        """The state at the start from the first readings ``(B, 2)``."""
        ...

    def act(self, state: Any, readings: FloatArray, h: float) -> tuple[FloatArray, Any]:
        """``(wheels (B, 2), new state)`` from this step's readings ``(B, 2)``."""
        ...


class ConnectionFunction(Protocol):
    """Capability ``connection``: an analytic connection function and its derivatives,
    each of an array ``s`` of any shape (stimulus units) to that shape (speed units)."""

    def F(self, s: FloatArray) -> FloatArray: ...

    def dF(self, s: FloatArray) -> FloatArray: ...

    def d2F(self, s: FloatArray) -> FloatArray: ...


@dataclass(frozen=True)
class Start:
    """What B vehicles know when they stand at their start, for ``init_start``.

    Attributes:
        readings: ``(B, 2)`` the first noisy readings (those the first ``act`` gets).
        true: ``(B, 2)`` the noise-free readings at the start poses (stimulus units).
        poses: ``(B, 3)`` the start poses (a dead-reckoning vehicle knows them).
        sigma: ``(B,)`` the noise intensities of the run (eqs. 1-2).
        noise: the noise form ``g(s)``.
        h: the control step (time units).
        settle: ``settle() -> (B, 2)`` standard normals from the run's settling stream
            (a settled filter's start; draw it once, and only if needed: a run that does
            not call it has the same step noise).
    """

    readings: FloatArray
    true: FloatArray
    poses: FloatArray
    sigma: FloatArray
    noise: NoiseParams
    h: float
    settle: Callable[[], FloatArray]

    @property
    def batch_size(self) -> int:
        return int(self.readings.shape[0])


#: capability -> (the attributes that declare it, what it is for)
CAPABILITIES: dict[str, tuple[tuple[str, ...], str]] = {
    "start": (("init_start",), "a start from what the vehicle knows at its start pose"),
    "connection": (("F", "dF", "d2F"), "an analytic connection function F(s) with F' and F''"),
    "top_speed": (("top_speed",), "the top wheel speed it commands over a range of readings"),
    "parameters": (("theta", "bounds", "with_theta"), "learnable parameters (theta, bounds)"),
    "stack": (("stack",), "one batch of many parameter vectors"),
    "json": (("to_json",), "a JSON form (to_json) for controller files"),
    "body": (("body_needs",), "the body it was made for"),
    "dead_reckoning": (("dead_reckoned",), "a position estimate of its own"),
    "state_bytes": (("state_bytes",), "the memory its state takes for B vehicles"),
}


def has(controller: Any, capability: str) -> bool:
    """Whether ``controller`` declares ``capability`` (`CAPABILITIES`)."""
    attrs, _ = CAPABILITIES[capability]
    return all(getattr(controller, a, None) is not None for a in attrs)


def label(controller: Any) -> str:
    """The name a report gives ``controller``: its ``name``, else its class's."""
    name = getattr(controller, "name", None)
    return name if isinstance(name, str) else type(controller).__name__


def require(controller: Any, capability: str, needed_by: str, fix: str = "") -> None:
    """Refuse, in one line, a controller that lacks ``capability`` for ``needed_by``
    (``fix``: what to do instead)."""
    if not has(controller, capability):
        attrs, what = CAPABILITIES[capability]
        raise BvphysError(
            f"{needed_by} needs {what} (capability {capability!r}: {', '.join(attrs)}); "
            f"the {label(controller)} controller has none" + (f": {fix}" if fix else "")
        )


def wiring(controller: Any) -> str:
    """``ipsilateral`` (the default: each sensor drives its own wheel) or
    ``contralateral``."""
    w = getattr(controller, "wiring", "ipsilateral")
    return w if isinstance(w, str) else "ipsilateral"


def start_state(controller: Any, start: Start) -> Any:
    """The controller's first state: ``init_start(start)`` where the class has it, else
    ``init(start.readings, start.h)`` (the protocol's minimum)."""
    if has(controller, "start"):
        return controller.init_start(start)
    for name in ("init", "act"):
        if not callable(getattr(controller, name, None)):
            raise BvphysError(
                f"a controller needs init(readings, h) and act(state, readings, h); "
                f"{label(controller)} has no {name}"
            )
    return controller.init(start.readings, start.h)


def checked_wheels(wheels: Any, b: int, who: Any) -> FloatArray:
    """The wheel commands an ``act`` returned as a float64 ``(B, 2)`` array, or a one-line
    refusal naming the controller (a user's class may return anything)."""
    w = as_float64(wheels)
    if w.shape != (b, 2):
        raise BvphysError(
            f"the {label(who)} controller's act returned wheels of shape {w.shape}; "
            f"act must return ((B, 2) = ({b}, 2) wheel speeds, state)"
        )
    return w

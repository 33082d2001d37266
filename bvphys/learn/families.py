"""What the trainer trains: a family of controllers indexed by parameters ``theta (P,)``.

* `RBFFamily` — the paper's RBF of eq. (6) in a parametrisation
  (`bvphys.learn.objective`: ``rbf`` or ``monotone`` weights, optionally the
  filter's log tau); its M candidates run as one batch (an
  `RBFBatch`);
* `OwnFamily` — any controller that declares ``theta``, ``bounds`` and
  ``with_theta`` (capability ``parameters``, `bvphys.model.protocol`): a class of
  one's own, trained by CMA-ES (or SPSA) with no edit to bvphys. Its M candidates run
  as one batch where the class can ``stack`` them, else each on its own, every one on
  the same episodes (the same starts, the same generator state: common random numbers).

Both give the returns of candidates ``theta (M, P)`` on E shared episodes, the
controller of a parameter vector, and the history's entries of it.
"""

from __future__ import annotations

import copy
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from bvphys.io.training import TrainParams
from bvphys.learn.objective import (
    controller_returns,
    episode_returns,
    split_theta,
    start_weights,
    theta_of,
)
from bvphys.model import registry
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.filters import SensorFilter
from bvphys.model.protocol import Controller, has, require
from bvphys.model.world import World

FloatArray = NDArray[np.float64]


class Family(Protocol):
    """What `bvphys.learn.trainer.Trainer` trains (module docstring)."""

    #: the start ``(P,)``
    theta0: FloatArray
    #: the history's name of a parameter vector's entries (``weights`` or ``theta``)
    key: str
    #: how many numbers that entry holds
    width: int

    def bounds(self) -> FloatArray | None:
        """``(P, 2)`` the search's bounds, or None for the optimiser's own."""
        ...

    def returns(
        self,
        world: World,
        theta: FloatArray,
        starts: FloatArray,
        sigmas: FloatArray,
        rng: np.random.Generator,
        params: TrainParams,
        h: float,
    ) -> tuple[FloatArray, FloatArray]:
        """``(returns (M, E), completed (M,))`` of candidates ``theta (M, P)``."""
        ...

    def controller(self, theta: FloatArray, meta: dict[str, Any] | None = None) -> Controller:
        """The controller of ``theta (P,)``."""
        ...

    def entry(self, theta: FloatArray) -> dict[str, Any]:
        """The history's entries of ``theta``."""
        ...

    def describe(self) -> dict[str, Any]:
        """What identifies the family in a checkpoint (its fingerprint and resume)."""
        ...


class RBFFamily:
    """The paper's RBF (module docstring), from the trainer's settings."""

    key = "weights"

    def __init__(self, params: TrainParams) -> None:
        self.params = params
        line = LinearController(params.init_slope, params.s_max)
        base = RBFController.fit_line(params.neurons, params.s_max, line)
        #: the sensor filter the controller starts with (learnt when ``learn_tau``)
        self.filter = None if params.filter_tau is None else SensorFilter(params.filter_tau)
        self.base = RBFController(base.centres, base.width, base.weights, filter=self.filter)
        w0 = start_weights(self.base, line, params.parametrisation)
        self.theta0 = theta_of(w0, params.parametrisation)
        if params.learn_tau:
            assert params.filter_tau is not None  # TrainParams refuses learn_tau without it
            self.theta0 = np.append(self.theta0, np.log(params.filter_tau))
        self.width = self.base.n

    def bounds(self) -> FloatArray | None:
        return None

    def split(self, theta: FloatArray) -> tuple[FloatArray, Any]:
        """Weights ``(..., N)`` and learnt taus ``(...,)`` (or None) of ``theta``."""
        p = self.params
        return split_theta(theta, self.base.n, p.parametrisation, p.learn_tau)

    def returns(
        self,
        world: World,
        theta: FloatArray,
        starts: FloatArray,
        sigmas: FloatArray,
        rng: np.random.Generator,
        params: TrainParams,
        h: float,
    ) -> tuple[FloatArray, FloatArray]:
        weights, taus = self.split(theta)
        return episode_returns(world, self.base, weights, starts, sigmas, rng, params, h, taus)

    def controller(self, theta: FloatArray, meta: dict[str, Any] | None = None) -> RBFController:
        w, tau = self.split(theta)
        filt = self.filter if tau is None else SensorFilter(float(tau))
        b = self.base
        return RBFController(b.centres, b.width, tuple(w), dict(meta or {}), filt)

    def entry(self, theta: FloatArray) -> dict[str, Any]:
        ctrl = self.controller(theta)
        out: dict[str, Any] = {"weights": list(ctrl.weights)}
        if ctrl.filter is not None:
            out["tau"] = ctrl.filter.tau
        return out

    def describe(self) -> dict[str, Any]:
        return {}


class OwnFamily:
    """A controller of one's own with the capability ``parameters`` (module docstring)."""

    key = "theta"

    def __init__(self, start: Controller) -> None:
        require(start, "parameters", "training a controller")
        self.start = start
        self.theta0 = np.array(start.theta, dtype=np.float64).ravel()  # type: ignore[attr-defined]
        self.width = self.theta0.size
        b = np.array(start.bounds, dtype=np.float64)  # type: ignore[attr-defined]
        if b.shape != (self.width, 2) or not np.all(b[:, 0] < b[:, 1]):
            from bvphys.errors import BvphysError

            raise BvphysError(
                f"the controller's bounds must be ({self.width}, 2) rows of (low, high), "
                f"low < high, got shape {b.shape}"
            )
        self._bounds = b

    def bounds(self) -> FloatArray | None:
        return self._bounds

    def controller(self, theta: FloatArray, meta: dict[str, Any] | None = None) -> Controller:
        ctrl: Controller = self.start.with_theta(np.asarray(theta, dtype=np.float64))  # type: ignore[attr-defined]
        return ctrl

    def returns(
        self,
        world: World,
        theta: FloatArray,
        starts: FloatArray,
        sigmas: FloatArray,
        rng: np.random.Generator,
        params: TrainParams,
        h: float,
    ) -> tuple[FloatArray, FloatArray]:
        e = starts.shape[0]
        if has(self.start, "stack"):
            ctrl = self.start.stack(np.asarray(theta, dtype=np.float64), e)  # type: ignore[attr-defined]
            return controller_returns(world, ctrl, theta.shape[0], starts, sigmas, rng, params, h)
        rows, done, last = [], [], rng
        for row in np.asarray(theta, dtype=np.float64):  # the M candidates, not the vehicles
            last = copy.deepcopy(rng)  # every candidate from the same generator state
            r, c = controller_returns(
                world, self.controller(row), 1, starts, sigmas, last, params, h
            )
            rows.append(r[0])
            done.append(c[0])
        rng.bit_generator.state = last.bit_generator.state  # on as one batch would draw
        return np.array(rows), np.array(done)

    def entry(self, theta: FloatArray) -> dict[str, Any]:
        return {"theta": [float(v) for v in theta]}

    def describe(self) -> dict[str, Any]:
        return {"controller": registry.to_json(self.start)}

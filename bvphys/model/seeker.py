"""The Bayesian seeker: the ladder's reference for what the sensors know (MODEL.md).

It knows the field's form and parameters (one source ``g0 / (1 + eta q)``, ``q = (x -
c)^T A (x - c)``), the noise form and intensity, its body (delta, d, v_max) and step h,
and its own commanded wheels; it does not know the source's centre ``c``. Its state is a
`SeekerState`:

- ```pose (B, 3)``` (meaning dead-reckoned pose ``(x, y, theta)``): length, rad
- ```sigma (B,)``` (meaning the noise intensity sigma it believes): stim sqrt(t)
- ```log_posterior``` (meaning ``(B, G)`` log posterior over ``c`` on a ``grid x grid``
  lattice of the prior box, row-major in y then x): (nats, max 0)

Each step (eqs. 1-2): at the sensor positions its pose estimate predicts, every cell's
centre predicts the readings ``S_c(x_l), S_c(x_r)``; the log posterior gains the two
Gaussian log likelihoods, standard deviation ``sd = sqrt(sigma^2 g(S_c)^2 / h +
model_sd^2)`` (``model_sd`` a floor: the source lies between cells, and sigma = 0 must
not divide by zero), and is shifted so that its maximum is 0. Policy: head for the
posterior mean (turn rate ``turn_gain`` times the heading error, speed scaled by the
error's cosine, none while facing away); speed ``v_max`` while the posterior is wide
(its spread, ``sqrt((var x + var y) / 2)``, above ``explore_sd``: moving gathers
information), else ``min(v_max, speed_gain * distance)``, slowing to a stop on the mean.
Wheels ``v -+ omega d / 2`` clipped to ``[0, v_max]``; the pose estimate advances by the
unicycle step of those wheels (exact on the kinematic backend; on physics, wheel servo
and friction make it drift; it knows no walls).

The prior is uniform on ``box`` (default ``[-6, 6]^2``, a scenario parameter). A better
policy (information-seeking) can only raise what this one reaches: its success is a
lower bound on the limit. This numpy code is the reference; the compiled twin
(`bvphys.kernels.seeker`) is held to it at 1e-9.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.drive import unicycle_step
from bvphys.model.floats import as_float64
from bvphys.model.jsonform import check_keys, number, numbers
from bvphys.model.params import MAX_LENGTH, NoiseParams, positive
from bvphys.model.protocol import Start
from bvphys.model.sensors import sensor_positions
from bvphys.model.stimulus import PAPER_ETA, PAPER_G0

FloatArray = NDArray[np.float64]

#: Most grid cells per side (the state is ``B x grid^2`` numbers).
MAX_GRID = 1001
#: The seeker's keys in a file (its beliefs and policy; the rest is the world's).
KEYS = (
    "g0",
    "eta",
    "A",
    "box",
    "grid",
    "turn_gain",
    "speed_gain",
    "explore_sd",
    "model_sd",
    "v_max",
)


@dataclass(frozen=True)
class SeekerState:
    """The seeker's state (module docstring): ``pose (B, 3)``, ``sigma (B,)``,
    ``log_posterior (B, G)``."""

    pose: FloatArray
    sigma: FloatArray
    log_posterior: FloatArray


@dataclass(frozen=True)
class BayesSeeker:
    """A grid posterior over the source's centre steering to its mean (module docstring).

    Attributes:
        g0, eta, A: the field it believes (stimulus units; 1 / length^2; 2x2 rows).
        noise: the noise form ``g(s)`` it believes (its intensity comes from the run).
        delta, wheelbase: its body (length units).
        v_max: its top wheel speed (speed units); it never commands more.
        box: the prior ``(x_min, x_max, y_min, y_max)`` (length units).
        grid: cells per side of the lattice (``grid^2`` hypotheses).
        turn_gain: turn rate per radian of heading error (1 / time).
        speed_gain: speed per unit distance to the mean once it is known (1 / time).
        explore_sd: posterior spread above which it drives at v_max (length units).
        model_sd: floor of a reading's standard deviation (stimulus units).
    """

    g0: float = PAPER_G0
    eta: float = PAPER_ETA
    A: tuple[tuple[float, float], tuple[float, float]] = ((1.0, 0.0), (0.0, 1.0))
    noise: NoiseParams = field(default_factory=NoiseParams)
    delta: float = 0.1
    wheelbase: float = 0.045
    v_max: float = 4.0
    box: tuple[float, float, float, float] = (-6.0, 6.0, -6.0, 6.0)
    grid: int = 97
    turn_gain: float = 8.0
    speed_gain: float = 2.0
    explore_sd: float = 0.3
    model_sd: float = 0.01

    def __post_init__(self) -> None:
        for name in ("g0", "eta", "delta", "wheelbase", "v_max", "turn_gain", "speed_gain"):
            positive(f"bayes {name}", getattr(self, name))
        positive("bayes model_sd", self.model_sd)
        if not (math.isfinite(self.explore_sd) and self.explore_sd >= 0):
            raise BvphysError(f"bayes explore_sd must be >= 0, got {self.explore_sd}")
        x0, x1, y0, y1 = (float(v) for v in self.box)
        if not (all(abs(v) <= MAX_LENGTH for v in (x0, x1, y0, y1)) and x0 < x1 and y0 < y1):
            raise BvphysError(
                f"bayes box must be [x_min, x_max, y_min, y_max] with min < max, got {self.box}"
            )
        object.__setattr__(self, "box", (x0, x1, y0, y1))
        if isinstance(self.grid, bool) or not (
            isinstance(self.grid, int) and 2 <= self.grid <= MAX_GRID
        ):
            raise BvphysError(f"bayes grid must be an integer in 2..{MAX_GRID}, got {self.grid!r}")
        a = as_float64(self.A)
        if a.shape != (2, 2) or not np.allclose(a, a.T) or np.any(np.linalg.eigvalsh(a) <= 0):
            raise BvphysError("bayes A must be a symmetric positive definite 2x2 matrix")
        object.__setattr__(self, "A", ((a[0, 0], a[0, 1]), (a[1, 0], a[1, 1])))

    @classmethod
    def for_world(cls, world: Any, **overrides: Any) -> BayesSeeker:
        """The seeker that knows ``world``'s first source's field, the noise form and the
        body (``v_max``: the body's, or 4 where it has none); ``overrides`` replace any
        field (a wrong ``g0``, another ``box``, ``grid``)."""
        src, veh = world.stimulus.sources[0], world.vehicle
        known: dict[str, Any] = {
            "g0": src.g0,
            "eta": src.eta,
            "A": src.A,
            "noise": world.noise,
            "delta": veh.delta,
            "wheelbase": veh.wheelbase,
            "v_max": veh.v_max if veh.v_max is not None else cls.v_max,
        }
        return cls(**(known | overrides))

    # -- the lattice ------------------------------------------------------------------
    def cells(self) -> tuple[FloatArray, FloatArray]:
        """``(G,)`` x and y of the hypotheses (length units), row-major in y then x
        (read-only: made once per seeker, used by every step)."""
        return self._lattice

    @cached_property
    def _lattice(self) -> tuple[FloatArray, FloatArray]:
        x0, x1, y0, y1 = self.box
        gx, gy = np.meshgrid(np.linspace(x0, x1, self.grid), np.linspace(y0, y1, self.grid))
        out = gx.ravel(), gy.ravel()
        for a in out:
            a.flags.writeable = False
        return out

    @property
    def size(self) -> int:
        """``G = grid^2``, the hypotheses per vehicle."""
        return self.grid * self.grid

    def predicted(self, points: FloatArray) -> FloatArray:
        """``(B, G)`` the stimulus each hypothesis predicts at ``points (B, 2)``."""
        gx, gy = self.cells()
        dx = points[:, :1] - gx
        dy = points[:, 1:] - gy
        (a11, a12), (_, a22) = self.A
        q = a11 * dx * dx + 2.0 * a12 * dx * dy + a22 * dy * dy
        return self.g0 / (1.0 + self.eta * q)

    # -- the protocol -----------------------------------------------------------------
    def init(self, readings: FloatArray, h: float) -> SeekerState:
        """Refused: the seeker dead-reckons from its start pose and believes the run's
        sigma, which the readings alone do not give (it starts with ``init_start``)."""
        raise BvphysError(
            "the Bayesian seeker dead-reckons from its start pose: start it with "
            "init_start(Start), as simulate and the environments do"
        )

    def init_start(self, start: Start) -> SeekerState:
        """The start poses ``(B, 3)`` (it knows where it stands), the run's sigma ``(B,)``
        and the flat prior (log 0 everywhere); it reads nothing before its first step."""
        b = start.batch_size
        return SeekerState(
            np.array(start.poses, dtype=np.float64),
            np.array(np.broadcast_to(start.sigma, (b,)), dtype=np.float64),
            np.zeros((b, self.size)),
        )

    def log_likelihood(self, state: SeekerState, readings: FloatArray, h: float) -> FloatArray:
        """``(B, G)`` the log likelihood of this step's readings ``(B, 2)`` (up to a
        constant) under every hypothesis, at the sensors the pose estimate places."""
        pose = state.pose
        xl, yl, xr, yr = sensor_positions(pose[:, 0], pose[:, 1], pose[:, 2], self.delta)
        sig = state.sigma[:, None]
        out = np.zeros((pose.shape[0], self.size))
        for px, py, s in ((xl, yl, readings[:, 0:1]), (xr, yr, readings[:, 1:2])):
            pred = self.predicted(np.stack([px, py], axis=1))
            var = (sig * self.noise.shape(pred)) ** 2 / h + self.model_sd**2
            out -= 0.5 * ((s - pred) ** 2 / var + np.log(var))
        return out

    def posterior_moments(self, logpost: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(mean x, mean y, spread)`` ``(B,)`` each of log posteriors ``(B, G)`` (max 0)."""
        gx, gy = self.cells()
        w = np.exp(logpost)
        total = w.sum(axis=1)
        mx, my = (w @ gx) / total, (w @ gy) / total
        var = ((w @ (gx * gx)) / total - mx * mx + (w @ (gy * gy)) / total - my * my) / 2
        return mx, my, np.sqrt(np.maximum(var, 0.0))

    def policy(
        self, pose: FloatArray, mx: FloatArray, my: FloatArray, spread: FloatArray
    ) -> FloatArray:
        """The wheel commands ``(B, 2)`` in ``[0, v_max]`` that head for ``(mx, my)``."""
        dx, dy = mx - pose[:, 0], my - pose[:, 1]
        err = np.arctan2(dy, dx) - pose[:, 2]
        err = np.arctan2(np.sin(err), np.cos(err))  # wrapped to [-pi, pi]
        near = np.minimum(self.v_max, self.speed_gain * np.hypot(dx, dy))
        v = np.where(spread > self.explore_sd, self.v_max, near) * np.maximum(np.cos(err), 0.0)
        half = 0.5 * self.turn_gain * err * self.wheelbase
        return np.clip(np.stack([v - half, v + half], axis=1), 0.0, self.v_max)

    def act(
        self, state: SeekerState, readings: FloatArray, h: float
    ) -> tuple[FloatArray, SeekerState]:
        """``(commands (B, 2), new state)``: the posterior updated with this step's
        readings, the policy's wheels, the pose estimate moved by them."""
        logpost = state.log_posterior + self.log_likelihood(state, readings, h)
        logpost -= logpost.max(axis=1, keepdims=True)
        mx, my, spread = self.posterior_moments(logpost)
        wheels = self.policy(state.pose, mx, my, spread)
        pose = unicycle_step(state.pose, wheels, self.wheelbase, h)
        return wheels, SeekerState(pose, state.sigma, logpost)

    def estimate(self, state: SeekerState) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(mean x, mean y, spread)`` ``(B,)`` of the posterior in ``state``."""
        return self.posterior_moments(state.log_posterior)

    def state_bytes(self, b: int) -> int:
        """Bytes of B vehicles' state: the posterior (``B x grid^2`` float64) and the pose
        (capability ``state_bytes``)."""
        return 8 * b * (self.size + 4)

    def dead_reckoned(self, state: SeekerState) -> FloatArray:
        """``(B, 2)`` where it believes it is (capability ``dead_reckoning``)."""
        return np.array(state.pose[:, :2])

    def top_speed(self, lo: float, hi: float) -> float:
        """Its top wheel speed ``v_max``: it never commands more (capability
        ``top_speed``)."""
        return self.v_max

    def body_needs(self) -> dict[str, float]:
        """A body whose top wheel speed is its ``v_max`` (capability ``body``)."""
        return {"v_max": self.v_max}

    @property
    def name(self) -> str:
        return "bayes"

    @classmethod
    def from_json(cls, data: dict[str, Any], world: Any = None) -> BayesSeeker:
        """``{"type": "bayes"}`` with optional beliefs and policy (`KEYS`); what the
        file leaves out it knows from ``world`` (default: the paper's,
        `for_world`)."""
        from bvphys.model.world import World

        source = ""
        check_keys(data, KEYS, source, "bayes")
        over: dict[str, Any] = {}
        for key in KEYS:
            if key not in data:
                continue
            value = data[key]
            if key == "grid":
                if isinstance(value, bool) or not isinstance(value, int):
                    raise BvphysError(f"grid must be an integer, got {value!r}")
                over[key] = value
            elif key == "box":
                over[key] = numbers(value, source, "box")
                if len(over[key]) != 4:
                    raise BvphysError("box must be [x_min, x_max, y_min, y_max]")
            elif key == "A":
                rows = value if isinstance(value, list) and len(value) == 2 else None
                if rows is None:
                    raise BvphysError("A must be [[a11, a12], [a21, a22]]")
                over[key] = tuple(numbers(r, source, "A's rows") for r in rows)
            else:
                over[key] = number(value, source, key)
        return cls.for_world(world or World(), **over)

    def to_json(self) -> dict[str, Any]:
        out = {
            "type": "bayes",
            "g0": self.g0,
            "eta": self.eta,
            "A": [list(r) for r in self.A],
            "box": list(self.box),
            "grid": self.grid,
            "turn_gain": self.turn_gain,
            "speed_gain": self.speed_gain,
            "explore_sd": self.explore_sd,
            "model_sd": self.model_sd,
            "v_max": self.v_max,
        }
        return out

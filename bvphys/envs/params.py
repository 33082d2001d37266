"""Settings of the Gymnasium environments, validated at construction.

Every option is picked by name; an unknown value names the choices. ``None`` for
``filter_tau`` and ``start`` means "the objective's default" (table in
`bvphys.envs.braitenberg`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from bvphys.errors import BvphysError
from bvphys.model.filters import FILTER_STARTS, SensorFilter, filter_of
from bvphys.model.params import MAX_LENGTH, MAX_SIGMA, choice, steps_for
from bvphys.model.world import World
from bvphys.sim.backends import body_names

OBJECTIVES = ("reach", "paper")
ACTION_MODES = ("unicycle", "wheels", "rbf", "speeds")
STARTS = ("ring", "square")

#: reach objective: reward per unit rise of the true stimulus (1 / stimulus unit)
REACH_SCALE = 10.0
#: reach objective: bonus at t_f when the true stimulus is >= SUCCESS_THRESHOLD
REACH_BONUS = 10.0
#: the objectives' default filter time constants (time units; 0 = raw readings)
DEFAULT_TAU = {"reach": 0.5, "paper": 0.0}
#: the objectives' default start distributions
DEFAULT_START = {"reach": "ring", "paper": "square"}
#: ring starts: distance from the source (length units), as in the RL probe of issue 18
RING = (2.0, 3.2)
#: observations are clipped to +-OBS_LIMIT (finite Box bounds; far beyond any reading)
OBS_LIMIT = 100.0
#: scale of the left-right difference in the observation (1 / stimulus unit)
DIFF_SCALE = 5.0


@dataclass(frozen=True)
class EnvParams:
    """Settings of the environments.

    Attributes:
        sigma: sensor noise intensity (eqs. 1-2), 0 <= sigma <= MAX_SIGMA.
        h: time step (time units); t_f: episode length (time units).
        v_max: top wheel / forward speed (speed units); turn_max: top turn rate of the
            unicycle mode (rad per time unit); w_max: RBF weight bound of the rbf mode.
        objective: ``reach`` (default) or ``paper``.
        action_mode: ``unicycle`` (default), ``wheels``, ``rbf`` or ``speeds`` (the wheel
            speeds themselves, float64: where a controller plugs in exactly).
        filter_tau: low-pass time constant of the observed readings (time units; 0 = raw,
            None = the objective's default: 0.5 for reach, 0 for paper).
        filter_start: ``settled`` or ``raw`` (`bvphys.model.filters`).
        time_left: append the fraction of the episode left to the observation.
        include_pose: append the true pose (relative to the source, theta / pi).
        start: ``ring`` or ``square`` (None = the objective's default).
        backend: a backend with a body (`bvphys.sim.backends.body_names`:
            ``kinematic`` or ``physics``).
        start_half_width, heading_spread: the square start (length units, radians).
        start_pose: ``(x, y, theta)``: every episode starts there (e.g. Table II's, for
            evaluation callbacks), instead of the start distribution.
        world: the stimulus, body and noise form.
        engine: ``auto`` (the compiled step noise, and a controller adapter's compiled
            actor) or ``numpy`` (the reference), as `bvphys.sim.simulate`'s numpy
            loop has them.
    """

    sigma: float = 0.08
    h: float = 0.05
    t_f: float = 8.0
    v_max: float = 4.0
    turn_max: float = 3.0
    w_max: float = 10.0
    objective: str = "reach"
    action_mode: str = "unicycle"
    filter_tau: float | None = None
    filter_start: str = "settled"
    time_left: bool = True
    include_pose: bool = False
    start: str | None = None
    backend: str = "kinematic"
    start_half_width: float = 3.0
    heading_spread: float = math.pi / 2
    start_pose: tuple[float, float, float] | None = None
    world: World = field(default_factory=World)
    engine: str = "auto"

    def __post_init__(self) -> None:
        choice("objective", self.objective, OBJECTIVES)
        choice("action_mode", self.action_mode, ACTION_MODES)
        choice("filter_start", self.filter_start, FILTER_STARTS)
        choice("engine", self.engine, ("auto", "numpy"))
        if self.start is not None:
            choice("start", self.start, STARTS)
        bodies = body_names()
        if self.backend not in bodies:
            raise BvphysError(
                f"backend must be one of {', '.join(bodies)} (a backend with a body: the "
                f"sde model has no wheel commands), got {self.backend!r}"
            )
        for name in ("h", "t_f", "v_max", "turn_max", "w_max", "start_half_width"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise BvphysError(f"{name} must be a finite number, got {v!r}")
            if v <= 0:
                raise BvphysError(f"{name} must be > 0, got {v}")
        s = self.sigma
        if isinstance(s, bool) or not isinstance(s, int | float) or not 0 <= s <= MAX_SIGMA:
            raise BvphysError(f"sigma must be a number in [0, {MAX_SIGMA:g}], got {s!r}")
        if self.filter_tau is not None and self.filter_tau != 0:
            SensorFilter(self.filter_tau)  # validates tau
        steps_for(self.t_f, self.h)
        if self.start_pose is not None:
            p = tuple(self.start_pose)
            if len(p) != 3 or not all(
                isinstance(v, int | float) and math.isfinite(v) and abs(v) <= MAX_LENGTH for v in p
            ):
                raise BvphysError(
                    f"start_pose must be (x, y, theta), finite and at most {MAX_LENGTH:g} in "
                    f"size, got {self.start_pose!r}"
                )
            object.__setattr__(self, "start_pose", tuple(float(v) for v in p))

    @property
    def max_steps(self) -> int:
        """Steps per episode, ``round(t_f / h)``."""
        return steps_for(self.t_f, self.h)

    @property
    def tau(self) -> float:
        """The filter time constant in force (time units; 0 = raw readings)."""
        return DEFAULT_TAU[self.objective] if self.filter_tau is None else self.filter_tau

    @property
    def sensor_filter(self) -> SensorFilter | None:
        """The observation filter, or None for raw readings."""
        return filter_of(self.tau, self.filter_start)

    @property
    def start_kind(self) -> str:
        """The start distribution in force."""
        return DEFAULT_START[self.objective] if self.start is None else self.start

"""``[training]``: the settings of a training run and the named recipes (presets).

`TrainParams` is the one place the trainer reads its settings from; a scenario's
``[training]`` table is merged onto its preset when the scenario is loaded
(`train_params`), so ``Scenario.training`` is what runs. ``c_k`` and ``alpha_k``
are the SPSA and Adam schedules these settings define.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from bvphys.errors import BvphysError
from bvphys.io.mapping import from_mapping
from bvphys.model.controllers import MAX_PARAMETER
from bvphys.model.filters import MAX_TAU
from bvphys.model.params import (
    MAX_BATCH,
    SUCCESS_THRESHOLD,
    at_most,
    choice,
    non_negative,
    positive,
)
from bvphys.sim.backends import check_backend

#: ``[training] reward`` choices (see `TrainParams`).
REWARDS = ("paper", "final", "success", "stayed")
#: ``[training] optimizer`` choices.
OPTIMIZERS = ("spsa", "cmaes")
#: Most iterations one training run may take (200 x the paper's 500): its checkpoint
#: holds every iteration's row (`bvphys.io.files.MAX_BYTES`).
MAX_ITERATIONS = 100_000
#: ``[training] parametrisation`` choices.
PARAMETRISATIONS = ("rbf", "monotone")


@dataclass(frozen=True)
class SpsaSettings:
    """``[training.spsa]``: SPSA (eqs. 8-9) and Adam (eq. 10).

    - `perturbations` (default 1): perturbations P per iteration
    - `c0` (default 0.7): C0 in c_k = C0 / k^gamma
    - `gamma` (default 0.101): gamma (Spall's value; not printed in the paper)
    - `alpha` (default 0.001): Adam step size
    - `alpha_final` (default (none)): if given: alpha decays geometrically to it by the end
    - `beta1, beta2` (default 0.9 .999): Adam moment decay rates
    - `adam_eps` (default 1e-8): Adam epsilon
    """

    perturbations: int = 1
    c0: float = 0.7
    gamma: float = 0.101
    alpha: float = 0.001
    alpha_final: float | None = None
    beta1: float = 0.9
    beta2: float = 0.999
    adam_eps: float = 1e-8

    def __post_init__(self) -> None:
        if self.perturbations < 1:
            raise BvphysError(f"training.spsa.perturbations must be >= 1, got {self.perturbations}")
        for key in ("c0", "alpha", "adam_eps"):
            positive(f"training.spsa.{key}", getattr(self, key))
            # a step or perturbation larger than any weight may be means nothing
            at_most(f"training.spsa.{key}", getattr(self, key), MAX_PARAMETER)
        non_negative("training.spsa.gamma", self.gamma)
        if self.alpha_final is not None:
            positive("training.spsa.alpha_final", self.alpha_final)
        if not (0 <= self.beta1 < 1 and 0 <= self.beta2 < 1):
            raise BvphysError("training.spsa.beta1 and beta2 must be in [0, 1)")


@dataclass(frozen=True)
class CmaesSettings:
    """``[training.cmaes]``: CMA-ES (the ``cmaes`` package).

    - `population` (default 16): candidates per generation
    - `sigma0` (default 0.3): initial step size (parameter units)
    """

    population: int = 16
    sigma0: float = 0.3

    def __post_init__(self) -> None:
        positive("training.cmaes.sigma0", self.sigma0)
        if not 2 <= self.population <= 10_000:
            raise BvphysError(
                f"training.cmaes.population must be in 2..10000, got {self.population}"
            )


#: Keys that moved from ``[training]`` into an optimiser's table (a clear refusal).
MOVED = {
    **{k: "spsa" for k in (f.name for f in fields(SpsaSettings))},
    "population": "cmaes",
    "cma_sigma0": "cmaes",
}


@dataclass(frozen=True)
class TrainParams:
    """``[training]``: the objective and the run; the optimisers' own settings are the
    tables ``[training.spsa]`` (`SpsaSettings`) and ``[training.cmaes]``
    (`CmaesSettings`). Defaults are the paper's recipe (Section III: SPSA + Adam
    on the reward of eq. 11). A setting that is not used is absent (None), never a
    sentinel number.

    - `preset` (default paper): name of the recipe these values came from
    - `optimizer` (default spsa): ``spsa`` (SPSA + Adam, eqs. 8-10) or ``cmaes`` (CMA-ES
      from the ``cmaes`` package)
    - `parametrisation` (default rbf): ``rbf``: the weights of eq. (6) are the parameters;
      ``monotone``: w_0 and log-decrements w_i = w_{i-1} - exp(z_i), so the weights decrease
    - `neurons` (default 11): RBF neurons N on [0, s_max]
    - `init_slope` (default 1.0): initial weights: the least-squares fit of the line
      init_slope * (s_max - s) (1 = the naive line, MODEL.md)
    - `s_max` (default 4.0): top of the RBF range = S(0)
    - `iterations` (default 500): iterations (SPSA steps or CMA-ES generations)
    - `episodes` (default 330): episodes per evaluation of R (each candidate)
    - `t_f` (default 8.0): episode length (time units)
    - `start_half_width` (default 3.0): starts uniform in [-w, w]^2 ...
    - `start_r_min/max` (default (none)): ... or, if both given, uniform on the ring r_min
      <= |x| <= r_max around the source
    - `heading_spread` (default pi/2): theta_0 uniform in theta_t +- spread
    - `start_pose` (default (none)): if [x, y, theta]: every episode starts there (e.g. the
      Table II start), instead of the random starts
    - `sigma_low/high` (default (none)): if both given: each episode's sigma ~ U[low, high]
      (else the scenario's noise.sigma ...)
    - `sigma_spread` (default 0): (... or U[sigma, sigma + spread] if > 0)
    - `terminate` (default true): end an episode when the heading is > 90 deg off
    - `reward_moving_only` (default true): reward (eq. 11) only while v > 0 (the paper)
    - `reward` (default paper): ``paper``: eq. (11) summed over the episode; ``final``: the
      true stimulus at the final position (what Table I measures); ``success``: 1 if that is
      >= success_threshold, else 0 (Table II); ``stayed``: 1 if S >= success_threshold at
      every step of the last stay_window before the time
    - `success_threshold` (default 3.3): for reward = success / stayed
    - `stay_window` (default 2.0): for reward = stayed (time units)
    - `reward_times` (default (none)): for final / success: average the reward over these
      times (e.g. [8, 20], both table durations); default [t_f]
    - `reward_weights` (default (none)): weights of reward_times (normalised; default equal)
    - `backend` (default kinematic): simulator of the episodes
    - `checkpoint_every` (default 25): iterations between checkpoints
    - `filter_tau` (default (none)): if given: F acts on readings low-pass filtered with
      this time constant (seconds, started settled; beyond the paper) ...
    - `learn_tau` (default false): ... learnt with the weights as log tau, from filter_tau
      (both optimisers)
    - `spsa, cmaes` (default {}): the optimisers' tables (above)
    """

    preset: str = "paper"
    neurons: int = 11
    init_slope: float = 1.0
    s_max: float = 4.0
    iterations: int = 500
    episodes: int = 330
    t_f: float = 8.0
    start_half_width: float = 3.0
    start_r_min: float | None = None
    start_r_max: float | None = None
    heading_spread: float = math.pi / 2
    sigma_low: float | None = None
    sigma_high: float | None = None
    sigma_spread: float = 0.0
    terminate: bool = True
    reward_moving_only: bool = True
    reward: str = "paper"
    success_threshold: float = SUCCESS_THRESHOLD
    reward_times: tuple[float, ...] | None = None
    reward_weights: tuple[float, ...] | None = None
    start_pose: tuple[float, ...] | None = None
    stay_window: float = 2.0
    optimizer: str = "spsa"
    parametrisation: str = "rbf"
    backend: str = "kinematic"
    checkpoint_every: int = 25
    filter_tau: float | None = None
    learn_tau: bool = False
    spsa: SpsaSettings = field(default_factory=SpsaSettings)
    cmaes: CmaesSettings = field(default_factory=CmaesSettings)

    def __post_init__(self) -> None:
        if self.filter_tau is not None:
            positive("training.filter_tau", self.filter_tau)
            at_most("training.filter_tau", self.filter_tau, MAX_TAU)
        if self.learn_tau and self.filter_tau is None:
            raise BvphysError(
                "training.learn_tau needs filter_tau (seconds): the tau to start from"
            )
        for key in ("neurons", "iterations", "episodes", "checkpoint_every"):
            if getattr(self, key) < 1:
                raise BvphysError(f"training.{key} must be >= 1, got {getattr(self, key)}")
        if self.neurons > 1000:
            raise BvphysError(f"training.neurons must be at most 1000, got {self.neurons}")
        if self.iterations > MAX_ITERATIONS:
            raise BvphysError(
                f"training.iterations must be at most {MAX_ITERATIONS:,} (200 times the "
                f"paper's 500), got {self.iterations:,}"
            )
        if 2 * self.spsa.perturbations * self.episodes > MAX_BATCH:
            raise BvphysError(
                f"training runs 2 x perturbations x episodes = "
                f"{2 * self.spsa.perturbations * self.episodes} vehicles at once, more than "
                f"{MAX_BATCH}; use fewer episodes or perturbations"
            )
        for key in ("s_max", "t_f", "start_half_width", "heading_spread"):
            positive(f"training.{key}", getattr(self, key))
        non_negative("training.sigma_spread", self.sigma_spread)
        choice("training.reward", self.reward, REWARDS)
        choice("training.optimizer", self.optimizer, OPTIMIZERS)
        choice("training.parametrisation", self.parametrisation, PARAMETRISATIONS)
        for key in ("reward_times", "reward_weights", "start_pose"):
            if getattr(self, key) == ():
                raise BvphysError(f"training.{key} must not be empty (leave it out instead)")
        times = self.reward_times or ()
        if any(not 0 < t <= self.t_f for t in times):
            raise BvphysError("training.reward_times must lie in (0, t_f]")
        if self.reward_times and self.reward == "paper":
            raise BvphysError("training.reward_times needs reward = final, success or stayed")
        weights = self.reward_weights or ()
        if weights and len(weights) != len(self.times):
            raise BvphysError("training.reward_weights needs one weight per reward time")
        if any(not (w >= 0 and math.isfinite(w)) for w in weights) or (
            weights and sum(weights) <= 0
        ):
            raise BvphysError("training.reward_weights must be >= 0 and not all 0")
        positive("training.stay_window", self.stay_window)
        if self.start_pose is not None and (
            len(self.start_pose) != 3 or not all(abs(v) <= 1e6 for v in self.start_pose)
        ):
            raise BvphysError("training.start_pose must be [x, y, theta], three finite numbers")
        if (self.cmaes.population + 1) * self.episodes > MAX_BATCH:
            raise BvphysError(
                f"training runs (population + 1) x episodes = "
                f"{(self.cmaes.population + 1) * self.episodes} vehicles at once, more than "
                f"{MAX_BATCH}; use fewer episodes or a smaller population"
            )
        check_backend(self.backend, "training.backend")
        for a, b in (("start_r_min", "start_r_max"), ("sigma_low", "sigma_high")):
            if (getattr(self, a) is None) != (getattr(self, b) is None):
                raise BvphysError(f"training.{a} and {b} go together: give both or neither")
        ring = self.start_ring
        if ring is not None and not 0 < ring[0] <= ring[1]:
            raise BvphysError("training.start_r_min must be > 0 and <= start_r_max")
        rng = self.sigma_range
        if rng is not None and not 0 <= rng[0] <= rng[1]:
            raise BvphysError("training.sigma_low must be >= 0 and sigma_high >= sigma_low")

    @property
    def times(self) -> tuple[float, ...]:
        """The reward times, sorted (default: ``(t_f,)``)."""
        return tuple(sorted(self.reward_times or (self.t_f,)))

    @property
    def time_weights(self) -> tuple[float, ...]:
        """Normalised weights of `times` (equal unless ``reward_weights`` is set)."""
        if not self.reward_weights:
            return tuple(1.0 / len(self.times) for _ in self.times)
        given = self.reward_times or (self.t_f,)
        order = sorted(range(len(given)), key=lambda i: given[i])
        w = [self.reward_weights[i] for i in order]
        return tuple(x / sum(w) for x in w)

    @property
    def sigma_range(self) -> tuple[float, float] | None:
        """``(low, high)`` when training over a range of sigma, else None."""
        if self.sigma_low is None or self.sigma_high is None:
            return None
        return (self.sigma_low, self.sigma_high)

    @property
    def start_ring(self) -> tuple[float, float] | None:
        """``(r_min, r_max)`` when episodes start on a ring around the source, else None."""
        if self.start_r_min is None or self.start_r_max is None:
            return None
        return (self.start_r_min, self.start_r_max)

    def c_k(self, k: int) -> float:
        """SPSA's perturbation size at iteration ``k >= 1``."""
        return self.spsa.c0 / k**self.spsa.gamma

    def alpha_k(self, k: int) -> float:
        """Adam's step size at iteration ``k >= 1`` (constant unless ``alpha_final``)."""
        sp = self.spsa
        if sp.alpha_final is None or self.iterations == 1:
            return sp.alpha
        frac = (k - 1) / (self.iterations - 1)
        return sp.alpha * (sp.alpha_final / sp.alpha) ** frac

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


#: Named recipes. ``paper`` is exactly Section III; the others are ours (README, docs).
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    # Ours (README, "Learning"): the objective is what the tables measure, success at both
    # 8 s and 20 s, from starts 2.5-3.2 away heading roughly at the source, with no early
    # termination; the full regression of eq. (9) (P = 12 >= N perturbations); small
    # perturbations (C0 = 0.1: the paper's 0.7 smooths the objective away); a decaying
    # step; noise drawn over [sigma, sigma + 0.02]; and a warm start from the slow line
    # 0.3 (4 - s) instead of the naive one.
    "best": {
        "iterations": 300,
        "episodes": 128,
        "spsa": {"perturbations": 12, "c0": 0.1, "alpha": 0.01, "alpha_final": 0.001},
        "t_f": 20.0,
        "reward": "success",
        "reward_times": (8.0, 20.0),
        "terminate": False,
        "start_r_min": 2.5,
        "start_r_max": 3.2,
        "heading_spread": 0.785,
        "sigma_spread": 0.02,
        "init_slope": 0.3,
    },
    # CMA-ES on Table II success at 8 s and 20 s (equal weights) from the Table II start:
    # 16 candidates a generation, each on the same 800 episodes.
    "cmaes": {
        "optimizer": "cmaes",
        "cmaes": {"population": 16, "sigma0": 0.3},
        "iterations": 200,
        "episodes": 800,
        "t_f": 20.0,
        "reward": "success",
        "reward_times": (8.0, 20.0),
        "terminate": False,
        "start_pose": (-2.8, 1.2, 0.0),
        "init_slope": 0.3,
        "checkpoint_every": 10,
    },
    # Short runs for tests and `bvphys reproduce --quick`.
    "quick": {"iterations": 30, "episodes": 32, "spsa": {"perturbations": 4, "alpha": 0.02}},
    "quick-best": {},  # filled in below: `best` made short
    "quick-cmaes": {},  # and `cmaes`
}


def merged(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``top``'s keys on top; the optimisers' tables merge key by key."""
    out = {**base, **top}
    for group in ("spsa", "cmaes"):
        if isinstance(base.get(group), dict) and isinstance(top.get(group), dict):
            out[group] = {**base[group], **top[group]}
    return out


PRESETS["quick-best"] = merged(
    PRESETS["best"], {"iterations": 60, "episodes": 48, "spsa": {"alpha_final": 0.002}}
)
PRESETS["quick-cmaes"] = merged(
    PRESETS["cmaes"], {"iterations": 20, "episodes": 100, "cmaes": {"population": 8}}
)
#: The short stand-in of each preset (tests, ``bvphys reproduce --quick``).
QUICK = {"best": "quick-best", "cmaes": "quick-cmaes"}


def train_params(table: dict[str, Any] | None, preset: str | None = None) -> TrainParams:
    """The settings of ``preset`` (default: the table's ``preset``, else ``paper``), with
    the explicit keys of the scenario's ``[training]`` table on top (they always win)."""
    table = dict(table or {})
    name = preset or table.get("preset", "paper")
    if not isinstance(name, str) or name not in PRESETS:
        raise BvphysError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}")
    for key in table:
        if key in MOVED:
            new = "sigma0" if key == "cma_sigma0" else key
            raise BvphysError(
                f"training.{key} is a setting of one optimiser: write it as "
                f"[training.{MOVED[key]}] {new} = ..."
            )
    both = merged(PRESETS[name], {**table, "preset": name})
    return from_mapping(TrainParams, both, "training")


def override(params: TrainParams, **changes: Any) -> TrainParams:
    """``params`` with the non-None ``changes`` applied; ``spsa={...}`` and
    ``cmaes={...}`` change those tables key by key."""
    names = {f.name for f in fields(TrainParams)}
    out: dict[str, Any] = {}
    for k, v in changes.items():
        if v is None or k not in names:
            continue
        if k in ("spsa", "cmaes") and isinstance(v, dict):
            v = replace(getattr(params, k), **v)
        out[k] = v
    return replace(params, **out)

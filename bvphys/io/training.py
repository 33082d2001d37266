"""``[training]``: the settings of a training run and the named recipes (presets).

:class:`TrainParams` is the one place the trainer reads its settings from; a scenario's
``[training]`` table is merged onto its preset when the scenario is loaded
(:func:`train_params`), so ``Scenario.training`` is what runs. ``c_k`` and ``alpha_k``
are the SPSA and Adam schedules these settings define.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from bvphys.errors import BvphysError
from bvphys.io.mapping import from_mapping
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

#: ``[training] reward`` choices (see :class:`TrainParams`).
REWARDS = ("paper", "final", "success", "stayed")
#: ``[training] optimizer`` choices.
OPTIMIZERS = ("spsa", "cmaes")
#: ``[training] parametrisation`` choices.
PARAMETRISATIONS = ("rbf", "monotone")


@dataclass(frozen=True)
class TrainParams:
    """``[training]``: the optimiser and its objective. Defaults are the paper's recipe
    (Section III: SPSA + Adam on the reward of eq. 11).

    ==================  ========  =====================================================
    key                 default   meaning
    ==================  ========  =====================================================
    preset              paper     name of the recipe these values came from
    optimizer           spsa      ``spsa`` (SPSA + Adam, eqs. 8-10) or ``cmaes``
                                  (CMA-ES from the ``cmaes`` package)
    parametrisation     rbf       ``rbf``: the weights of eq. (6) are the parameters;
                                  ``monotone``: w_0 and log-decrements
                                  w_i = w_{i-1} - exp(z_i), so the weights decrease
    population          16        CMA-ES candidates per generation
    cma_sigma0          0.3       CMA-ES initial step size (parameter units)
    neurons             11        RBF neurons N on [0, s_max]
    init_slope          1.0       initial weights: the least-squares fit of the line
                                  init_slope * (s_max - s) (1 = the naive line, MODEL.md)
    s_max               4.0       top of the RBF range = S(0)
    iterations          500       SPSA iterations
    episodes            330       episodes per evaluation of R (each of + and -)
    perturbations       1         SPSA perturbations P per iteration
    c0                  0.7       C0 in c_k = C0 / k^gamma
    gamma               0.101     gamma (Spall's value; not printed in the paper)
    alpha               0.001     Adam step size
    alpha_final         0.0       if > 0: alpha decays geometrically to this by the end
    beta1, beta2        0.9 .999  Adam moment decay rates
    adam_eps            1e-8      Adam epsilon
    t_f                 8.0       episode length (time units)
    start_half_width    3.0       starts uniform in [-w, w]^2 ...
    start_r_min/max     -1        ... or, if both > 0, uniform on the ring
                                  r_min <= |x| <= r_max around the source
    heading_spread      pi/2      theta_0 uniform in theta_t +- spread
    start_pose          []        if [x, y, theta]: every episode starts there (e.g.
                                  the Table II start), instead of the random starts
    sigma_low/high      -1        if both >= 0: each episode's sigma ~ U[low, high]
                                  (else the scenario's noise.sigma ...)
    sigma_spread        0         (... or U[sigma, sigma + spread] if > 0)
    terminate           true      end an episode when the heading is > 90 deg off
    reward_moving_only  true      reward (eq. 11) only while v > 0 (the paper)
    reward              paper     ``paper``: eq. (11) summed over the episode;
                                  ``final``: the true stimulus at the final position
                                  (what Table I measures); ``success``: 1 if that is
                                  >= success_threshold, else 0 (Table II);
                                  ``stayed``: 1 if S >= success_threshold at every
                                  step of the last stay_window before the time
    success_threshold   3.3       for reward = success / stayed
    stay_window         2.0       for reward = stayed (time units)
    reward_times        []        for final / success: average the reward over these
                                  times (e.g. [8, 20], both table durations); default
                                  [t_f]
    reward_weights      []        weights of reward_times (normalised; default equal)
    backend             kinematic simulator of the episodes
    checkpoint_every    25        iterations between checkpoints
    filter_tau          0         if > 0: F acts on readings low-pass filtered with this
                                  time constant (seconds, started settled; beyond the
                                  paper) ...
    learn_tau           false     ... learnt with the weights as log tau, from
                                  filter_tau (both optimisers)
    ==================  ========  =====================================================
    """

    preset: str = "paper"
    neurons: int = 11
    init_slope: float = 1.0
    s_max: float = 4.0
    iterations: int = 500
    episodes: int = 330
    perturbations: int = 1
    c0: float = 0.7
    gamma: float = 0.101
    alpha: float = 0.001
    alpha_final: float = 0.0
    beta1: float = 0.9
    beta2: float = 0.999
    adam_eps: float = 1e-8
    t_f: float = 8.0
    start_half_width: float = 3.0
    start_r_min: float = -1.0
    start_r_max: float = -1.0
    heading_spread: float = math.pi / 2
    sigma_low: float = -1.0
    sigma_high: float = -1.0
    sigma_spread: float = 0.0
    terminate: bool = True
    reward_moving_only: bool = True
    reward: str = "paper"
    success_threshold: float = SUCCESS_THRESHOLD
    reward_times: tuple[float, ...] = ()
    reward_weights: tuple[float, ...] = ()
    start_pose: tuple[float, ...] = ()
    stay_window: float = 2.0
    optimizer: str = "spsa"
    parametrisation: str = "rbf"
    population: int = 16
    cma_sigma0: float = 0.3
    backend: str = "kinematic"
    checkpoint_every: int = 25
    filter_tau: float = 0.0
    learn_tau: bool = False

    def __post_init__(self) -> None:
        non_negative("training.filter_tau", self.filter_tau)
        at_most("training.filter_tau", self.filter_tau, MAX_TAU)
        if self.learn_tau and not self.filter_tau > 0:
            raise BvphysError(
                "training.learn_tau needs filter_tau > 0 (seconds): the tau to start from"
            )
        for key in ("neurons", "iterations", "episodes", "perturbations", "checkpoint_every"):
            if getattr(self, key) < 1:
                raise BvphysError(f"training.{key} must be >= 1, got {getattr(self, key)}")
        if self.neurons > 1000:
            raise BvphysError(f"training.neurons must be at most 1000, got {self.neurons}")
        if 2 * self.perturbations * self.episodes > MAX_BATCH:
            raise BvphysError(
                f"training runs 2 x perturbations x episodes = "
                f"{2 * self.perturbations * self.episodes} vehicles at once, more than "
                f"{MAX_BATCH}; use fewer episodes or perturbations"
            )
        for key in ("s_max", "c0", "alpha", "t_f", "start_half_width", "heading_spread"):
            positive(f"training.{key}", getattr(self, key))
        non_negative("training.gamma", self.gamma)
        non_negative("training.sigma_spread", self.sigma_spread)
        non_negative("training.alpha_final", self.alpha_final)
        if not (0 <= self.beta1 < 1 and 0 <= self.beta2 < 1):
            raise BvphysError("training.beta1 and beta2 must be in [0, 1)")
        choice("training.reward", self.reward, REWARDS)
        choice("training.optimizer", self.optimizer, OPTIMIZERS)
        choice("training.parametrisation", self.parametrisation, PARAMETRISATIONS)
        if any(not 0 < t <= self.t_f for t in self.reward_times):
            raise BvphysError("training.reward_times must lie in (0, t_f]")
        if self.reward_times and self.reward == "paper":
            raise BvphysError("training.reward_times needs reward = final, success or stayed")
        if self.reward_weights and len(self.reward_weights) != len(self.times):
            raise BvphysError("training.reward_weights needs one weight per reward time")
        if any(not (w >= 0 and math.isfinite(w)) for w in self.reward_weights) or (
            self.reward_weights and sum(self.reward_weights) <= 0
        ):
            raise BvphysError("training.reward_weights must be >= 0 and not all 0")
        positive("training.stay_window", self.stay_window)
        if self.start_pose and (
            len(self.start_pose) != 3 or not all(abs(v) <= 1e6 for v in self.start_pose)
        ):
            raise BvphysError("training.start_pose must be [x, y, theta], three finite numbers")
        positive("training.cma_sigma0", self.cma_sigma0)
        if not 2 <= self.population <= 10_000:
            raise BvphysError(f"training.population must be in 2..10000, got {self.population}")
        if (self.population + 1) * self.episodes > MAX_BATCH:
            raise BvphysError(
                f"training runs (population + 1) x episodes = "
                f"{(self.population + 1) * self.episodes} vehicles at once, more than "
                f"{MAX_BATCH}; use fewer episodes or a smaller population"
            )
        check_backend(self.backend, "training.backend")
        if self.start_ring is not None and not 0 < self.start_r_min <= self.start_r_max:
            raise BvphysError("training.start_r_min must be > 0 and <= start_r_max")
        if self.sigma_range is not None and self.sigma_high < self.sigma_low:
            raise BvphysError("training.sigma_high must be >= sigma_low")

    @property
    def times(self) -> tuple[float, ...]:
        """The reward times, sorted (default: ``(t_f,)``)."""
        return tuple(sorted(self.reward_times or (self.t_f,)))

    @property
    def time_weights(self) -> tuple[float, ...]:
        """Normalised weights of :attr:`times` (equal unless ``reward_weights`` is set)."""
        if not self.reward_weights:
            return tuple(1.0 / len(self.times) for _ in self.times)
        order = sorted(range(len(self.reward_times)), key=lambda i: self.reward_times[i])
        w = [self.reward_weights[i] for i in order]
        return tuple(x / sum(w) for x in w)

    @property
    def sigma_range(self) -> tuple[float, float] | None:
        """``(low, high)`` when training over a range of sigma, else None."""
        if self.sigma_low >= 0 and self.sigma_high >= 0:
            return (self.sigma_low, self.sigma_high)
        return None

    @property
    def start_ring(self) -> tuple[float, float] | None:
        """``(r_min, r_max)`` when episodes start on a ring around the source, else None."""
        if self.start_r_min > 0 or self.start_r_max > 0:
            return (self.start_r_min, self.start_r_max)
        return None

    def c_k(self, k: int) -> float:
        """Perturbation size at iteration ``k >= 1``."""
        return self.c0 / k**self.gamma

    def alpha_k(self, k: int) -> float:
        """Adam step size at iteration ``k >= 1`` (constant unless ``alpha_final > 0``)."""
        if self.alpha_final <= 0 or self.iterations == 1:
            return self.alpha
        frac = (k - 1) / (self.iterations - 1)
        return self.alpha * (self.alpha_final / self.alpha) ** frac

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
        "perturbations": 12,
        "c0": 0.1,
        "alpha": 0.01,
        "alpha_final": 0.001,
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
        "population": 16,
        "cma_sigma0": 0.3,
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
    "quick": {"iterations": 30, "episodes": 32, "perturbations": 4, "alpha": 0.02},
    "quick-best": {},  # filled in below: `best` made short
    "quick-cmaes": {},  # and `cmaes`
}


PRESETS["quick-best"] = {**PRESETS["best"], "iterations": 60, "episodes": 48, "alpha_final": 0.002}
PRESETS["quick-cmaes"] = {**PRESETS["cmaes"], "iterations": 20, "episodes": 100, "population": 8}
#: The short stand-in of each preset (tests, ``bvphys reproduce --quick``).
QUICK = {"best": "quick-best", "cmaes": "quick-cmaes"}


def train_params(table: dict[str, Any] | None, preset: str | None = None) -> TrainParams:
    """The settings of ``preset`` (default: the table's ``preset``, else ``paper``), with
    the explicit keys of the scenario's ``[training]`` table on top (they always win)."""
    table = dict(table or {})
    name = preset or table.get("preset", "paper")
    if not isinstance(name, str) or name not in PRESETS:
        raise BvphysError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}")
    merged: dict[str, Any] = {**PRESETS[name], **table, "preset": name}
    return from_mapping(TrainParams, merged, "training")


def override(params: TrainParams, **changes: Any) -> TrainParams:
    """``params`` with the non-None ``changes`` applied."""
    names = {f.name for f in fields(TrainParams)}
    return replace(params, **{k: v for k, v in changes.items() if v is not None and k in names})

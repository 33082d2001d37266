"""``[ladder]``: settings of the ladder experiment (kind ``ladder``, issue 24)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from bvphys.errors import BvphysError
from bvphys.model.params import MAX_SIGMA
from bvphys.model.seeker import MAX_GRID

#: the learnt rungs, in ladder order (`bvphys.learn.ladder`): the designed memories, then
#: the learnt one (the recurrent vehicle, `bvphys.model.recurrent`)
RUNGS = ("filtered", "steer", "steer2", "trend", "recurrent")


@dataclass(frozen=True)
class Recipe:
    """The one training recipe of every learnt rung (the budget is the same for all).

    Attributes:
        generations: CMA-ES generations.
        population: candidates per generation.
        episodes: episodes per candidate per generation (shared by the candidates).
        step: CMA-ES's initial step size (in theta's units).
        duration: episode length (time units).
        h: control step (time units).
        tau0, speed_tau0: the starting time constants (seconds).
        shaping: weight of the final stimulus over the peak in the objective.
    """

    generations: int = 80
    population: int = 16
    episodes: int = 250
    step: float = 0.4
    duration: float = 8.0
    h: float = 0.05
    tau0: float = 0.5
    speed_tau0: float = 2.0
    shaping: float = 0.5

    def __post_init__(self) -> None:
        for key in ("generations", "population", "episodes"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 100_000:
                raise BvphysError(f"ladder {key} must be an integer in 1..100000, got {v!r}")
        if self.population < 2:
            raise BvphysError("ladder population must be >= 2")
        for key in ("step", "duration", "h", "tau0", "speed_tau0"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise BvphysError(f"ladder {key} must be > 0, got {v}")

    @property
    def budget(self) -> int:
        """Episodes simulated per training (the budget every rung gets)."""
        return self.generations * self.population * self.episodes


#: the classes a ladder may hold, in ladder order: the paper's line, the learnt rungs,
#: the Bayesian seeker
CLASSES = ("naive", *RUNGS, "bayes")
#: the classes of a ladder that names none (the recurrent rung only where named)
DEFAULT_CLASSES = ("naive", "filtered", "steer", "steer2", "trend", "bayes")


@dataclass(frozen=True)
class LadderParams:
    """``[ladder]``: which classes climb the ladder and how the learnt ones are trained.

    - `classes` (default naive, filtered, steer, steer2, trend, bayes): which classes
      climb (recurrent, the learnt-memory rung, where named: `paper/ladder` names it)
    - `seeds` (default 5): training seeds per learnt class and sigma
    - `generations` (default 100): CMA-ES generations per training
    - `population` (default 16): candidates per generation
    - `episodes` (default 250): episodes per candidate per generation
    - `step` (default 0.4): CMA-ES's first step size
    - `tau0, speed_tau0` (default 0.5, 2.0): the learnt time constants' start (s)
    - `shaping` (default 0.5): final stimulus / peak added to success
    - `grid` (default 97): the seeker's cells per side
    - `box` (default [-6, 6, -6, 6]): the seeker's uniform prior (length units)
    - `seeker_trajectories` (default 4000): the seeker's held-out trajectories per sigma
    - `bodies_sigma` (default 0.1): sigma of the physics-backend measurements and of
      the other starts
    - `other_trajectories` (default 1000): trajectories from each of four other starts
      and with the source moved, at `bodies_sigma` (0: none)
    - `bodies_trajectories` (default 200): trajectories per physics measurement (0: none)
    - `obstacles` (default obstacles/wall): a scenario whose obstacles and start test what
      the seeker does not know ("": none)

    The other classes use ``experiment.trajectories`` held-out trajectories per sigma.
    """

    classes: tuple[str, ...] = DEFAULT_CLASSES
    seeds: int = 5
    generations: int = 100
    population: int = 16
    episodes: int = 250
    step: float = 0.4
    tau0: float = 0.5
    speed_tau0: float = 2.0
    shaping: float = 0.5
    grid: int = 97
    box: tuple[float, float, float, float] = (-6.0, 6.0, -6.0, 6.0)
    seeker_trajectories: int = 4000
    bodies_sigma: float = 0.1
    bodies_trajectories: int = 200
    obstacles: str = "obstacles/wall"
    other_trajectories: int = 1000

    def __post_init__(self) -> None:
        if not self.classes:
            raise BvphysError("ladder.classes must name at least one class")
        for c in self.classes:
            if c not in CLASSES:
                raise BvphysError(f"unknown ladder class {c!r}; choose from {', '.join(CLASSES)}")
        if len(set(self.classes)) != len(self.classes):
            raise BvphysError("ladder.classes names a class twice")
        if not 1 <= self.seeds <= 100:
            raise BvphysError(f"ladder.seeds must be in 1..100, got {self.seeds}")
        if not 2 <= self.grid <= MAX_GRID:
            raise BvphysError(f"ladder.grid must be in 2..{MAX_GRID}, got {self.grid}")
        if not 1 <= self.seeker_trajectories <= 100_000:
            raise BvphysError("ladder.seeker_trajectories must be in 1..100000")
        if not 0 <= self.bodies_trajectories <= 100_000:
            raise BvphysError("ladder.bodies_trajectories must be in 0..100000")
        if not 0 <= self.other_trajectories <= 100_000:
            raise BvphysError("ladder.other_trajectories must be in 0..100000")
        if not (math.isfinite(self.bodies_sigma) and 0 <= self.bodies_sigma <= MAX_SIGMA):
            raise BvphysError(f"ladder.bodies_sigma must be in [0, {MAX_SIGMA:g}]")
        self.recipe(8.0)  # checks the training settings

    def recipe(self, duration: float, h: float = 0.05) -> Recipe:
        """The one training recipe of the learnt classes (episodes ``duration`` long,
        control step ``h``: the scenario's [sim] h)."""
        return Recipe(
            self.generations,
            self.population,
            self.episodes,
            self.step,
            duration,
            h,
            self.tau0,
            self.speed_tau0,
            self.shaping,
        )

    def quick(self) -> LadderParams:
        """The reduced version of ``--quick``: 2 seeds, a short training, a coarse grid."""
        return replace(
            self,
            seeds=2,
            generations=6,
            population=8,
            episodes=60,
            grid=49,
            seeker_trajectories=300,
            bodies_trajectories=min(self.bodies_trajectories, 40),
            other_trajectories=min(self.other_trajectories, 60),
        )

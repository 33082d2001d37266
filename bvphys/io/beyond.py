"""``[beyond]``: settings of the filtered-controller experiment (kind ``beyond``)."""

from __future__ import annotations

from dataclasses import dataclass

from bvphys.errors import BvphysError
from bvphys.model.filters import MAX_TAU
from bvphys.model.params import MAX_SIGMA, positive


@dataclass(frozen=True)
class BeyondParams:
    """``[beyond]``: what the experiment of issue 17 grids and trains.

    - `taus` (default 0 0.2 ... 2.0): filter time constants (s) of the line grid and of the
      success-against-tau plot (0 = no filter)
    - `lines` (default 0.15 0.2 0.3 0.45 0.6 1.0): slopes a of the filtered lines a (4 - s~)
    - `tau_sigmas` (default [0.06, 0.1]): sigmas of the success-against-tau plot
    - `select_trajectories` (default 2000): trajectories per grid point (own seed)
    - `frontier_sigmas` (default [0.04, 0.06, 0.08, 0.1]): sigmas of the filtered frontier
    - `generations` (default 150): CMA-ES generations per frontier run
    - `episodes` (default 500): episodes per candidate
    - `population` (default 16): candidates per generation
    - `tau0` (default 0.8): the filtered runs' starting tau (s)
    - `unfiltered` (default cmaes_010): [controllers] name of our best unfiltered
    - `filtered` (default filtered_010): ... and of the filtered learnt one
    """

    taus: tuple[float, ...] = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0)
    lines: tuple[float, ...] = (0.15, 0.2, 0.3, 0.45, 0.6, 1.0)
    tau_sigmas: tuple[float, ...] = (0.06, 0.1)
    select_trajectories: int = 2000
    frontier_sigmas: tuple[float, ...] = (0.04, 0.06, 0.08, 0.1)
    generations: int = 150
    episodes: int = 500
    population: int = 16
    tau0: float = 0.8
    unfiltered: str = "cmaes_010"
    filtered: str = "filtered_010"

    def __post_init__(self) -> None:
        if not self.taus or any(not 0 <= t <= MAX_TAU for t in self.taus):
            raise BvphysError(f"beyond.taus must be seconds in [0, {MAX_TAU:g}], not empty")
        if not self.lines:
            raise BvphysError("beyond.lines must name at least one slope a")
        for a in self.lines:
            positive("beyond.lines", a)
        for s in (*self.tau_sigmas, *self.frontier_sigmas):
            if not 0 <= s <= MAX_SIGMA:
                raise BvphysError(f"beyond sigmas must be in [0, {MAX_SIGMA:g}], got {s}")
        for key in ("select_trajectories", "generations", "episodes", "population"):
            if not 1 <= getattr(self, key) <= 100_000:
                raise BvphysError(f"beyond.{key} must be in 1..100000")
        if self.population < 2:
            raise BvphysError("beyond.population must be >= 2")
        positive("beyond.tau0", self.tau0)

    def quick(self) -> BeyondParams:
        """The reduced version of ``--quick``."""
        return BeyondParams(
            taus=(0.0, 0.4, 0.8, 1.5),
            lines=(0.2, 0.3, 0.6),
            tau_sigmas=self.tau_sigmas[-1:],
            select_trajectories=300,
            frontier_sigmas=self.frontier_sigmas[-1:],
            generations=8,
            episodes=60,
            population=8,
            tau0=self.tau0,
            unfiltered=self.unfiltered,
            filtered=self.filtered,
        )

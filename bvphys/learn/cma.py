"""CMA-ES (Hansen's covariance matrix adaptation) as the second optimiser of F.

The optimiser comes from the ``cmaes`` package (Optuna's maintainers; numpy only, an
ask/tell interface, bounds, a reseedable sampler). ``pycma`` is the reference
implementation but larger, and its state is harder to reproduce bit for bit; with
``cmaes`` each generation's sampler is reseeded from the run's ``SeedSequence``
(`generation`), so a generation is a pure function of the optimiser's state and
the run's seed.

Resume without pickles: a checkpoint stores each generation's fitness values, and
`replay` rebuilds the exact optimiser state by asking and telling the same
generations again (no episode is simulated). That uses only ``cmaes``'s public API and
reproduces its state bit for bit; a replay that does not end at the stored mean (an
edited checkpoint, another ``cmaes`` version) is refused.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from bvphys.io.training import TrainParams
from bvphys.learn.objective import LOG_TAU_BOUNDS
from bvphys.model.seeding import seed_of

if TYPE_CHECKING:  # cmaes imports scipy.stats (~0.9 s): loaded when a CMA-ES starts
    from cmaes import CMA

FloatArray = NDArray[np.float64]

#: Bounds of the parameters: RBF weights (speed units), or the monotone form's log
#: decrements (exp(8) ~ 3000 speed units per neuron at most).
BOUNDS = {"rbf": (-100.0, 100.0), "monotone": (-30.0, 8.0)}


@dataclass(frozen=True)
class Search:
    """What one CMA-ES run searches: the start ``theta0 (P,)``, ``bounds (P, 2)``, the first
    step ``sigma0``, the ``population`` and the ``seed`` of its sampler; ``reseed``: the
    sampler reseeded before every generation from ``SeedSequence(seed, spawn_key=(k,
    1))`` (so a generation is a pure function of the state and the seed, and a resume
    replays it), else seeded once with ``seed`` and drawn on."""

    theta0: FloatArray
    bounds: FloatArray
    sigma0: float
    population: int
    seed: int
    reseed: bool = True


def training_search(theta0: FloatArray, params: TrainParams, seed: int) -> Search:
    """The trainer's search: the parametrisation's bounds, ``cmaes.sigma0`` and
    ``cmaes.population``, reseeded every generation."""
    lo, hi = BOUNDS[params.parametrisation]
    n = theta0.size
    bounds = np.tile([lo, hi], (n, 1)).astype(np.float64)
    if params.parametrisation == "monotone":
        bounds[0] = BOUNDS["rbf"]  # the first weight itself
    if params.learn_tau:
        bounds[-1] = LOG_TAU_BOUNDS  # the last parameter is log tau
    return Search(theta0, bounds, params.cmaes.sigma0, params.cmaes.population, seed)


def new_optimizer(search: Search) -> CMA:
    """A CMA-ES at ``search.theta0`` (clipped just inside its bounds)."""
    b = search.bounds
    mean = np.clip(search.theta0, b[:, 0] + 1e-9, b[:, 1] - 1e-9)
    from cmaes import CMA

    return CMA(
        mean=mean,
        sigma=search.sigma0,
        bounds=b,
        population_size=search.population,
        seed=0 if search.reseed else search.seed,  # reseeded before every generation
    )


def generation(cma: CMA, search: Search, k: int) -> FloatArray:
    """The ``(P, N)`` candidates of generation ``k`` (from 1), sampled with the seed that
    ``SeedSequence(seed, spawn_key=(k, 1))`` gives where the search reseeds."""
    if search.reseed:
        cma.reseed_rng(seed_of(np.random.SeedSequence(search.seed, spawn_key=(k, 1))))
    return np.array([cma.ask() for _ in range(cma.population_size)])


def tell(cma: CMA, candidates: FloatArray, fitness: Sequence[float]) -> None:
    """Update ``cma`` with the fitness (to minimise) of each candidate."""
    cma.tell([(x, float(f)) for x, f in zip(candidates, fitness)])


def replay(search: Search, history: list[dict[str, Any]]) -> CMA:
    """The optimiser after the generations of ``history`` (rows with ``fitness``)."""
    cma = new_optimizer(search)
    for k, row in enumerate(history, start=1):
        tell(cma, generation(cma, search, k), row["fitness"])
    return cma

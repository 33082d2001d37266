"""The optimisers of the trainer behind one protocol: SPSA + Adam and CMA-ES.

An `Optimizer` turns the parameters of iteration k into those of k + 1, given the
iteration's generator and the objective (``returns(rng, theta (M, P)) -> (mean returns
(M,), completed (M,))``, all M vectors on the same episodes). It names its history
columns, writes its own part of a checkpoint and restores itself from one, so the
trainer (`bvphys.learn.trainer`) holds no branch on which optimiser runs.
`OPTIMIZERS` is the registry the ``optimizer`` setting names.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.io.training import TrainParams
from bvphys.learn.cma import Search, generation, new_optimizer, replay, tell, training_search
from bvphys.learn.spsa import Adam, perturbations, spsa_gradient

FloatArray = NDArray[np.float64]
#: ``returns(rng, theta (M, P)) -> (mean returns (M,), completed (M,))``
Objective = Callable[[np.random.Generator, FloatArray], tuple[FloatArray, FloatArray]]


class Optimizer(Protocol):
    """What the trainer asks of an optimiser (module docstring)."""

    #: history.csv columns (before the weights), ``iteration`` first
    columns: ClassVar[list[str]]

    def step(
        self, k: int, phi: FloatArray, rng: np.random.Generator, returns: Objective
    ) -> tuple[FloatArray, dict[str, Any], dict[str, Any]]:
        """Iteration ``k`` (from 1) from ``phi (P,)``: ``(new phi, the history row's
        columns, what else the row keeps for a resume)``."""
        ...

    def checkpoint(self) -> dict[str, Any] | None:
        """The optimiser's own state for ``checkpoint.json`` (None: it replays)."""
        ...

    def restore(
        self, saved: Any, k: int, phi: FloatArray, history: list[dict[str, Any]], where: Path
    ) -> None:
        """Take the state of a checkpoint at iteration ``k`` (refusing a corrupt one)."""
        ...


class SpsaAdam:
    """SPSA's gradient (eqs. 8-9) and Adam's ascent step (eq. 10)."""

    columns: ClassVar[list[str]] = [
        "iteration",
        "return",
        "return_plus",
        "return_minus",
        "c_k",
        "alpha_k",
        "grad_norm",
        "completed",
    ]

    def __init__(
        self,
        params: TrainParams,
        theta0: FloatArray,
        seed: int,
        bounds: FloatArray | None = None,
    ) -> None:
        self.p = params
        sp = params.spsa
        self.adam = Adam(sp.beta1, sp.beta2, sp.adam_eps)

    def step(
        self, k: int, phi: FloatArray, rng: np.random.Generator, returns: Objective
    ) -> tuple[FloatArray, dict[str, Any], dict[str, Any]]:
        p, n = self.p, self.p.spsa.perturbations
        c_k = p.c_k(k)
        deltas = perturbations(rng, n, phi.size, c_k)
        r, completed = returns(rng, np.concatenate([phi + deltas, phi - deltas]))
        d_r = r[:n] - r[n:]
        grad = spsa_gradient(deltas, d_r)
        alpha = p.alpha_k(k)
        new = self.adam.step(phi, grad, alpha)
        row = {
            "iteration": k,
            "return": float(r.mean()),
            "return_plus": float(r[:n].mean()),
            "return_minus": float(r[n:].mean()),
            "c_k": c_k,
            "alpha_k": alpha,
            "grad_norm": float(np.linalg.norm(grad)),
            "completed": float(completed.mean()),
        }
        return new, row, {}

    def checkpoint(self) -> dict[str, Any] | None:
        return self.adam.state()

    def restore(
        self, saved: Any, k: int, phi: FloatArray, history: list[dict[str, Any]], where: Path
    ) -> None:
        if not isinstance(saved, dict) or saved.get("k") != k:
            raise BvphysError(f"{where} is corrupt: the Adam state does not match iteration {k}")
        m = checked_floats(saved.get("m"), phi.size if k else None, "adam.m", where)
        v = checked_floats(saved.get("v"), phi.size if k else None, "adam.v", where)
        if np.any(v < 0) or m.size != v.size:
            raise BvphysError(f"{where} is corrupt: adam.v must be >= 0, the size of adam.m")
        self.adam.load(saved)


class Cmaes:
    """CMA-ES (`bvphys.learn.cma`) over a `Search`:
    generation k's candidates and the current mean on the same episodes; the mean's
    return is the learning curve, the candidates' returns update the optimiser. Its
    state is not stored: a resume replays the generations (a reseeding search)."""

    columns: ClassVar[list[str]] = [
        "iteration",
        "return",
        "return_best",
        "return_candidates",
        "cma_sigma",
        "completed",
    ]

    def __init__(self, search: Search) -> None:
        self.search = search
        self.cma = new_optimizer(search)

    @classmethod
    def training(
        cls,
        params: TrainParams,
        theta0: FloatArray,
        seed: int,
        bounds: FloatArray | None = None,
    ) -> Cmaes:
        """The trainer's CMA-ES (`bvphys.learn.cma.training_search`), in ``bounds``
        ``(P, 2)`` where the family has its own."""
        search = training_search(theta0, params, seed)
        return cls(search if bounds is None else replace(search, bounds=bounds))

    def step(
        self, k: int, phi: FloatArray, rng: np.random.Generator, returns: Objective
    ) -> tuple[FloatArray, dict[str, Any], dict[str, Any]]:
        cands = generation(self.cma, self.search, k)
        r, completed = returns(rng, np.vstack([phi[None, :], cands]))
        fitness = [-float(v) for v in r[1:]]
        tell(self.cma, cands, fitness)
        new = np.asarray(self.cma.mean, dtype=np.float64).copy()
        row = {
            "iteration": k,
            "return": float(r[0]),
            "return_best": float(r[1:].max()),
            "return_candidates": float(r[1:].mean()),
            "cma_sigma": float(self.cma._sigma),  # cmaes has no public getter
            "completed": float(completed.mean()),
        }
        return new, row, {"theta": new.tolist(), "fitness": fitness}

    def checkpoint(self) -> dict[str, Any] | None:
        return None

    def restore(
        self, saved: Any, k: int, phi: FloatArray, history: list[dict[str, Any]], where: Path
    ) -> None:
        """Rebuilt from the checkpoint's generations; refused unless it ends at the
        stored mean (the checkpoint was edited, or made by another ``cmaes``)."""
        for row in history:
            checked_floats(row.get("fitness"), self.search.population, "history fitness", where)
        try:
            cma = replay(self.search, history)
        except Exception as exc:  # noqa: BLE001 - any failure of the replay is a refusal
            msg = f"{where} is corrupt: its CMA-ES generations do not replay ({exc})"
            raise BvphysError(msg) from None
        if not np.array_equal(np.asarray(cma.mean), phi):
            raise BvphysError(
                f"{where} does not replay to its own mean (edited, or made with another "
                "cmaes version); start the run afresh in another --out"
            )
        self.cma = cma


#: The optimisers by the name of the ``optimizer`` setting: ``make(params, theta0, seed,
#: bounds)`` (SPSA takes no bounds).
OPTIMIZERS: dict[str, Callable[[TrainParams, FloatArray, int, FloatArray | None], Optimizer]] = {
    "spsa": SpsaAdam,
    "cmaes": Cmaes.training,
}
#: Their history columns, by the same names.
COLUMNS: dict[str, list[str]] = {"spsa": SpsaAdam.columns, "cmaes": Cmaes.columns}


def checked_floats(value: Any, n: int | None, what: str, path: Path) -> FloatArray:
    """``value`` as ``n`` finite floats (any length if ``n`` is None), or a clear refusal."""
    ok = isinstance(value, list) and all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    )
    arr = np.asarray(value if ok else [], dtype=float)
    if not ok or (n is not None and arr.size != n) or not np.all(np.isfinite(arr)):
        want = "numbers" if n is None else f"{n} numbers"
        raise BvphysError(f"{path} is corrupt: {what} must be a list of {want} (finite)")
    return arr

"""SPSA gradient estimates (eqs. 8-9) and Adam (eq. 10): the optimiser, nothing else.

SPSA (Spall 1992). At iteration k (from 1) draw P perturbations
``Delta_j = c_k * delta_j``, ``delta_j`` i.i.d. +-1 (Bernoulli 1/2), ``c_k = C0 / k^gamma``,
and measure ``dR_j = R(Phi + Delta_j) - R(Phi - Delta_j)`` (eq. 8). Since
``dR ~= 2 Delta . grad R``, eq. (9) is the least-squares regression

    grad R = (Delta^T Delta)^-1 Delta^T dR / 2

used when ``P >= N`` (enough perturbations to pin down all N weights). For ``P < N``
the matrix ``Delta^T Delta`` is singular; we replace it by its expectation ``P c_k^2 I``,
which gives the classical SPSA average ``mean_j dR_j / (2 Delta_j)``: unbiased on a
quadratic, with an ``O(c_k^2)`` bias otherwise.

Adam (Kingma & Ba) then *ascends* R (eq. 10):
``Phi_{k+1} = Phi_k + alpha m_hat / (sqrt(v_hat) + eps)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def perturbations(rng: np.random.Generator, p: int, n: int, c_k: float) -> FloatArray:
    """``(P, N)`` perturbations ``c_k * (+-1)``."""
    signs = 2.0 * rng.integers(0, 2, size=(p, n)).astype(np.float64) - 1.0
    return np.asarray(c_k * signs, dtype=np.float64)


def spsa_gradient(deltas: FloatArray, dR: FloatArray) -> FloatArray:
    """Gradient estimate ``(N,)`` from perturbations ``(P, N)`` and ``dR (P,)`` (eq. 9)."""
    p, n = deltas.shape
    if p >= n:
        g, *_ = np.linalg.lstsq(2.0 * deltas, dR, rcond=None)
        return np.asarray(g, dtype=np.float64)
    return np.asarray((dR[:, None] / (2.0 * deltas)).mean(axis=0), dtype=np.float64)


@dataclass
class Adam:
    """Adam state for ascent (eq. 10). ``m``, ``v``: ``(N,)`` moment estimates; ``k``: steps."""

    beta1: float = 0.9
    beta2: float = 0.999
    eps: float = 1e-8
    m: FloatArray = field(default_factory=lambda: np.zeros(0))
    v: FloatArray = field(default_factory=lambda: np.zeros(0))
    k: int = 0

    def step(self, phi: FloatArray, grad: FloatArray, alpha: float) -> FloatArray:
        """Return ``phi`` moved uphill along ``grad`` by one Adam step of size ``alpha``."""
        if self.m.shape != grad.shape:
            self.m = np.zeros_like(grad)
            self.v = np.zeros_like(grad)
        self.k += 1
        self.m = self.beta1 * self.m + (1 - self.beta1) * grad
        self.v = self.beta2 * self.v + (1 - self.beta2) * grad * grad
        m_hat = self.m / (1 - self.beta1**self.k)
        v_hat = self.v / (1 - self.beta2**self.k)
        return np.asarray(phi + alpha * m_hat / (np.sqrt(v_hat) + self.eps), dtype=np.float64)

    def state(self) -> dict[str, Any]:
        return {"m": self.m.tolist(), "v": self.v.tolist(), "k": self.k}

    def load(self, state: dict[str, Any]) -> None:
        self.m = np.asarray(state["m"], dtype=float)
        self.v = np.asarray(state["v"], dtype=float)
        self.k = int(state["k"])

"""The statistics every experiment shares: binomial intervals, standard errors, verdicts.

* `wilson_interval` — the Wilson score interval of a binomial proportion
  (scipy's ``binomtest(...).proportion_ci(method="wilson")``);
* `binomial_se` — ``sqrt(p (1 - p) / n)``, the standard error of a rate;
* `paired_se` — the standard error of ``mean(a) - mean(b)`` when both ran on the
  same draws (per-trajectory outcomes, equal counts): ``sd(a - b) / sqrt(n)``, which
  common random numbers make small; `unpaired_se` when they did not;
* `verdict` — ``above`` / ``below`` / ``within``: a difference beyond ``z``
  standard errors either way (`VERDICT_Z` = 2: a two-sided false alarm of about
  4.6% per verdict under a normal error).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError

#: The verdicts' margin, in standard errors (two-sided, about 5% false alarm).
VERDICT_Z = 2.0
#: The 95% two-sided normal quantile.
Z95 = 1.959963984540054


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval ``(lo, hi)`` of ``successes`` of ``n`` (default 95%)."""
    if n <= 0:
        raise BvphysError("a success rate needs at least one trial")
    from scipy.stats import binomtest  # lazily: scipy.stats costs ~0.3 s at every CLI start

    ci = binomtest(int(successes), int(n)).proportion_ci(confidence, method="wilson")
    return float(ci.low), float(ci.high)


def binomial_se(p: float, n: int) -> float:
    """``sqrt(p (1 - p) / n)``: the standard error of a rate ``p`` over ``n`` trials."""
    return math.sqrt(max(p * (1 - p), 0.0) / n)


def unpaired_se(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """The standard error of ``mean(a) - mean(b)`` for independent samples."""
    return math.hypot(
        float(np.std(a, ddof=1)) / math.sqrt(a.size), float(np.std(b, ddof=1)) / math.sqrt(b.size)
    )


def paired_se(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """The standard error of ``mean(a) - mean(b)``: paired (``sd(a - b) / sqrt(n)``)
    when both are per-trajectory outcomes on the same draws (equal counts), else
    unpaired."""
    if a.size != b.size:
        return unpaired_se(a, b)
    return float(np.std(a - b, ddof=1) / math.sqrt(a.size)) if a.size > 1 else 0.0


def verdict(difference: float, se: float, z: float = VERDICT_Z) -> str:
    """``above`` / ``below`` where ``difference`` exceeds ``z * se`` either way, else
    ``within``."""
    margin = z * se
    return "above" if difference > margin else "below" if -difference > margin else "within"


def percent(p: float, se: float) -> str:
    """``"p ± 2 SE"`` in percent, one decimal (a rate in a report's table)."""
    return f"{100 * p:.1f} ± {200 * se:.1f}"

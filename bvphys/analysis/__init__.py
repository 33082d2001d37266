"""Analysis of rollouts and controllers (imports ``sim`` and below, and ``io``).

``evaluate`` (Tables I/II statistics, Wilson intervals), ``moments`` (the
linear-noise moment equations of eq. 5), ``equilibrium`` (the zero of F, Fig. 2),
``baseline`` (the best line ``a (4 - s)``), ``smoothing`` (learning curves).
"""

from bvphys.analysis.equilibrium import Equilibrium, equilibrium
from bvphys.analysis.evaluate import evaluate, evaluate_tables
from bvphys.analysis.moments import Moments, moments

__all__ = ["Equilibrium", "Moments", "equilibrium", "evaluate", "evaluate_tables", "moments"]

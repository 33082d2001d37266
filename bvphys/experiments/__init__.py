"""One runner per table and figure of the paper, each driven by a scenario.

:func:`run_experiment` dispatches on ``scenario.experiment.kind`` and returns a
:class:`~bvphys.experiments.common.Result` (tables to print, data to save, figures).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bvphys.errors import BvphysError
from bvphys.experiments.common import Result
from bvphys.scenario import Scenario


def run_experiment(scenario: Scenario, seed: int, out: Path) -> Result:
    """Run ``scenario`` with root seed ``seed``, writing any artefacts under ``out``."""
    ss = np.random.SeedSequence(seed)
    kind = scenario.experiment.kind
    if kind in ("table1", "table2", "evaluate"):
        from bvphys.experiments import tables

        return tables.run(scenario, ss, out)
    if kind in ("train", "sweep", "baseline", "fig2", "fig3"):
        from bvphys.experiments import learning

        return learning.run(scenario, ss, out)
    if kind in ("fig4", "fig5"):
        from bvphys.experiments import figures

        return figures.run(scenario, ss, out)
    if kind in ("reproduce", "suite"):
        from bvphys.experiments import reproduce

        return reproduce.run(scenario, ss, out)
    raise BvphysError(f"experiment kind {kind!r} has no runner")  # pragma: no cover

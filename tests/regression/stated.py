"""Numbers the specification states (``MODEL.md``), in one place for every test that
holds our code to them: never a number this code produced (issue 35)."""

from __future__ import annotations

#: MODEL.md, "Clipping and the SDE": the kinematic vehicle (wheels clipped at 0) ends
#: closer than the unclipped eq. (5), mean final S "about +0.02 at sigma = 0.06, +0.035
#: at 0.1"; "about" read as +- 0.005 (half a unit of the stated 0.01 digit at 0.06, the
#: stated last digit at 0.1, the wider read for both). sigma -> (gap, its allowance).
CLIPPING_GAP: dict[float, tuple[float, float]] = {0.06: (0.02, 0.005), 0.1: (0.035, 0.005)}

#: MODEL.md, "Clipping and the SDE": "Unclipped, the two agree to the third digit": the
#: third significant digit of the mean final S (about 3-4), half a unit of it, beyond the
#: paired Monte Carlo error.
UNCLIPPED_AGREEMENT = 0.005

#: MODEL.md, "Wheelbase": the fitted d reproduces Table I with an RMSE "about 0.1" (the
#: stimulus at the mean final position, over the 11 sigmas); "about" read as +- 0.05 (half
#: the stated digit). (RMSE, allowance).
TABLE1_RMSE = (0.1, 0.05)

#: MODEL.md, "Table II": the paper's rates come from 50 trajectories per sigma.
PAPER_TABLE2_TRIALS = 50

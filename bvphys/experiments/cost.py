"""What a scenario's experiment will cost, estimated before it runs (`bvphys.io.budget`):
its vehicle-steps and the memory of its largest batch.

The estimates follow each runner's loops (the reduced ``--quick`` version's sizes
where it is one); they are upper bounds of the order of magnitude, not accounts: their
job is to refuse a scenario that asks for 10,000 sigmas of a million vehicles before it
allocates anything, not to predict seconds.
"""

from __future__ import annotations

from bvphys.io.budget import VEHICLE_BYTES, check
from bvphys.io.scenario import Scenario, load_scenario
from bvphys.io.training import QUICK, TrainParams
from bvphys.model.params import steps_for
from bvphys.model.seeker import BayesSeeker


def training_cost(
    params: TrainParams, overrides: dict[str, object] | None, h: float
) -> tuple[float, float]:
    """`_training` of ``params`` with the command line's ``overrides``."""
    from bvphys.io.training import override

    return _training(override(params, **(overrides or {})), h)


def _training(params: TrainParams, h: float) -> tuple[float, float]:
    """A training run's vehicle-steps and its batch's memory."""
    candidates = (
        params.cmaes.population + 1
        if params.optimizer == "cmaes"
        else 2 * params.spsa.perturbations
    )
    b = candidates * params.episodes
    return float(params.iterations) * b * steps_for(params.t_f, h), float(b * VEHICLE_BYTES)


def _quick(n: int, quick: bool, cap: int = 500) -> int:
    return min(n, cap) if quick else n


def estimate(scenario: Scenario, quick: bool = False) -> tuple[float, float]:
    """``(vehicle-steps, bytes)`` of ``scenario``'s experiment (module docstring)."""
    ex, h = scenario.experiment, scenario.sim.h
    kind = ex.kind
    quick = quick or ex.quick
    steps = max(steps_for(d, h) for d in ex.durations)
    n_sig = len(ex.sigmas)
    n_ctrl = max(1, len(ex.controllers))
    if kind in ("evaluate", "table1", "table2", "fig4", "fig5"):
        n = _quick(ex.trajectories, quick)
        if kind == "table2":
            n = ex.trials + _quick(ex.trials_large, quick)
        b = n_sig * n
        return float(n_ctrl * len(ex.durations) * b * steps), float(b * (VEHICLE_BYTES + 24))
    training = scenario.training
    if quick:  # the quick stand-in of the preset (bvphys.experiments.common.RunContext)
        training = scenario.training_for(QUICK.get(training.preset, "quick"))
    if kind in ("train", "baseline"):
        return _training(training, h)
    if kind in ("sweep", "fig2", "fig3"):
        vs, mem = _training(training, h)
        return vs * n_sig * (min(ex.runs, 2) if quick else ex.runs), mem
    if kind == "frontier":
        from bvphys.experiments.frontier import _quick as quick_frontier

        fp = quick_frontier(scenario.frontier) if quick else scenario.frontier
        b = (fp.population + 1) * fp.episodes
        runs = (len(fp.weights) + len(fp.variants)) * fp.restarts * (n_sig + len(fp.verdict_sigmas))
        return float(runs * fp.generations * b * steps), float(b * VEHICLE_BYTES)
    if kind == "beyond":
        bp = scenario.beyond.quick() if quick else scenario.beyond
        b = (bp.population + 1) * bp.episodes
        trains = 2.0 * len(bp.frontier_sigmas) * bp.generations * b * steps
        grid = len(bp.taus) * len(bp.lines) * len(bp.tau_sigmas) * bp.select_trajectories
        evals = n_sig * n_ctrl * (ex.trajectories + ex.trials_large)
        return trains + float(grid + evals) * steps, float(b * VEHICLE_BYTES)
    if kind == "ladder":
        lp = scenario.ladder.quick() if quick else scenario.ladder
        long = steps_for(20.0, h)
        b = lp.population * lp.episodes
        trains = n_sig * lp.seeds * len(lp.classes) * lp.generations * (b + lp.episodes) * steps
        evals = n_sig * (len(lp.classes) * lp.seeds * ex.trajectories + lp.seeker_trajectories)
        seeker = BayesSeeker(grid=lp.grid, box=lp.box)
        memory = float(seeker.state_bytes(lp.seeker_trajectories))
        return float(trains + evals * long), memory + lp.seeker_trajectories * VEHICLE_BYTES
    if kind in ("reproduce", "suite"):
        from bvphys.experiments.reproduce import PAPER_SCENARIOS

        refs = PAPER_SCENARIOS if kind == "reproduce" else ex.scenarios
        total, peak = 0.0, 0.0
        for ref in refs:
            path = scenario.resolve(ref)
            sub = load_scenario(path if path.is_file() else ref)
            vs, mem = estimate(sub, quick)
            total, peak = total + vs, max(peak, mem)
        return total, peak
    return float(n_sig * ex.trajectories * steps), float(n_sig * ex.trajectories * VEHICLE_BYTES)


def check_scenario(scenario: Scenario, quick: bool = False, allow_large: bool = False) -> None:
    """Refuse a scenario whose experiment is too large for this machine (memory) or, unless
    allowed, for the work limit (`bvphys.io.budget.check`)."""
    vs, mem = estimate(scenario, quick)
    check(f"scenario {scenario.name} ({scenario.experiment.kind})", vs, mem, allow_large)

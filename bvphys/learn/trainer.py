"""Learning the RBF connection function: SPSA + Adam (eqs. 8-10) or CMA-ES.

Both optimisers work on the same objective (`bvphys.learn.objective`): at
iteration k all the weight vectors of the step (SPSA's 2P perturbed vectors; a CMA-ES
generation's candidates and its mean) run as one batch of vehicles on the *same* E
episodes (start poses and noise: common random numbers). Randomness of iteration k comes
from ``SeedSequence(seed, spawn_key=(k,))``, so a resumed run draws exactly what the
uninterrupted one did.

Files in the run directory: ``checkpoint.json`` (every ``checkpoint_every`` iterations
and at the end, atomically: the parameters, the optimiser's state, the history),
``history.csv`` (one row per iteration, appended as it goes), ``controller.json`` (the
learnt controller, with the scenario and seed). The trainer draws nothing:
`Trainer.history` holds the rows after `Trainer.run`, and the caller plots
them (`bvphys.viz.plots.history_figure`).
"""

from __future__ import annotations

import csv
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.io.files import read_json, to_json_text, write_csv, write_json, write_text
from bvphys.io.mapping import from_mapping
from bvphys.io.progress import bar
from bvphys.io.scenario import Scenario, parse_scenario
from bvphys.io.training import TrainParams, override
from bvphys.learn.families import Family, OwnFamily, RBFFamily
from bvphys.learn.objective import episode_sigmas, episode_starts
from bvphys.learn.optimizers import COLUMNS, OPTIMIZERS, Optimizer, SpsaAdam, checked_floats
from bvphys.model import registry
from bvphys.model.controllers import MAX_PARAMETER, RBFController
from bvphys.model.protocol import Controller
from bvphys.model.seeding import run_seed

FloatArray = NDArray[np.float64]

HISTORY_COLUMNS = SpsaAdam.columns
CHECKPOINT_FORMAT = 1
#: stands for the history in a checkpoint's text until its rows are spliced in
_HISTORY = "\u0000bvphys-history\u0000"


@dataclass
class TrainState:
    """Where a run is: ``k`` iterations done, parameters ``phi (P,)``, the optimiser
    (`bvphys.learn.optimizers`, its own state inside), the history rows."""

    k: int
    phi: FloatArray
    optimizer: Optimizer
    history: list[dict[str, Any]] = field(default_factory=list)
    #: the history rows' JSON texts so far (each row encoded once, not at every checkpoint)
    encoded: list[str] = field(default_factory=list, repr=False, compare=False)

    def history_json(self) -> str:
        """The JSON text of `history` (what ``json.dumps`` gives for the list),
        encoding only the rows added since the last call."""
        for row in self.history[len(self.encoded) :]:
            self.encoded.append(to_json_text(row, indent=None)[:-1])
        return "[" + ", ".join(self.encoded) + "]"


def fingerprint(
    scenario: Scenario, params: TrainParams, seed: int, family: dict[str, Any] | None = None
) -> str:
    """A hash of everything that determines a run's numbers (world, settings, seed, and
    the controller a family of one's own starts from)."""
    doc: dict[str, Any] = {
        "world": repr(scenario.world),
        "h": scenario.sim.h,
        "params": params.to_dict(),
        "seed": seed,
    }
    doc |= family or {}
    text = json.dumps(doc, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class Trainer:
    """One training run on a scenario (SPSA + Adam, or CMA-ES, as ``params.optimizer``
    says) of the paper's RBF controller, or of ``controller``, any controller with the
    capability ``parameters`` (`bvphys.learn.families.OwnFamily`).

    Args:
        scenario: the world and noise to train in (``noise.sigma``) and the settings.
        params: the training settings (a preset merged with the scenario's table).
        seed: root seed of the run.
        out: the run directory (checkpoints, history, controller).
        controller: the start of a controller of one's own (None: the RBF).
    """

    def __init__(
        self,
        scenario: Scenario,
        params: TrainParams,
        seed: int | np.random.SeedSequence,
        out: Path,
        controller: Controller | None = None,
    ) -> None:
        self.scenario, self.params, self.out = scenario, params, Path(out)
        #: the run's integer seed (``run_seed``: an int, or a SeedSequence's)
        self.seed = run_seed(seed)
        self.family: Family = RBFFamily(params) if controller is None else OwnFamily(controller)
        #: the starting parameters
        self.theta0 = self.family.theta0
        rbf = self.family if isinstance(self.family, RBFFamily) else None
        self.filter = None if rbf is None else rbf.filter
        self.columns = COLUMNS[params.optimizer] + (["tau"] if self.filter else [])
        self.fp = fingerprint(scenario, params, self.seed, self.family.describe())
        #: the history rows (one dict per iteration) after `run`.
        self.history: list[dict[str, Any]] = []

    # -- state ----------------------------------------------------------------------
    def new_optimizer(self) -> Optimizer:
        """The optimiser the settings name, at the run's start (in the family's bounds
        where it has them)."""
        make = OPTIMIZERS[self.params.optimizer]
        return make(self.params, self.theta0, self.seed, self.family.bounds())

    def fresh(self) -> TrainState:
        return TrainState(0, self.theta0.copy(), self.new_optimizer())

    def load(self) -> TrainState:
        """The state of ``out/checkpoint.json``; refuses one from another run."""
        path = self.out / "checkpoint.json"
        if not path.is_file():
            raise BvphysError(
                f"no checkpoint to resume in {self.out}; start the run without --resume"
            )
        ck = self._read(path)
        if ck.get("fingerprint") != self.fp:
            raise BvphysError(
                f"{path} is from a different run (scenario {ck.get('scenario')!r}, "
                f"optimizer {ck.get('optimizer', 'spsa')!r}, preset {ck.get('preset')!r}, "
                f"seed {ck.get('seed')}); resume it with the same scenario, optimizer, "
                "preset, options and seed, or use another --out"
            )
        k, phi, history = _state_of(
            ck, path, self.family, self.params, self.columns, self.theta0.size
        )
        optimizer = self.new_optimizer()
        optimizer.restore(ck.get("adam"), k, phi, history, path)
        return TrainState(k, phi, optimizer, history)

    @classmethod
    def from_checkpoint(cls, out: Path) -> Trainer:
        """The run in ``out`` as it was started: its scenario, settings and seed, from its
        checkpoint (refused when the checkpoint is missing, corrupt or too old to hold
        them)."""
        path = Path(out) / "checkpoint.json"
        if not path.is_file():
            raise BvphysError(f"no checkpoint to resume in {out}; start the run without --resume")
        ck = cls._read(path)
        saved = ck.get("resume")
        if not isinstance(saved, dict) or not isinstance(saved.get("scenario"), dict):
            raise BvphysError(
                f"{path} does not record its scenario (an older checkpoint); resume it "
                f"with its scenario and options: bvphys train SCENARIO --resume {out} ..."
            )
        seed = ck.get("seed")
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            raise BvphysError(f"{path} is corrupt: seed must be an integer >= 0")
        where = saved.get("scenario_path")
        try:
            scenario = parse_scenario(saved["scenario"], Path(where) if where else None)
            params = from_mapping(TrainParams, saved.get("params"), "checkpoint training")
            own = saved.get("controller")
            start = None if own is None else registry.from_json(own, f"{path} controller")
        except BvphysError as exc:
            raise BvphysError(f"{path} is corrupt: {exc}") from None
        return cls(scenario, params, seed, out, start)

    @staticmethod
    def _read(path: Path) -> dict[str, Any]:
        """The checkpoint's JSON object, its format checked."""
        ck = read_json(path, "checkpoint")
        if not isinstance(ck, dict) or "format" not in ck:
            raise BvphysError(f"{path} is not a bvphys training checkpoint")
        fmt = ck["format"]
        if isinstance(fmt, int) and not isinstance(fmt, bool) and fmt > CHECKPOINT_FORMAT:
            raise BvphysError(
                f"{path} has checkpoint format {fmt}, newer than this bvphys reads "
                f"({CHECKPOINT_FORMAT}); upgrade bvphys"
            )
        if fmt != CHECKPOINT_FORMAT:
            raise BvphysError(f"{path} is not a bvphys training checkpoint")
        return ck

    def has_own_checkpoint(self) -> bool:
        """Whether ``out`` holds a checkpoint of this very run (same fingerprint); a
        checkpoint that cannot be read is refused, not taken for someone else's."""
        path = self.out / "checkpoint.json"
        return path.is_file() and self._read(path).get("fingerprint") == self.fp

    def save(self, state: TrainState) -> None:
        """Write ``out/checkpoint.json`` atomically; the history's text is spliced in
        (each row encoded once per run: re-encoding a 500-row history at every checkpoint
        cost a tenth of a paper-preset run)."""
        text = to_json_text(
            {
                "format": CHECKPOINT_FORMAT,
                "fingerprint": self.fp,
                "scenario": self.scenario.name,
                "preset": self.params.preset,
                "seed": self.seed,
                "optimizer": self.params.optimizer,
                "k": state.k,
                "phi": state.phi,
                # the optimiser's own state (SPSA's Adam; CMA-ES replays its generations
                # from the history and stores nothing here)
                "adam": state.optimizer.checkpoint(),
                "history": _HISTORY,
                # what `bvphys train --out DIR --resume` alone rebuilds the run from
                "resume": {
                    "scenario": self.scenario.raw,
                    "scenario_path": None
                    if self.scenario.path is None
                    else str(self.scenario.path),
                    "params": self.params.to_dict(),
                }
                | self.family.describe(),
            },
            indent=None,  # compact: written every few iterations, and grows with the run
        )
        marker = json.dumps(_HISTORY)
        assert text.count(marker) == 1
        write_text(self.out / "checkpoint.json", text.replace(marker, state.history_json()))

    # -- one iteration --------------------------------------------------------------
    def iteration(self, state: TrainState) -> None:
        """One iteration of the optimiser (an SPSA step, a CMA-ES generation); its
        randomness (perturbations, episodes) from ``SeedSequence(seed, spawn_key=(k,))``."""
        k = state.k + 1
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(k,)))
        phi, row, replay = state.optimizer.step(k, state.phi, rng, self._returns)
        state.phi, state.k = phi, k
        state.history.append({**row, **self._extra(phi), **replay})

    def _returns(
        self, rng: np.random.Generator, theta: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Mean returns ``(M,)`` of parameters ``theta (M, P)`` on this iteration's
        episodes, and the fraction ``(M,)`` of episodes run to the end."""
        p, world = self.params, self.scenario.world
        starts = episode_starts(rng, p.episodes, p, world)
        sigmas = episode_sigmas(rng, p.episodes, p, world.noise.sigma)
        returns, completed = self.family.returns(
            world, theta, starts, sigmas, rng, p, self.scenario.sim.h
        )
        return returns.mean(axis=1), completed

    def controller_of(self, phi: FloatArray, meta: dict[str, Any] | None = None) -> Controller:
        """The controller of parameters ``phi`` (the RBF: weights and the learnt filter)."""
        return self.family.controller(phi, meta)

    def _extra(self, phi: FloatArray) -> dict[str, Any]:
        """The history's entries of parameters ``phi`` (the RBF's weights and tau)."""
        return self.family.entry(phi)

    def _row(self, h: dict[str, Any]) -> list[Any]:
        return [h[c] for c in self.columns] + list(h[self.family.key])

    # -- the run --------------------------------------------------------------------
    def run(self, resume: bool = False, desc: str = "training") -> Controller:
        """Train to ``params.iterations`` (continuing a checkpoint with ``resume``)."""
        state = self.load() if resume else self.fresh()
        if not resume:
            self.out.mkdir(parents=True, exist_ok=True)
            self.save(state)
        hist_path = self.out / "history.csv"
        prefix = "w" if self.family.key == "weights" else "theta"
        write_csv(
            hist_path,
            self.columns + [f"{prefix}{i}" for i in range(self.family.width)],
            [self._row(h) for h in state.history],
        )
        p = self.params
        with open(hist_path, "a", newline="") as fh:
            writer = csv.writer(fh)
            for _ in bar(range(state.k, p.iterations), desc, total=p.iterations - state.k):
                self.iteration(state)
                writer.writerow(self._row(state.history[-1]))
                fh.flush()
                if state.k % p.checkpoint_every == 0 or state.k == p.iterations:
                    self.save(state)
        meta = {
            "scenario": self.scenario.name,
            "seed": self.seed,
            "preset": p.preset,
            "optimizer": p.optimizer,
            "sigma": self.scenario.world.noise.sigma,
        }
        ctrl = self.controller_of(state.phi, meta)
        write_json(self.out / "controller.json", registry.to_json(ctrl))
        self.history = state.history
        return ctrl


def _state_of(
    ck: dict[str, Any],
    path: Path,
    family: Family,
    params: TrainParams,
    columns: list[str],
    n_params: int | None = None,
) -> tuple[int, FloatArray, list[dict[str, Any]]]:
    """A checkpoint's iteration, parameters and history, every field checked (the
    optimiser checks its own part): a truncated or edited file is refused with a line
    that says so, never resumed from garbage or silently restarted."""
    k = ck.get("k")
    if not isinstance(k, int) or isinstance(k, bool) or not 0 <= k <= params.iterations:
        raise BvphysError(f"{path} is corrupt: k must be an iteration in 0..{params.iterations}")
    n = family.width
    n_params = n if n_params is None else n_params  # the weights (+ log tau)
    phi = checked_floats(ck.get("phi"), n_params, "phi", path)
    if np.any(np.abs(phi) > MAX_PARAMETER):
        raise BvphysError(f"{path} is corrupt: a weight exceeds {MAX_PARAMETER:g}")
    history = ck.get("history")
    if not isinstance(history, list) or len(history) != k:
        raise BvphysError(f"{path} is corrupt: the history must have {k} rows")
    for row in history:
        if not isinstance(row, dict) or any(c not in row for c in columns):
            raise BvphysError(f"{path} is corrupt: a history row lacks its columns")
        checked_floats([row[c] for c in columns], None, "history values", path)
        checked_floats(row.get(family.key), n, f"history {family.key}", path)
    return k, phi, list(history)


def train_or_load(
    scenario: Scenario,
    out: Path,
    seed: int,
    preset: str | None = None,
    **overrides: Any,
) -> RBFController:
    """The controller trained with ``scenario`` into ``out``: the finished run when
    ``out`` holds one with the same settings (its checkpoint is the record), else that
    run resumed from its checkpoint, else a run from scratch. A checkpoint of other
    settings is refused, never replaced (it is another run's), and so is one that cannot
    be read."""
    params = override(scenario.training_for(preset), **overrides)
    trainer = Trainer(scenario, params, seed, out)
    # resume (or, when it is complete, rewrite controller.json from it: no iterations)
    resume = trainer.has_own_checkpoint()
    if not resume and (out / "checkpoint.json").is_file():
        raise BvphysError(
            f"{out} holds a training of other settings (another scenario or options of the "
            f"name {scenario.name!r}); bvphys never replaces a run: choose another --out"
        )
    return cast(RBFController, trainer.run(resume=resume, desc=f"training {scenario.name}"))

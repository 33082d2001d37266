"""Scenario files: TOML (read with ``tomllib``) into frozen, validated dataclasses.

A scenario is data. Every table is optional and defaults to the paper (MODEL.md)::

    format_version = 1                 # files from a newer bvphys are refused
    name = "table1_naive"
    description = "..."

    [stimulus]                         # g0 / (1 + eta (x-c)^T A (x-c))
    g0 = 4.0
    eta = 0.25
    A = [[1.0, 0.0], [0.0, 1.0]]
    centre = [0.0, 0.0]
    # [[stimulus.sources]] ...         # several sources (each: centre, g0, eta, A)

    [vehicle]    delta, wheelbase
    [noise]      sigma, form, offset, slope
    [sim]        h, duration, backend
    [physics]    mass, radius, substeps, servo_gain, friction_limit, ...
    [arena]      half_width, half_height, wall_radius
    [[obstacles]] type = "segment" | "box" | "circle" | "polygon", ...

    [controllers.NAME]                 # named controllers the experiment uses
    type = "naive" | "line" | "rbf"
    a = 1.0                            # line: F = a (s0 - s)
    file = "controller.json"           # rbf: weights file, relative to the scenario
    train = "train/sigma_0.08.toml"    # rbf: or train it with this scenario

    [experiment]                       # what `bvphys run` does
    kind = "table1" | "table2" | "fig2" | ... | "reproduce"
    ...                                # see ExperimentParams

    [training]                         # SPSA + Adam settings (bvphys.learn.spsa.TrainParams)
    [paper]                            # published numbers to compare against
    naive = [3.979, ...]

Unknown keys, wrong types and out-of-range values are rejected with a one-line
`BvphysError` naming the key and the file.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.errors import BvphysError
from bvphys.io.beyond import BeyondParams
from bvphys.io.files import MAX_BYTES, read_bounded
from bvphys.io.ladder import CLASSES as LADDER_CLASSES
from bvphys.io.ladder import LadderParams
from bvphys.io.mapping import convert, from_mapping
from bvphys.io.rundir import check_name
from bvphys.io.swarm import SwarmStudyParams
from bvphys.io.training import TrainParams, train_params
from bvphys.model import registry
from bvphys.model.controllers import check_wiring
from bvphys.model.filters import SensorFilter
from bvphys.model.obstacles import (
    OBSTACLE_TYPES,
    Obstacle,
    arena_walls,
    start_inside_obstacle,
)
from bvphys.model.params import (
    MAX_LENGTH,
    MAX_SIGMA,
    SUCCESS_THRESHOLD,
    NoiseParams,
    PhysicsParams,
    VehicleParams,
    at_most,
    non_negative,
    positive,
    steps_for,
)
from bvphys.model.stimulus import Source, Stimulus
from bvphys.model.world import World
from bvphys.sim.backends import check_backend

FORMAT_VERSION = 1
#: Most vehicles per sigma an experiment may ask for, and most runs (or sigmas).
MAX_PER_SIGMA = 1_000_000
#: Largest published number a [paper] table may hold (percentages, stimulus values).
MAX_PUBLISHED = 1e3
MAX_RUNS = 10_000

#: Every experiment kind and the module of `bvphys.experiments` whose ``run`` runs
#: it: the one list (the scenario check here, the dispatch in ``run_experiment``).
EXPERIMENT_KINDS: dict[str, str] = {
    "evaluate": "tables",
    "table1": "tables",
    "table2": "tables",
    "train": "learning",
    "sweep": "learning",
    "baseline": "learning",
    "fig2": "learning",
    "fig3": "learning",
    "fig4": "figures",
    "fig5": "figures",
    "frontier": "frontier",
    "beyond": "beyond",
    "ladder": "ladder",
    "crowd": "crowd",
    "mutual": "mutual",
    "reproduce": "reproduce",
    "suite": "reproduce",
}


@dataclass(frozen=True)
class SimParams:
    """Time stepping: step ``h`` and duration ``t_f`` (time units), and the backend."""

    #: time step (time units; MODEL.md's 0.05)
    h: float = 0.05
    #: run length t_f (time units)
    duration: float = 8.0
    #: `kinematic` (the reference), `sde` (eqs. 3-5) or `physics` (pymunk)
    backend: str = "kinematic"

    def __post_init__(self) -> None:
        positive("sim.h", self.h)
        positive("sim.duration", self.duration)
        if self.h > self.duration:
            raise BvphysError(
                f"sim.h = {self.h:g} is longer than the run (sim.duration = {self.duration:g})"
            )
        check_backend(self.backend, "sim.backend")
        steps_for(self.duration, self.h)

    @property
    def n_steps(self) -> int:
        """Number of steps ``T = round(duration / h)``."""
        return steps_for(self.duration, self.h)


def obstacle_from_mapping(table: Any, where: str) -> Obstacle:
    """One ``[[obstacles]]`` table -> an obstacle; ``type`` selects the kind."""
    if not isinstance(table, dict) or "type" not in table:
        raise BvphysError(f"{where} needs a type: one of {', '.join(OBSTACLE_TYPES)}")
    kind = table["type"]
    if not isinstance(kind, str) or kind not in OBSTACLE_TYPES:
        raise BvphysError(f"{where}.type must be one of {', '.join(OBSTACLE_TYPES)}, got {kind!r}")
    rest = {k: v for k, v in table.items() if k != "type"}
    obstacle: Obstacle = from_mapping(OBSTACLE_TYPES[kind], rest, where)
    return obstacle


@dataclass(frozen=True)
class StimulusSection:
    """``[stimulus]``: one source (``g0, eta, A, centre``) or ``[[stimulus.sources]]``."""

    #: peak stimulus of the one source (stimulus units; the paper's 4), > 0
    g0: float = 4.0
    #: fall-off rate (1 / length^2; the paper's 0.25), > 0
    eta: float = 0.25
    #: 2x2 symmetric positive definite shape matrix (the paper's identity)
    A: tuple[tuple[float, float], tuple[float, float]] = ((1.0, 0.0), (0.0, 1.0))
    #: the source's position (length units)
    centre: tuple[float, float] = (0.0, 0.0)
    #: several sources, summed (each a `[[stimulus.sources]]` table); replaces the keys above
    sources: tuple[Source, ...] = ()

    def build(self) -> Stimulus:
        if self.sources:
            return Stimulus(self.sources)
        return Stimulus((Source(self.centre, self.g0, self.eta, self.A),))


@dataclass(frozen=True)
class ArenaSection:
    """``[arena]``: walls around ``[-half_width, half_width] x [-half_height, half_height]``."""

    #: the walls' x extent from the origin (length units)
    half_width: float = 4.0
    #: the walls' y extent from the origin (length units)
    half_height: float = 4.0
    #: the walls' half-thickness (length units)
    wall_radius: float = 0.05

    def __post_init__(self) -> None:
        for key in ("half_width", "half_height", "wall_radius"):
            positive(f"arena.{key}", getattr(self, key))
            at_most(f"arena.{key}", getattr(self, key), MAX_LENGTH)


@dataclass(frozen=True)
class ControllerSpec:
    """``[controllers.NAME]``: how to get one controller. ``type`` is a kind of
    `bvphys.model.registry` (``naive``, ``line``, ``rbf``, ``steer``, ``bayes``, an
    entry point's name) or a class of one's own, ``package.module:Class``; ``file`` a
    controller file (relative to the scenario), ``train`` a training scenario to train
    an RBF with; ``filter_tau`` (seconds) adds a low-pass filter of the readings to a
    built or loaded one (a trained controller's filter comes from its training
    scenario); ``params`` are the table's other keys: a line's ``a`` and ``s0``, a class
    of one's own its constructor's arguments."""

    #: a kind (`naive`, `line`, `rbf`, `steer`, `bayes`), an entry point's name or
    #: `package.module:Class`
    type: str = "naive"
    #: a controller file, relative to the scenario
    file: str = ""
    #: a training scenario to train an RBF controller with (instead of `file`)
    train: str = ""
    #: low-pass filter the readings with this time constant (s), > 0
    filter_tau: float | None = None
    #: Braitenberg's wiring: ``ipsilateral`` (3a, the paper's) or ``contralateral`` (2b/3b)
    wiring: str | None = None
    #: the table's other keys: a line's `a` and `s0`, a class of one's own its arguments
    params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.wiring is not None:
            check_wiring(self.wiring)
        if self.wiring not in (None, "ipsilateral") and self.train:
            raise BvphysError("wiring applies to built or loaded controllers, not trained ones")
        kind = registry.kind(self.type)  # a known name or a class path (imported on use)
        if self.train and kind.name != "rbf":
            raise BvphysError(
                f"a {self.type} controller is not trained from a scenario here: give file = "
                "... (bvphys train --rung writes one), or none"
            )
        if kind.needs_file and bool(self.file) == bool(self.train):
            what = (
                "exactly one of file = ... or train = ..." if kind.name == "rbf" else "file = ..."
            )
            raise BvphysError(f"a {self.type} controller needs {what}")
        if self.params and (self.file or self.train):
            key = sorted(self.params)[0]
            raise BvphysError(f"{key!r} does not go with file = or train = (the file says it)")
        if self.filter_tau is not None:
            if self.train:
                raise BvphysError(
                    "filter_tau does not apply to a trained controller: set the filter in "
                    "its training scenario ([training] learn_tau / filter_tau)"
                )
            SensorFilter(self.filter_tau)


def controller_spec(table: Any, where: str) -> ControllerSpec:
    """One ``[controllers.NAME]`` table: its fixed keys checked (`from_mapping`),
    the others kept as ``params`` for the kind to check when it is built."""
    if not isinstance(table, dict):
        raise BvphysError(f"{where} must be a table, got {table!r}")
    fixed = {f.name for f in fields(ControllerSpec)} - {"params"}
    spec: ControllerSpec = from_mapping(
        ControllerSpec, {k: v for k, v in table.items() if k in fixed}, where
    )
    params = {str(k): v for k, v in table.items() if k not in fixed}
    try:
        return replace(spec, params=params)
    except BvphysError as exc:
        raise BvphysError(f"{where}: {exc}") from None


@dataclass(frozen=True)
class ExperimentParams:
    """``[experiment]``: what ``bvphys run`` does with the scenario.

    - `kind` (default table1): one of EXPERIMENT_KINDS
    - `sigmas` (default 0, 0.01 ... 0.1): noise intensities to evaluate / train at
    - `start` (default [-2.8, 0, 0]): start pose x, y, theta
    - `trajectories` (default 4000): vehicles per sigma (Table I, Fig. 4)
    - `trials` (default 50): vehicles per sigma (Table II, paper size)
    - `trials_large` (default 2000): vehicles per sigma (Table II, tight interval)
    - `durations` (default [8, 20]): durations to report (time units)
    - `threshold` (default 3.3): success: final true stimulus >= threshold
    - `controllers` (default ["naive"]): names from [controllers]
    - `runs` (default 10): training runs (seeds) per sigma (Figs. 2-3)
    - `scenarios` (default []): (suite) scenario files to run in turn
    - `quick` (default false): (reproduce) the reduced version
    """

    kind: str = "table1"
    sigmas: tuple[float, ...] = tuple(round(0.01 * i, 2) for i in range(11))
    start: tuple[float, float, float] = (-2.8, 0.0, 0.0)
    trajectories: int = 4000
    trials: int = 50
    trials_large: int = 2000
    durations: tuple[float, ...] = (8.0, 20.0)
    threshold: float = SUCCESS_THRESHOLD
    controllers: tuple[str, ...] = ("naive",)
    runs: int = 10
    scenarios: tuple[str, ...] = ()
    quick: bool = False

    def __post_init__(self) -> None:
        if self.kind not in EXPERIMENT_KINDS:
            raise BvphysError(
                f"kind must be one of {', '.join(EXPERIMENT_KINDS)}, got {self.kind!r}"
            )
        for s in self.sigmas:
            if not (math.isfinite(s) and 0 <= s <= MAX_SIGMA):
                raise BvphysError(
                    f"sigmas must be >= 0 and <= {MAX_SIGMA:g} (noise intensity), got {s}"
                )
        if not self.durations:
            raise BvphysError("durations needs at least one duration (time units)")
        for d in self.durations:
            positive("durations", d)
        for key, top in (
            ("trajectories", MAX_PER_SIGMA),
            ("trials", MAX_PER_SIGMA),
            ("trials_large", MAX_PER_SIGMA),
            ("runs", MAX_RUNS),
        ):
            if not 1 <= getattr(self, key) <= top:
                raise BvphysError(f"{key} must be in 1..{top}, got {getattr(self, key)}")
        if len(self.sigmas) > MAX_RUNS:
            raise BvphysError(f"at most {MAX_RUNS} sigmas, got {len(self.sigmas)}")
        if len(self.start) != 3 or not all(abs(v) <= MAX_LENGTH for v in self.start):
            raise BvphysError(
                f"start must be three numbers of at most {MAX_LENGTH:g} in size (x, y: "
                f"length units; theta: radians), got {list(self.start)}"
            )
        non_negative("threshold", self.threshold)


@dataclass(frozen=True)
class FrontierParams:
    """``[frontier]``: the CMA-ES runs that map what any F(s) reaches (kind ``frontier``).

    - `weights` (default 1:0 3:1 1:1 1:3 0:1): objective weights (8 s : 20 s) of Table II
      success, one CMA-ES run set per pair
    - `restarts` (default 2): runs (seeds) per sigma and weight pair
    - `verdict_sigmas` (default [0.07, 0.09]): more sigmas, run with the extreme weights
      only (for the verdicts at sigma >= 0.07)
    - `generations` (default 80): CMA-ES generations per run
    - `episodes` (default 300): episodes per candidate (common to all)
    - `population` (default 16): candidates per generation
    - `variants` (default neurons=21, monotone): other parametrisations, at the last sigma
    - `variant_weights` (default 1:0 1:1 0:1): their objective weights
    - `lines` (default 0.1 ... 1.0): slopes a of the lines a (4 - s) shown
    """

    weights: tuple[tuple[float, float], ...] = (
        (1.0, 0.0),
        (3.0, 1.0),
        (1.0, 1.0),
        (1.0, 3.0),
        (0.0, 1.0),
    )
    restarts: int = 2
    verdict_sigmas: tuple[float, ...] = (0.07, 0.09)
    generations: int = 80
    episodes: int = 300
    population: int = 16
    variants: tuple[str, ...] = ("neurons=21", "monotone")
    variant_weights: tuple[tuple[float, float], ...] = ((1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
    lines: tuple[float, ...] = (0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0)

    def __post_init__(self) -> None:
        for w in (*self.weights, *self.variant_weights):
            if min(w) < 0 or sum(w) <= 0:
                raise BvphysError(f"frontier weights must be >= 0 and not both 0, got {w}")
        for key in ("restarts", "generations", "episodes", "population"):
            if not 1 <= getattr(self, key) <= 100_000:
                raise BvphysError(f"frontier.{key} must be in 1..100000")
        for v in self.variants:
            if v != "monotone" and not (v.startswith("neurons=") and v[8:].isdigit()):
                raise BvphysError(f"frontier.variants: {v!r} is not monotone or neurons=N")
        for a in self.lines:
            positive("frontier.lines", a)


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario. ``world`` and ``sim`` are ready to pass to ``simulate``."""

    name: str
    description: str
    path: Path | None
    world: World
    sim: SimParams
    experiment: ExperimentParams
    controllers: dict[str, ControllerSpec] = field(default_factory=dict)
    training: TrainParams = field(default_factory=TrainParams)
    paper: dict[str, tuple[float, ...]] = field(default_factory=dict)
    raw: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    training_table: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    frontier: FrontierParams = field(default_factory=FrontierParams)
    beyond: BeyondParams = field(default_factory=BeyondParams)
    ladder: LadderParams = field(default_factory=LadderParams)
    swarm: SwarmStudyParams = field(default_factory=SwarmStudyParams)

    def training_for(self, preset: str | None = None) -> TrainParams:
        """The training settings: `training` (the scenario's preset with its
        ``[training]`` keys on top), or, given another ``preset``, that preset with the
        same explicit keys on top (they always win)."""
        if preset is None or preset == self.training.preset:
            return self.training
        return train_params(self.training_table, preset)

    @property
    def base_dir(self) -> Path:
        """Directory relative paths in the scenario are resolved against."""
        return self.path.parent if self.path is not None else Path.cwd()

    def resolve(self, ref: str) -> Path:
        """A file named in the scenario: relative to the scenario's directory."""
        p = Path(ref)
        return p if p.is_absolute() else self.base_dir / p

    def with_sigma(self, sigma: float) -> Scenario:
        """The same scenario with ``noise.sigma`` replaced."""
        return replace(
            self, world=replace(self.world, noise=replace(self.world.noise, sigma=sigma))
        )


#: The keys a scenario file may have at its top level.
TOP_KEYS = {
    "format_version",
    "name",
    "description",
    "stimulus",
    "vehicle",
    "noise",
    "sim",
    "physics",
    "arena",
    "obstacles",
    "controllers",
    "experiment",
    "training",
    "paper",
    "frontier",
    "beyond",
    "ladder",
    "swarm",
}


def builtin_dir() -> Path:
    """The directory of the scenarios shipped with bvphys (``scenarios/`` in the repo,
    installed as the data package ``bvphys.scenarios``)."""
    try:
        return Path(str(resources.files("bvphys.scenarios")))
    except ModuleNotFoundError:  # running from a source checkout that is not installed
        return Path(__file__).resolve().parents[2] / "scenarios"


def builtin_names() -> list[str]:
    base = builtin_dir()
    return sorted(str(p.relative_to(base).with_suffix("")) for p in base.rglob("*.toml"))


def find_scenario(ref: str | Path) -> Path:
    """A scenario path as given, or a built-in name like ``paper/table1``."""
    p = Path(ref)
    if p.is_file():
        return p
    if p.exists():
        raise BvphysError(f"scenario {p} is not a file; give a .toml file")
    for cand in (builtin_dir() / p, builtin_dir() / f"{p}.toml"):
        if cand.is_file():
            return cand
    raise BvphysError(
        f"scenario file not found: {ref}; give a path to a .toml file or a built-in name "
        f"(e.g. {', '.join(builtin_names()[:4])}, ...)"
    )


def parse_scenario(data: dict[str, Any], path: Path | None = None) -> Scenario:
    """Validate a parsed TOML document into a `Scenario`."""
    version = data.get("format_version", FORMAT_VERSION)
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise BvphysError(f"format_version must be an integer >= 1, got {version!r}")
    if version > FORMAT_VERSION:
        raise BvphysError(
            f"scenario format version {version} is newer than this bvphys reads "
            f"({FORMAT_VERSION}); upgrade bvphys"
        )
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        raise BvphysError(
            f"unknown key {unknown[0]!r}; allowed top-level keys: {', '.join(sorted(TOP_KEYS))}"
        )
    stim = from_mapping(StimulusSection, data.get("stimulus", {}), "stimulus").build()
    vehicle = from_mapping(VehicleParams, data.get("vehicle", {}), "vehicle")
    noise = from_mapping(NoiseParams, data.get("noise", {}), "noise")
    sim = from_mapping(SimParams, data.get("sim", {}), "sim")
    physics = from_mapping(PhysicsParams, data.get("physics", {}), "physics")
    obstacles_raw = data.get("obstacles", [])
    if not isinstance(obstacles_raw, list):
        raise BvphysError("obstacles must be an array of tables: [[obstacles]]")
    obstacles: list[Obstacle] = [
        obstacle_from_mapping(t, f"obstacles[{i}]") for i, t in enumerate(obstacles_raw)
    ]
    if "arena" in data:
        arena = from_mapping(ArenaSection, data["arena"], "arena")
        obstacles += arena_walls(arena.half_width, arena.half_height, arena.wall_radius)
    tables = data.get("controllers", {})
    if not isinstance(tables, dict):
        raise BvphysError("controllers must be a table of tables: [controllers.NAME]")
    controllers = {str(k): controller_spec(t, f"controllers.{k}") for k, t in tables.items()}
    experiment = from_mapping(ExperimentParams, data.get("experiment", {}), "experiment")
    for name in experiment.controllers:
        if name not in controllers and name not in ("naive",):
            raise BvphysError(
                f"experiment.controllers names {name!r} but there is no [controllers.{name}]"
            )
    training_table = data.get("training", {})
    if not isinstance(training_table, dict):
        raise BvphysError(f"[training] must be a table, got {training_table!r}")
    training = train_params(training_table)
    for d in (*experiment.durations, training.t_f):
        steps_for(d, sim.h)
    paper = convert(data.get("paper", {}), dict[str, tuple[float, ...]], "paper")
    for key, values in paper.items():
        if not all(math.isfinite(v) and abs(v) <= MAX_PUBLISHED for v in values):
            raise BvphysError(
                f"paper.{key} must be finite numbers of at most {MAX_PUBLISHED:g} in size "
                "(the published values: percentages or stimulus values)"
            )
    if experiment.kind in ("table1", "table2", "evaluate"):
        n = len(experiment.sigmas)
        for key in experiment.controllers:
            if key in paper and len(paper[key]) != n:
                raise BvphysError(
                    f"paper.{key} has {len(paper[key])} values for {n} sigmas; give one per sigma"
                )
    if "name" in data:
        name = check_name(convert(data["name"], str, "name"), "name")
    else:  # a file's stem, made a plain name
        name = re.sub(r"[^A-Za-z0-9._-]", "_", path.stem) if path else "scenario"
        name = name.strip(".") or "scenario"
    desc = convert(data.get("description", ""), str, "description")
    world = World(stim, vehicle, noise, tuple(obstacles), physics)
    if obstacles:
        if start_inside_obstacle(world.obstacles, np.array([experiment.start]), physics.radius):
            raise BvphysError(
                f"experiment.start {list(experiment.start)} is inside an obstacle; "
                "move the start or the obstacle"
            )
    frontier = from_mapping(FrontierParams, data.get("frontier", {}), "frontier")
    beyond = from_mapping(BeyondParams, data.get("beyond", {}), "beyond")
    ladder = from_mapping(LadderParams, data.get("ladder", {}), "ladder")
    swarm = from_mapping(SwarmStudyParams, data.get("swarm", {}), "swarm")
    for c in swarm.classes if experiment.kind in ("crowd", "mutual") else ():
        if c not in LADDER_CLASSES and c not in controllers:
            raise BvphysError(
                f"swarm.classes names {c!r}: neither a ladder class "
                f"({', '.join(LADDER_CLASSES)}) nor a [controllers.{c}]"
            )
    return Scenario(
        name,
        desc,
        path,
        world,
        sim,
        experiment,
        controllers,
        training,
        paper,
        data,
        training_table,
        frontier,
        beyond,
        ladder,
        swarm,
    )


def load_scenario(ref: str | Path) -> Scenario:
    """Load and validate a scenario file (a path, or a built-in name like ``paper/table1``)."""
    path = find_scenario(ref)
    text = read_bounded(path, "scenario", MAX_BYTES["scenario"])
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise BvphysError(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise BvphysError(f"{path}: nests too deeply to be a scenario") from None
    try:
        return parse_scenario(data, path)
    except BvphysError as exc:
        raise BvphysError(f"{path}: {exc}") from None

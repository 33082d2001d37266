"""Shared pieces of the experiment runners: results, tables, controllers."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.analysis.evaluate import SigmaResult, evaluate_times
from bvphys.errors import BvphysError
from bvphys.io.controllers import build_controller
from bvphys.io.files import csv_text, to_json_text
from bvphys.io.scenario import ControllerSpec, Scenario, load_scenario
from bvphys.io.training import QUICK
from bvphys.model.protocol import Controller
from bvphys.model.seeding import RNGLike, seed_of


@dataclass
class Table:
    """A printable table: ``columns`` names and ``rows`` of values (floats, str)."""

    title: str
    columns: list[str]
    rows: list[list[Any]]
    note: str = ""

    def format(self) -> str:
        def cell(v: Any) -> str:
            if isinstance(v, float):
                return f"{v:.3f}"
            return str(v)

        cells = [[cell(v) for v in row] for row in self.rows]
        widths = [max([len(c)] + [len(r[i]) for r in cells]) for i, c in enumerate(self.columns)]
        line = "  ".join(c.rjust(w) for c, w in zip(self.columns, widths))
        out = [self.title, line, "-" * len(line)]
        out += ["  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in cells]
        if self.note:
            out.append(self.note)
        return "\n".join(out)

    @property
    def id(self) -> str:
        """A stable id: the title made a slug (``table-i-naive-8-s-...``)."""
        return re.sub(r"[^a-z0-9]+", "-", self.title.lower()).strip("-")

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "title": self.title,
            "columns": self.columns,
            "rows": self.rows,
            "note": self.note,
        }

    def tidy(self) -> list[list[Any]]:
        """The table in long form, one row per value: `TIDY_COLUMNS`. The first
        column is the row's key (e.g. ``sigma``); a column named ``±...`` is the error of
        the column before it (not a row of its own); ``n`` is the sample size a column
        (``ours n=50``) or the title (``4000 trajectories``) states, else blank; a cell
        that is not a number goes to ``text`` with ``value`` blank."""
        title_n = re.search(r"(\d+) (?:trajectories|vehicles|draws|runs)", self.title)
        out: list[list[Any]] = []
        for i, row in enumerate(self.rows):
            for j in range(1, len(self.columns)):
                col = self.columns[j]
                if col.startswith("±") or j >= len(row):
                    continue
                value, text = _number(row[j])
                err: Any = ""
                if j + 1 < len(self.columns) and self.columns[j + 1].startswith("±"):
                    err = _number(row[j + 1])[0] if j + 1 < len(row) else ""
                col_n = re.search(r"n=(\d+)", col)
                n = col_n.group(1) if col_n else title_n.group(1) if title_n else ""
                key = f"{self.columns[0]}={row[0]}" if row else ""
                out.append([self.id, i, key, col, value, err, n, text])
        return out


def provenance() -> dict[str, str]:
    """What made the numbers: bvphys's version and those of Python and the numeric
    libraries (no clock or host, so the same run writes the same file)."""
    import platform

    import numba
    import scipy

    from bvphys import __version__

    return {
        "bvphys": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
    }


#: The columns of a run's ``results.csv`` (`Table.tidy`).
TIDY_COLUMNS = ("table_id", "row", "key", "column", "value", "error", "n", "text")


def _number(v: Any) -> tuple[Any, str]:
    """``(value, text)`` of a cell: a number (or a numeric string) as a float and no
    text; anything else no value and its text."""
    if isinstance(v, bool):
        return "", str(v)
    if isinstance(v, int | float):
        return float(v), ""
    try:
        return float(str(v)), ""
    except ValueError:
        return "", str(v)


@dataclass
class Result:
    """What an experiment produced: tables, raw data, figure files, claims."""

    scenario: str
    kind: str
    tables: list[Table] = field(default_factory=list)
    data: dict[str, Any] = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)
    claims: list[dict[str, Any]] = field(default_factory=list)
    #: more files committed with the results (the report), name -> text
    extra: dict[str, str] = field(default_factory=dict)

    def table_ids(self) -> list[str]:
        """Each table's id (`Table.id`), made unique within the run (``-2``, ``-3``)."""
        seen: dict[str, int] = {}
        ids = []
        for t in self.tables:
            seen[t.id] = seen.get(t.id, 0) + 1
            ids.append(t.id if seen[t.id] == 1 else f"{t.id}-{seen[t.id]}")
        return ids

    def to_dict(self, seed: int) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "kind": self.kind,
            "seed": seed,
            "provenance": provenance(),
            "tables": [t.to_dict() | {"id": i} for t, i in zip(self.tables, self.table_ids())],
            "claims": self.claims,
            "figures": self.figures,
            "data": self.data,
        }

    def files(self, seed: int) -> dict[str, str]:
        """The result files, name -> text: ``results.json`` (tables with their ids),
        ``results.csv`` (every table in tidy long form, `Table.tidy`) and `extra`; a
        run commits them as one unit (`bvphys.io.rundir.RunDir.commit`)."""
        rows = [[i, *r[1:]] for t, i in zip(self.tables, self.table_ids()) for r in t.tidy()]
        return {
            "results.json": to_json_text(self.to_dict(seed)),
            "results.csv": csv_text(TIDY_COLUMNS, rows),
        } | self.extra


def paper_column(scenario: Scenario, key: str, n: int) -> list[float | str]:
    """The scenario's published numbers under ``[paper] key``, or blanks."""
    values = scenario.paper.get(key)
    if values is None:
        return [""] * n
    if len(values) != n:
        raise BvphysError(
            f"{scenario.path}: paper.{key} has {len(values)} values for {n} sigmas; "
            "give one per sigma"
        )
    return list(values)


@dataclass(frozen=True)
class RunContext:
    """What every runner of one ``bvphys run`` / ``reproduce`` shares.

    Attributes:
        seed: the root seed; a trained controller's seed derives from it and the training
            scenario's name, so every experiment uses the same controller.
        cache: where trained controllers live (``cache/TRAINING_SCENARIO_NAME/``).
        scheduler, workers: where sweeps run (a Dask address, local processes).
        quick: the reduced version (short training, fewer runs and vehicles).
    """

    seed: int
    cache: Path
    scheduler: str | None = None
    workers: int | None = None
    quick: bool = False

    @property
    def threads(self) -> int:
        """Kernel threads for the evaluations this process runs itself (between sweeps, so
        no worker competes): ``workers`` or every core; the numbers do not depend on it."""
        return self.workers or os.cpu_count() or 1

    def train_seed(self, name: str) -> int:
        import zlib

        ss = np.random.SeedSequence([self.seed, zlib.crc32(name.encode())])
        return seed_of(ss)

    def preset(self, preset: str) -> str:
        """The preset to use: the quick stand-in of ``preset`` in quick mode."""
        if not self.quick:
            return preset
        return QUICK.get(preset, "quick")


def rows_at(
    scenario: Scenario,
    ctrl: Controller,
    sigma: float,
    n: int,
    seed: RNGLike,
    durations: tuple[float, ...],
    start: tuple[float, float, float],
    threads: int = 1,
) -> list[SigmaResult]:
    """An experiment's evaluation of ``ctrl`` at ``sigma``: ``n`` vehicles from ``start``
    on the noise of ``seed`` (the same for every controller it is compared with: paired),
    one run with the scenario's ``[sim]`` step and backend, its figures at each of
    ``durations`` (time units), one `SigmaResult`
    each; ``threads`` kernel threads (the numbers do not depend on them)."""
    rows = evaluate_times(
        scenario.world,
        ctrl,
        [sigma],
        start=start,
        trajectories=n,
        durations=durations,
        h=scenario.sim.h,
        rng=np.random.default_rng(seed),
        backend=scenario.sim.backend,
        threads=threads,
    )
    return [ev[0] for ev in rows]


def built_controller(scenario: Scenario, spec: ControllerSpec) -> Controller:
    """A ``[controllers.NAME]`` that is not trained: built or loaded from its file, in
    the scenario's world (the seeker knows it)."""
    return build_controller(
        spec.type,
        file=scenario.resolve(spec.file) if spec.file else None,
        filter_tau=spec.filter_tau,
        wiring=spec.wiring,
        world=scenario.world,
        params=spec.params,
    )


def get_controller(scenario: Scenario, name: str, ctx: RunContext) -> Controller:
    """The controller ``name`` of the scenario: built in, loaded from a file, or trained.

    A controller with ``train = "..."`` is trained with that scenario into
    ``ctx.cache/TRAINING_SCENARIO_NAME/`` (reused when already there); the others are
    made by `bvphys.io.controllers.build_controller`.
    """
    spec = scenario.controllers.get(name)
    if spec is None:
        if name == "naive":
            return build_controller("naive")
        raise BvphysError(f"no [controllers.{name}] in {scenario.path}")
    if not spec.train:
        return built_controller(scenario, spec)
    from bvphys.learn.trainer import train_or_load

    train_path = scenario.resolve(spec.train)
    train_sc = load_scenario(train_path if train_path.is_file() else spec.train)
    preset = ctx.preset(train_sc.training.preset)
    key = train_sc.name + ("-quick" if ctx.quick else "")
    return train_or_load(train_sc, ctx.cache / key, ctx.train_seed(train_sc.name), preset)


def check_controllers(scenario: Scenario) -> None:
    """Load every controller file and training scenario the experiment names, so that a
    bad one is refused before the run starts (nothing is trained here)."""
    for name in scenario.experiment.controllers:
        spec = scenario.controllers.get(name)
        if spec is None:
            continue
        if spec.file:
            built_controller(scenario, spec)
        elif spec.train:
            path = scenario.resolve(spec.train)
            load_scenario(path if path.is_file() else spec.train)

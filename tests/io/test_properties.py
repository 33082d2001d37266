"""Property tests (Hypothesis): random mutations of valid scenario tables, controller JSON
and training checkpoints either load and run correctly or are refused with a one-line
BvphysError — never another exception, never a partial file.

Mutations: a value replaced by one of the wrong type, NaN, +-inf, a negative or a huge
number; a key removed; an unknown key added; a newer format version; and, for files, the
text truncated. The default run tries a bounded number of examples per property; the
``slow`` twins try many more (``pytest -m slow``).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bvphys.cli import main
from bvphys.errors import BvphysError
from bvphys.io.controllers import controller_from_json, load_controller
from bvphys.io.scenario import load_scenario, parse_scenario
from bvphys.learn.trainer import Trainer
from bvphys.model.controllers import LinearController, RBFController
from bvphys.sim.rollout import simulate

FEW = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
MANY = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])

BAD_VALUES = st.sampled_from(
    [
        "text",
        True,
        [1, 2],
        {"x": 1},
        math.nan,
        math.inf,
        -math.inf,
        -1,
        -0.5,
        0,
        10**12,
        1e300,
        [],
    ]
)

SCENARIO: dict[str, Any] = {
    "format_version": 1,
    "name": "prop",
    "stimulus": {"g0": 4.0, "eta": 0.25, "centre": [0.0, 0.0], "A": [[1.0, 0.0], [0.0, 1.0]]},
    "vehicle": {"delta": 0.1, "wheelbase": 0.045},
    "noise": {"sigma": 0.05, "form": "constant"},
    "sim": {"h": 0.05, "duration": 8.0, "backend": "kinematic"},
    "physics": {"mass": 0.5, "radius": 0.03, "substeps": 4},
    "arena": {"half_width": 4.0, "half_height": 4.0},
    "obstacles": [
        {"type": "circle", "centre": [1.0, 2.0], "radius": 0.3},
        {"type": "box", "centre": [-1.0, -2.0], "size": [0.5, 0.4], "angle": 0.3},
    ],
    "experiment": {
        "kind": "table2",
        "sigmas": [0.0, 0.05],
        "start": [-2.8, 1.2, 0.0],
        "trials": 5,
        "trials_large": 10,
        "durations": [1.0],
    },
    "training": {
        "iterations": 3,
        "episodes": 4,
        "spsa": {"perturbations": 1, "alpha": 0.01},
    },
    "paper": {"naive": [100.0, 90.0]},
}
RBF = {"type": "rbf", "centres": [0.0, 1.0, 2.0], "width": 1.0, "weights": [3.0, 2.0, 1.0]}
LINE = {"type": "line", "a": 0.5, "s0": 4.0}


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path to a value inside nested dicts and lists."""
    out = [prefix] if prefix else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*prefix, i))
    return out


@st.composite
def mutated(draw: st.DrawFn, base: dict[str, Any]) -> dict[str, Any]:
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        what = draw(st.sampled_from(["value", "value", "remove", "unknown", "version"]))
        if what == "value":
            parent[path[-1]] = copy.deepcopy(draw(BAD_VALUES))  # values are shared
        elif what == "remove":
            del parent[path[-1]]
        elif what == "unknown" and isinstance(parent, dict):
            parent["bogus_" + str(path[-1])] = 1.0
        elif what == "version":
            doc["format_version" if "format_version" in base else "format"] = 2
    return doc


def _toml(doc: Any, table: str = "") -> str:
    """A small TOML writer for these documents (floats incl. nan/inf, ints, bools,
    strings, arrays, tables, arrays of tables)."""

    def val(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return (
                "nan"
                if math.isnan(v)
                else ("inf" if v > 0 else "-inf")
                if math.isinf(v)
                else repr(v)
            )
        if isinstance(v, int):
            return str(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{json.dumps(k)} = {val(x)}" for k, x in v.items()) + "}"
        raise TypeError(v)

    lines, tables = [], []
    for k, v in doc.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            tables.append((k, v))
        else:
            lines.append(f"{json.dumps(k)} = {val(v)}")
    for k, v in tables:
        name = f"{table}.{json.dumps(k)}" if table else json.dumps(k)
        if isinstance(v, list):
            for item in v:
                lines.append(f"[[{name}]]")
                lines += [f"{json.dumps(a)} = {val(b)}" for a, b in item.items()]
        else:
            lines.append(f"[{name}]")
            lines += [f"{json.dumps(a)} = {val(b)}" for a, b in v.items()]
    return "\n".join(lines) + "\n"


def _scenario_property(doc: dict[str, Any]) -> None:
    try:
        sc = parse_scenario(doc)
    except BvphysError as exc:
        assert "\n" not in str(exc)
        return
    # accepted: it must simulate (a few vehicles, a short run) with its own settings
    # (kinematic, which refuses obstacles: the world without them; physics is too slow here)
    world = dataclasses.replace(sc.world, obstacles=())
    backend = sc.sim.backend if sc.sim.backend != "physics" else "kinematic"
    roll = simulate(
        world,
        LinearController(),
        np.tile(np.asarray(sc.experiment.start), (3, 1)),
        min(sc.sim.duration, 0.5),
        sc.sim.h,
        np.random.default_rng(0),
        backend=backend,
        record=False,
    )
    assert np.all(np.isfinite(roll.final_poses))


@FEW
@given(mutated(SCENARIO))
def test_mutated_scenarios_load_or_are_refused(doc: dict[str, Any]) -> None:
    _scenario_property(doc)


@pytest.mark.slow
@MANY
@given(mutated(SCENARIO))
def test_mutated_scenarios_load_or_are_refused_many(doc: dict[str, Any]) -> None:
    _scenario_property(doc)


def test_the_toml_writer_round_trips_the_base_scenario(tmp_path: Path) -> None:
    path = tmp_path / "base.toml"
    path.write_text(_toml(SCENARIO))
    sc = load_scenario(path)
    assert sc.world.noise.sigma == 0.05 and len(sc.world.obstacles) == 2 + 4


@FEW
@given(mutated(SCENARIO), st.floats(0.0, 1.0))
def test_mutated_or_truncated_scenario_files_through_the_cli(
    tmp_path_factory: pytest.TempPathFactory, doc: dict[str, Any], cut: float
) -> None:
    """The real command: exit 0 with its file, or exit 2 and no file at all."""
    tmp = tmp_path_factory.mktemp("cli")
    text = _toml(doc)
    (tmp / "s.toml").write_text(text[: int(len(text) * cut)] if cut < 0.5 else text)
    out = tmp / "o" / "e.json"
    code = main(
        [
            "evaluate",
            "--scenario",
            str(tmp / "s.toml"),
            "--sigma",
            "0.05",
            "--vehicles",
            "5",
            "--duration",
            "0.5",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code in (0, 2)
    assert out.exists() == (code == 0)
    if code == 0:
        assert json.loads(out.read_text())["results"]
    else:
        assert not (tmp / "o").exists()


def _controller_property(doc: dict[str, Any]) -> None:
    try:
        ctrl = controller_from_json(doc, "c.json")
    except BvphysError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("c.json")
        return
    assert isinstance(ctrl, LinearController | RBFController)
    s = np.linspace(0.0, 4.0, 9)
    assert np.all(np.isfinite(ctrl.F(s))) and np.all(np.isfinite(ctrl.dF(s)))


@FEW
@given(st.one_of(mutated(RBF), mutated(LINE)))
def test_mutated_controllers_load_or_are_refused(doc: dict[str, Any]) -> None:
    _controller_property(doc)


@pytest.mark.slow
@MANY
@given(st.one_of(mutated(RBF), mutated(LINE)))
def test_mutated_controllers_load_or_are_refused_many(doc: dict[str, Any]) -> None:
    _controller_property(doc)


@FEW
@given(st.integers(0, 200))
def test_truncated_controller_files_are_refused(tmp_path_factory, cut: int) -> None:
    text = json.dumps(RBF)
    path = tmp_path_factory.mktemp("c") / "c.json"
    path.write_text(text[: min(cut, len(text) - 1)])
    with pytest.raises(BvphysError):
        load_controller(path)


QUICK = {"iterations": 4, "episodes": 8, "spsa": {"perturbations": 2}, "checkpoint_every": 1}


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], Path]:
    """A real checkpoint two iterations into a four-iteration run."""
    out = tmp_path_factory.mktemp("ck")
    sc = parse_scenario({"noise": {"sigma": 0.05}, "training": QUICK | {"iterations": 2}})
    Trainer(sc, sc.training, 7, out).run()
    return json.loads((out / "checkpoint.json").read_text()), out


def _checkpoint_property(base_dir: Path, doc: dict[str, Any], tmp: Path) -> None:
    sc = parse_scenario({"noise": {"sigma": 0.05}, "training": QUICK | {"iterations": 2}})
    (tmp / "checkpoint.json").write_text(json.dumps(doc))
    trainer = Trainer(sc, sc.training, 7, tmp)
    try:
        trainer.load()
    except BvphysError as exc:
        assert "\n" not in str(exc)
        return
    ctrl = trainer.run(resume=True)  # accepted: it resumes to the end
    assert np.all(np.isfinite(ctrl.weights_array))


@FEW
@given(st.data())
def test_mutated_checkpoints_resume_or_are_refused(
    checkpoint, tmp_path_factory: pytest.TempPathFactory, data: st.DataObject
) -> None:
    base, base_dir = checkpoint
    doc = data.draw(mutated(base))
    _checkpoint_property(base_dir, doc, tmp_path_factory.mktemp("m"))


@pytest.mark.slow
@MANY
@given(st.data())
def test_mutated_checkpoints_resume_or_are_refused_many(
    checkpoint, tmp_path_factory: pytest.TempPathFactory, data: st.DataObject
) -> None:
    base, base_dir = checkpoint
    doc = data.draw(mutated(base))
    _checkpoint_property(base_dir, doc, tmp_path_factory.mktemp("m"))


def _numeric_places(doc: dict[str, Any], path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every number of a scenario document, as a path (first entries of number lists)."""
    out: list[tuple[Any, ...]] = []
    for k, v in doc.items():
        if isinstance(v, dict):
            out += _numeric_places(v, (*path, k))
        elif isinstance(v, bool):
            continue
        elif isinstance(v, int | float):
            out.append((*path, k))
        elif isinstance(v, list) and v and isinstance(v[0], int | float):
            out.append((*path, k, 0))
        elif isinstance(v, list) and v and isinstance(v[0], list):
            out.append((*path, k, 0, 0))
    return out


NUMBERS = _numeric_places(SCENARIO)
#: No one means these: not finite, or beyond every bound the model derives (lengths of
#: 1e3, field parameters of 1e6, noise of 1e3, counts of 1e6 ... all far below 1e300).
ABSURD = [math.inf, -math.inf, math.nan, 1e300, -1e300]


@pytest.mark.parametrize("bad", ABSURD)
@pytest.mark.parametrize("place", NUMBERS, ids=lambda p: ".".join(map(str, p)))
def test_absurd_numbers_anywhere_are_refused(place: tuple[Any, ...], bad: float) -> None:
    """Issue 26: sim.h = 1e300, an infinite A, alpha = 1e300, paper.naive = inf were
    accepted. Every number of the scenario set to a value no one means is refused with
    one line (a test of refusal, not of "no crash")."""
    doc = copy.deepcopy(SCENARIO)
    d: Any = doc
    for k in place[:-1]:
        d = d[k]
    d[place[-1]] = bad
    with pytest.raises(BvphysError) as err:
        parse_scenario(doc)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("table", "key", "value"),
    [
        ("experiment", "durations", []),
        ("experiment", "start", []),
        ("stimulus", "centre", []),
        (None, "format_version", -1),
        (None, "format_version", 0),
        ("training", "reward_times", []),
    ],
)
def test_empty_lists_and_old_formats_are_refused(table: str | None, key: str, value: Any) -> None:
    doc = copy.deepcopy(SCENARIO)
    (doc[table] if table else doc)[key] = value
    with pytest.raises(BvphysError):
        parse_scenario(doc)


def test_every_numeric_place_is_covered() -> None:
    """The places the property test draws from include the ones the issue names."""
    for place in (("sim", "h"), ("stimulus", "A", 0, 0), ("training", "spsa", "alpha")):
        assert place in NUMBERS

"""The controller registry and protocol (issue 33): kinds by name, classes by their path
and by entry point, capabilities looked up (never by ``isinstance``)."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.io.controllers import build_controller
from bvphys.model import registry
from bvphys.model.controllers import LinearController, RBFController
from bvphys.model.protocol import has, require
from bvphys.model.seeker import BayesSeeker
from bvphys.model.steer import SteerController
from bvphys.model.world import World
from bvphys.sim.rollout import simulate
from tests.vehicles import Memoryless, Smoothed

ROOT = Path(__file__).resolve().parents[2]


def test_every_built_in_kind_round_trips_through_its_file():
    """Each kind's JSON form builds the class back (the registry's one way)."""
    for ctrl in (
        LinearController(),
        LinearController(0.3, 3.8, v_max=4.0),
        RBFController.fit_line(),
        SteerController.naive(),
        BayesSeeker(grid=21),
    ):
        doc = registry.to_json(ctrl)
        assert registry.from_json(doc) == ctrl
        assert registry.kind(doc["type"]).load() is type(ctrl)


def test_a_class_of_ones_own_by_its_path():
    """``tests.vehicles:Smoothed`` is built from its keys (the constructor's arguments),
    written back as its path and fields, and drives simulate like any class."""
    ctrl = build_controller("tests.vehicles:Smoothed", params={"a": 0.5, "k": 0.3})
    assert ctrl == Smoothed(a=0.5, k=0.3)
    doc = registry.to_json(ctrl)
    assert doc == {"type": "tests.vehicles:Smoothed", "a": 0.5, "s0": 4.0, "k": 0.3}
    assert registry.from_json(doc) == ctrl
    roll = simulate(World(), ctrl, np.array([[-2.8, 1.2, 0.0]]), 2.0, 0.05, 0, sigma=0.05)
    assert roll.poses.shape == (41, 1, 3)
    plain = registry.to_json(Memoryless())
    assert plain == {"type": "tests.vehicles:Memoryless"}


def test_bad_kinds_are_refused_in_one_line():
    cases = [
        ("warp", "unknown controller 'warp'"),
        ("tests.vehicles:Nope", "has no 'Nope'"),
        ("no_such_module_xyz:Class", "cannot import 'no_such_module_xyz'"),
        ("numpy:ndarray", "is not a controller: it has no init"),
    ]
    for name, fragment in cases:
        with pytest.raises(BvphysError, match=re.escape(fragment)):
            build_controller(name)
    with pytest.raises(BvphysError, match="unexpected keyword argument 'speed'"):
        build_controller("tests.vehicles:Smoothed", params={"speed": 1.0})


def test_an_entry_point_names_a_class(tmp_path, monkeypatch):
    """A distribution that declares ``[project.entry-points."bvphys.controllers"]``
    plugs its class in by name, with no edit to bvphys (here a dist-info directory on
    the path, as pip installs one)."""
    info = tmp_path / "myvehicles-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: myvehicles\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[bvphys.controllers]\nsmoothed = tests.vehicles:Smoothed\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "smoothed" in registry.kinds()
    assert build_controller("smoothed") == Smoothed()
    assert "myvehicles" not in sys.modules


def test_capabilities_are_looked_up_and_refused_by_name():
    assert has(RBFController.fit_line(), "connection")
    assert not has(Smoothed(), "connection") and has(Smoothed(), "parameters")
    with pytest.raises(BvphysError, match=r"needs an analytic connection .* Smoothed controller"):
        require(Smoothed(), "connection", "the sde backend")
    with pytest.raises(BvphysError, match="capability 'connection'"):
        simulate(World(), Smoothed(), np.zeros((1, 3)), 1.0, 0.05, 0, backend="sde")


def test_a_wrong_act_is_refused_with_its_shape():
    class Bad:
        def init(self, readings, h):  # type: ignore[no-untyped-def]
            return None

        def act(self, state, readings, h):  # type: ignore[no-untyped-def]
            return np.zeros(3), None

    with pytest.raises(BvphysError, match=r"act returned wheels of shape \(3,\)"):
        simulate(World(), Bad(), np.zeros((2, 3)), 1.0, 0.05, 0)


def test_no_isinstance_on_controller_classes_outside_the_registry_and_kernels():
    """Issue 33: capabilities are looked up, never asked by ``isinstance`` or a ``kind``
    test, outside the registry and the kernels' dispatch. The planted twin: the check
    finds such a test in a line written for it."""
    names = "LinearController|RBFController|RBFBatch|SteerController|SteerBatch|BayesSeeker"
    pattern = re.compile(rf"isinstance\([^)]*\b({names})\b|\b(ctrl|controller)\.kind\b")
    allowed = {"bvphys/model/registry.py"}
    found = []
    for path in sorted((ROOT / "bvphys").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel in allowed or rel.startswith("bvphys/kernels/"):
            continue
        for i, line in enumerate(path.read_text().splitlines(), 1):
            if pattern.search(line):
                found.append(f"{rel}:{i}: {line.strip()}")
    assert not found, "\n".join(found)
    assert pattern.search("if isinstance(ctrl, BayesSeeker):")
    assert pattern.search("if controller.kind == 'bayes':")

"""The package's architecture: the layer contract holds, it catches a broken layer, and no
two bvphys modules import each other in a circle (function-level imports included)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parent.parent
LINT = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")


def _cycles(graph: grimp.ImportGraph) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    nodes = sorted(graph.modules)
    succ = {m: sorted(graph.find_modules_directly_imported_by(m)) for m in nodes}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in nodes:
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on_stack.add(v)
            for j in range(i, len(succ[v])):
                w = succ[v][j]
                if w not in index:
                    work.append((v, j + 1))
                    work.append((w, 0))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[v])
    return out


def test_no_import_cycles() -> None:
    graph = grimp.build_graph("bvphys", cache_dir=None)
    assert _cycles(graph) == []


def test_cycle_finder_catches_a_planted_cycle() -> None:
    """Planted error: sim.backends importing the simulate module that imports it."""
    graph = grimp.build_graph("bvphys", cache_dir=None)
    graph.add_import(importer="bvphys.sim.backends", imported="bvphys.sim.rollout")
    cycles = _cycles(graph)
    assert any({"bvphys.sim.backends", "bvphys.sim.rollout"} <= set(c) for c in cycles)


def _lint(tree: Path) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    return subprocess.run(
        [LINT, "--config", str(ROOT / "pyproject.toml"), "--no-cache"],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.fixture()
def package_copy(tmp_path: Path) -> Path:
    import bvphys

    shutil.copytree(Path(bvphys.__file__).parent, tmp_path / "bvphys")
    return tmp_path


def test_layer_contract_holds(package_copy: Path) -> None:
    res = _lint(package_copy)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "1 kept, 0 broken" in res.stdout


@pytest.mark.parametrize(
    ("module", "line"),
    [
        ("model/stimulus.py", "import bvphys.sim.rollout"),  # model imports sim
        ("sim/rollout.py", "from bvphys.io import files"),  # sim imports io
        ("viz/render.py", "import bvphys.learn.trainer"),  # viz imports learn
        ("envs/braitenberg.py", "import bvphys.experiments"),  # envs imports experiments
    ],
)
def test_layer_contract_catches_a_broken_layer(package_copy: Path, module: str, line: str) -> None:
    path = package_copy / "bvphys" / module
    path.write_text(path.read_text() + f"\n{line}  # planted\n")
    res = _lint(package_copy)
    assert res.returncode != 0
    assert "BROKEN" in res.stdout or "broken" in res.stdout


def test_every_subpackage_is_installed():
    """pyproject lists the packages explicitly: a new subpackage left out of the list is
    missing from a non-editable install (as bvphys.cli.commands once was)."""
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    listed = set(
        tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = {
        ".".join(p.parent.relative_to(root).parts)
        for p in (root / "bvphys").rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    assert found <= listed, f"not installed: {sorted(found - listed)}"

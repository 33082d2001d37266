"""The constants pass of ``.ci/mutation`` (issue 35): mutate each named constant.

mutmut mutates code inside functions only, so a module-level constant (``SUCCESS_THRESHOLD
= 3.3``, ``PAPER_G0 = 4.0``) or a dataclass field's default (``delta: float = 0.1``) is
never mutated. This pass does it: for every numeric constant at the top level of a
module of the reference pass, or as a class-level default there, it changes the literal
in a copy of the committed tree (an integer ``n -> n + 1`` as mutmut changes a number;
a float ``x -> x + 1``, or ``x -> 2 x`` for a bound of 100 or more, where one unit is
below any test's resolution by design), runs a tier on it with ``-x`` (stopping at the
first failure) and restores it. The tier is the module's own tests by the repository's
convention (``tests/<package>/test_<module>*.py``), the specification's stated
defaults (``tests/model/test_spec_defaults.py``), the defaults the docstrings state
(``tests/docs/test_documented_defaults.py``) and the heading's one-step spread
against eq. (5): the reference pass's whole tier takes minutes per constant. A
constant is *caught* when the tier fails, with the first failing test named; the tier
must pass on the unchanged copy first (per module). Results go to
``.mutation-constants/constants.json`` for the report.

    python .ci/mutation_constants.py [MODULE ...]   (from the repository root; default:
                                                    every module of the reference pass)
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
import time
import tomllib
from pathlib import Path

from mutation_copy import copy_tree

COPY = Path(".mutation-constants")
#: every default the specification states, held to its number
SPEC = "tests/model/test_spec_defaults.py"
#: every default a dataclass's docstring (the manual) states, held to it
DOCUMENTED = "tests/docs/test_documented_defaults.py"
#: the tests of a module's constants' users where those live elsewhere (the physics
#: defaults of params are read by the physics backend, the swarm's size by the contact
#: tests, the rollout's block length by the rollout's tests)
USERS = {
    "bvphys/model/params.py": ["tests/sim/test_physics.py", "tests/sim/test_physics_space.py"],
    "bvphys/model/swarm.py": ["tests/sim/test_swarm_contact.py"],
    "bvphys/sim/rollout.py": ["tests/sim/test_state.py"],
}


def constants(path: Path) -> list[tuple[str, int, int, int, str]]:
    """``(name, line, start col, end col, literal)`` of each named numeric constant."""
    tree = ast.parse(path.read_text())
    found = []

    def take(name: str, value: ast.expr | None) -> None:
        if (
            isinstance(value, ast.Constant)
            and isinstance(value.value, int | float)
            and not isinstance(value.value, bool)
            and value.lineno == value.end_lineno
        ):
            found.append(
                (name, value.lineno, value.col_offset, value.end_col_offset or 0, repr(value.value))
            )

    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
            take(node.targets[0].id, node.value)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            take(node.target.id, node.value)
        elif isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                    take(f"{node.name}.{item.target.id}", item.value)
    return found


def changed(literal: str) -> str:
    value = ast.literal_eval(literal)
    if isinstance(value, int):
        return repr(value + 1)
    return repr(value * 2.0 if abs(value) >= 100 else value + 1.0)


def tier(module: str) -> list[str]:
    """The tests of ``module`` by the repository's convention (``tests/<package>/
    test_<module>*.py``), the specification's defaults (`SPEC`), the documented
    defaults (`DOCUMENTED`) and the heading's
    one-step spread against eq. (5) (it sees the vehicle's and the field's constants in
    a second)."""
    package, stem = Path(module).parent.name, Path(module).stem
    own = sorted(str(p) for p in Path("tests", package).glob(f"test_{stem}*.py"))
    return [
        *own,
        *USERS.get(module, []),
        SPEC,
        DOCUMENTED,
        "tests/regression/test_heading_spread.py",
    ]


def run_tier(args: list[str], timeout: float) -> tuple[bool, str]:
    """``(passed, first failing test)``; a run past ``timeout`` counts as caught."""
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *args]
    try:
        done = subprocess.run(cmd, cwd=COPY, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return False, f"timeout ({timeout:.0f} s)"
    if done.returncode == 0:
        return True, ""
    failed = [ln for ln in done.stdout.splitlines() if ln.startswith(("FAILED", "ERROR"))]
    return False, failed[0].split(" - ")[0] if failed else f"exit {done.returncode}"


def main() -> int:
    pyproject = tomllib.loads(Path("pyproject.toml").read_text())
    modules = sys.argv[1:] or list(pyproject["tool"]["mutmut"]["only_mutate"])
    if not COPY.is_dir():
        copy_tree(COPY)
    results = []
    cleans = 0.0
    for module in modules:
        found = constants(Path(module))
        if not found:
            continue
        args = tier(module)
        start = time.monotonic()
        ok, why = run_tier(args, timeout=3600)
        clean = time.monotonic() - start
        cleans += clean
        if not ok:
            print(
                f"mutation constants: error: {module}'s tier fails unchanged: {why}",
                file=sys.stderr,
            )
            return 2
        path = COPY / module
        original = path.read_text()
        lines = original.splitlines(keepends=True)
        for name, line, c0, c1, literal in found:
            new = changed(literal)
            row = lines[line - 1]
            assert row[c0:c1] == literal or ast.literal_eval(row[c0:c1]) == ast.literal_eval(
                literal
            ), (module, name, row)
            mutated = lines[: line - 1] + [row[:c0] + new + row[c1:]] + lines[line:]
            path.write_text("".join(mutated))
            t0 = time.monotonic()
            try:
                survived, caught_by = run_tier(args, timeout=3 * clean + 60)
            finally:
                path.write_text(original)
            results.append(
                {
                    "module": module,
                    "name": name,
                    "change": f"{row[c0:c1]} -> {new}",
                    "caught": not survived,
                    "by": caught_by,
                    "seconds": round(time.monotonic() - t0, 1),
                }
            )
            print(f"{module} {name} {literal} -> {new}: {'caught' if not survived else 'SURVIVED'}")
    out = COPY / "constants.json"
    if out.is_file() and sys.argv[1:]:
        # a rerun of some modules replaces their rows and keeps the others'
        old = json.loads(out.read_text())
        kept = [r for r in old["constants"] if r["module"] not in modules]
        results = kept + results
        cleans += old["clean_seconds"]
    out.write_text(json.dumps({"clean_seconds": round(cleans, 1), "constants": results}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

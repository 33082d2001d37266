"""Re-check a finished pass's survivors against tests written after it ran.

mutmut chooses each mutant's tests from the run's first traced test run, so a test
written to answer a survivor is not run against it until a fresh run. This runs the
given test files against every survivor (and every mutant with no tests) of the pass in
the working directory, the way mutmut runs a mutant (``MUTANT_UNDER_TEST`` set, the
tests inside ``mutants/``), and records a failing run as killed (mutmut's exit code 1)
in the pass's ``.meta`` files; the report then counts it as any other kill. The test
files are copied into ``mutants/tests`` first. Two mutants run at a time.

    python .ci/mutation_recheck.py [--only NAME_PREFIX] TEST_FILE ...
    python .ci/mutation_recheck.py --mapped [--only NAME_PREFIX]

``--only`` restricts the recheck to the mutants whose names start with the prefix (a
module, ``bvphys.experiments.claims``): each recheck starts a pytest process, about two
seconds, so the tests written for one module are run against that module's survivors.

``--mapped`` runs each survivor's own tests (those mutmut's traced run mapped to its
function, ``mutants/mutmut-stats.json``), fastest first, each survivor in a fresh
process. It is the pass's verification (issue 35): on 2026-12-25 mutmut's fork server
reported 'survived' for mutants of the functions the kernels' warm-up in
``tests/conftest.py`` runs before the fork that fail their own tests when run alone (16
of runner.py's survivors, 9 of twins.py's, 44 of backends.py's; in rollout.py simulate's
engine default made "XXautoXX"), so ``.ci/mutation`` verifies every survivor this way.
A mutant that runs past four times its tests' traced time (plus two minutes) counts as
a timeout, as mutmut counts it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

SURVIVED = {0, 33}  # survived, no tests
ROOT = Path("mutants")


def survivors(only: str) -> list[tuple[Path, str]]:
    """``(meta file, mutant name)`` of every survivor whose name starts with ``only``."""
    found = []
    for meta in sorted(ROOT.rglob("*.py.meta")):
        for name, code in json.loads(meta.read_text())["exit_code_by_key"].items():
            if code in SURVIVED and name.startswith(only):
                found.append((meta, name))
    return found


def record(meta: Path, name: str, code: int) -> None:
    """Write mutant ``name``'s new exit code into its pass's ``meta`` file."""
    data = json.loads(meta.read_text())
    data["exit_code_by_key"][name] = code
    meta.write_text(json.dumps(data, indent=4))


def pytest_run(name: str, tests: list[str], timeout: float, warm: bool = True) -> int:
    """pytest's exit code for ``tests`` with mutant ``name`` active, in ``mutants/``
    (24 past ``timeout`` seconds, as mutmut records a timeout); ``warm=False`` drops the
    conftest's kernel warm-up, which would run the mutant before the tests do (a crash
    there is a usage error, not a failure; the kernels load from the cache)."""
    env = {**os.environ, "MUTANT_UNDER_TEST": name}
    if not warm:
        env.pop("BVPHYS_TEST_WARM_KERNELS", None)
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
    try:
        done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return 24
    return done.returncode


def mapped(only: str) -> int:
    """Verify every survivor on its own mapped tests, one fresh process each (module
    docstring); each verdict is written as it comes (a stopped run keeps what it found)."""
    stats = json.loads((ROOT / "mutmut-stats.json").read_text())
    tests_of, took = stats["tests_by_mangled_function_name"], stats["duration_by_test"]
    todo = []
    for meta, name in survivors(only):
        tests = sorted(tests_of.get(name.rsplit("__mutmut_", 1)[0], []), key=took.get)
        if tests:
            todo.append((meta, name, tests, sum(took.get(t, 0.0) for t in tests)))

    def run(item: tuple[Path, str, list[str], float]) -> tuple[Path, str, int]:
        meta, name, tests, estimate = item
        return meta, name, pytest_run(name, tests, 4 * estimate + 120, warm=False)

    n = 0
    with ThreadPoolExecutor(2) as pool:
        for meta, name, code in pool.map(run, todo):
            if code in (1, 3, 24):  # failed, an internal error (a crashed hook), a timeout
                record(meta, name, code)
                n += 1
    print(f"mutation recheck: {n} of {len(todo)} survivors fail their own tests run alone")
    return 0


def main() -> int:
    args = sys.argv[1:]
    verify = args[:1] == ["--mapped"]
    args = args[1:] if verify else args
    only = ""
    if args[:1] == ["--only"]:
        only, args = args[1], args[2:]
    if verify:
        return mapped(only)
    tests = args
    if not tests:
        print(
            "usage: mutation_recheck.py [--only NAME_PREFIX] TEST_FILE ... | --mapped",
            file=sys.stderr,
        )
        return 2
    for t in tests:
        dst = ROOT / t
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(t, dst)
    todo = survivors(only)

    def run(item: tuple[Path, str]) -> tuple[Path, str, bool]:
        meta, name = item
        return meta, name, pytest_run(name, tests, 600) == 1

    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(run, todo))
    killed = [(meta, name) for meta, name, dead in results if dead]
    for meta, name in killed:
        record(meta, name, 1)
    n, files = len(killed), len(tests)
    print(f"mutation recheck: {n} of {len(todo)} survivors killed by {files} test files")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

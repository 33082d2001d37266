"""A fuzzer over the command line and scenario files (issue 34, Hypothesis): whatever the
argv or the TOML, bvphys exits 0, 1 or 2; on 2 it prints one line and creates nothing;
it never prints a traceback; and it never writes outside --out (a snapshot of the file
system around the run: its working directory and a sibling directory it must not
touch). The default run draws ``FUZZ_EXAMPLES`` of each (time-bounded: every drawn run
is tiny); ``pytest -m slow`` draws 10 times more.

Hostile values come from small pools: paths that escape (``..``, absolute, a FIFO, a
device), names that are no names, numbers at and beyond the bounds (negative, zero,
NaN, huge), non-UTF-8 and nested files.
"""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bvphys.cli import main

FUZZ_EXAMPLES = 40
NUMBERS = ["0", "-1", "1", "5", "0.05", "nan", "inf", "-0.1", "1e12", "3", "abc", ""]
PATHS = [
    "out",
    "out/sub",
    "../escape",
    "/tmp/../tmp/bvphys_fuzz_abs",
    "/dev/null",
    "/dev/full",
    "fifo",
    "plain.txt",
    "",
    ".",
    "s.toml",
    "binary.json",
]
#: Small runs, given first so that a drawn option after them wins (argparse's last).
SMALL_EVAL = ["--vehicles", "3", "--duration", "0.5", "--sigma", "0.1"]
SMALL_TRAIN = ["--preset", "quick", "--iterations", "1", "--episodes", "4", "--quiet"]
SMALL_RENDER = ["--duration", "0.2", "--vehicles", "2", "--quiet"]
NAMES = ["t", "../up", "", "..", "a/b", "ok-name.1", "/abs", "x" * 300, "é"]


def _world(tmp: Path) -> tuple[Path, Path]:
    """A working directory with inputs, and a sibling that nothing may touch."""
    work, sibling = tmp / "work", tmp / "sibling"
    work.mkdir()
    sibling.mkdir()
    (sibling / "keep.txt").write_text("keep")
    (work / "plain.txt").write_text("user file")
    (work / "binary.json").write_bytes(b"\xff\xfe\x00\x01")
    (work / "s.toml").write_text(
        "name = 'fz'\n[experiment]\nkind = 'table1'\nsigmas = [0.0]\ntrajectories = 5\n"
        "durations = [0.5]\n"
    )
    os.mkfifo(work / "fifo")
    return work, sibling


def _snapshot(*roots: Path) -> dict[str, tuple[int, int]]:
    out = {}
    for root in roots:
        for p in [root, *root.rglob("*")]:
            with contextlib.suppress(OSError):
                st_ = p.lstat()
                out[str(p)] = (st_.st_mode, st_.st_size if p.is_file() else 0)
    return out


def _run(argv: list[str], work: Path) -> tuple[int, str]:
    err = io.StringIO()
    old = Path.cwd()
    os.chdir(work)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(argv)
    finally:
        os.chdir(old)
    return code, err.getvalue()


def _check(argv: list[str], tmp: Path) -> None:
    work, sibling = _world(tmp)
    abs_target = Path("/tmp/bvphys_fuzz_abs")
    existed = abs_target.exists()
    before = _snapshot(work, sibling, tmp)
    code, err = _run(argv, work)
    after = _snapshot(work, sibling, tmp)
    assert code in (0, 1, 2), (argv, code, err)
    assert "Traceback" not in err, (argv, err)
    if code != 0:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("bvphys: error: "), (argv, err)
    if code == 2:
        assert after == before, (argv, set(after) ^ set(before))
    # nothing changed outside what the user named: the working directory (the default
    # results/NAME is in it) and the --out / --json targets
    named = [work] + [
        (work / argv[i + 1]).resolve()
        for i, a in enumerate(argv[:-1])
        if a in ("--out", "--out") and argv[i + 1]
    ]
    changed = {k for k in set(before) | set(after) if before.get(k) != after.get(k)}
    for k in changed:
        p = Path(k).resolve()
        assert any(p == r or r in p.parents for r in named), (argv, k)
    assert (sibling / "keep.txt").read_text() == "keep"
    if not existed and abs_target.exists():  # an absolute --out is the user's to name
        import shutil

        shutil.rmtree(abs_target, ignore_errors=True)


def _argv() -> st.SearchStrategy[list[str]]:
    num = st.sampled_from(NUMBERS)
    path = st.sampled_from(PATHS)
    evaluate = st.tuples(
        st.just("evaluate"),
        st.lists(st.sampled_from(["--sigma", "0.1"]) | num, min_size=0, max_size=3),
        st.sampled_from(["--vehicles", "--duration", "--dt", "--threshold"]),
        num,
        st.sampled_from(["--out", "--weights", "--scenario", "--controller"]),
        path | st.sampled_from(["naive", "bayes", "x:Y", "tests.vehicles:Smoothed"]),
    ).map(lambda t: [t[0], *SMALL_EVAL, *t[1], t[2], t[3], t[4], t[5]])
    scenario = st.sampled_from(["s.toml"] * len(PATHS) + PATHS)  # mostly a good one
    run = st.tuples(scenario, st.sampled_from(["--out", "--seed"]), path | num).map(
        lambda t: ["run", t[0], t[1], t[2], "--quiet"]
    )
    train = st.tuples(path, st.sampled_from(["--iterations", "--episodes"]), num, path).map(
        lambda t: ["train", "train/sigma_0.08", *SMALL_TRAIN, t[1], t[2], "--out", t[3]]
    )
    render = st.tuples(path, st.sampled_from(["--size", "--vehicles", "--fps"]), num).map(
        lambda t: ["render", "paper/fig5", *SMALL_RENDER, "--out", f"{t[0]}.gif", t[1], t[2]]
    )
    return st.one_of(evaluate, run, train, render)


@st.composite
def _scenario(draw: st.DrawFn) -> str:
    """A scenario's TOML from small pools of keys and hostile values."""
    name = draw(st.sampled_from(NAMES))
    kind = draw(st.sampled_from(["table1", "table2", "evaluate", "fig5", "nope"]))
    lines = [f"name = {name!r}".replace("'", '"')]
    table = draw(st.sampled_from(["experiment", "sim", "noise", "vehicle", "physics", "bogus"]))
    key = draw(
        st.sampled_from(
            [
                "sigmas",
                "trajectories",
                "h",
                "duration",
                "sigma",
                "radius",
                "substeps",
                "v_max",
                "unknown",
            ]
        )
    )
    value = draw(st.sampled_from(["[0.0]", "-1", "0", "1e12", "nan", "'text'", "[]", "5"]))
    lines += [f"[{table}]", f"{key} = {value}"]
    if table != "experiment":
        lines += ["[experiment]"]
    lines += [
        f"kind = '{kind}'",
        "trajectories = 5",
        "trials = 5",
        "trials_large = 5",
        "durations = [0.5]",
    ]
    if key != "sigmas" or table != "experiment":
        lines += ["sigmas = [0.0]"]
    return "\n".join(lines) + "\n"


FUZZ = settings(
    max_examples=FUZZ_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    derandomize=True,
)


@FUZZ
@given(argv=_argv())
def test_the_command_line_keeps_its_invariants(tmp_path_factory, argv):
    _check(argv, tmp_path_factory.mktemp("fz"))


@FUZZ
@given(text=_scenario(), out=st.sampled_from(["out", "../escape", ".", "plain.txt"]))
def test_scenario_files_keep_the_invariants(tmp_path_factory, text, out):
    tmp = tmp_path_factory.mktemp("sc")
    (tmp / "mine.toml").write_text(text)
    _check(["run", str(tmp / "mine.toml"), "--out", out, "--quiet"], tmp)


@pytest.mark.slow
@settings(FUZZ, max_examples=10 * FUZZ_EXAMPLES)
@given(argv=_argv())
def test_the_command_line_keeps_its_invariants_long(tmp_path_factory, argv):
    _check(argv, tmp_path_factory.mktemp("fz"))

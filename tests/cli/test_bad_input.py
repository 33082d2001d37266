"""Bad input, command by command: one line ``bvphys: error: ...``, exit code 2, no
traceback, and the output path does not exist afterwards.

Each case runs the real ``bvphys`` in a subprocess (two at a time). The matrix has at
least one case per option of every command that takes input.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

BVPHYS = shutil.which("bvphys") or str(Path(sys.executable).parent / "bvphys")

GOOD_SCENARIO = '[experiment]\nkind = "table2"\nsigmas = [0.05]\ntrials = 5\ntrials_large = 5\n'
TRAIN_SCENARIO = "[training]\niterations = 2\nepisodes = 4\n[training.spsa]\nperturbations = 1\n"


def _files(tmp: Path) -> dict[str, Path]:
    """Input files the cases name: good ones, and one of each kind of bad one."""
    f = {
        "good": tmp / "good.toml",
        "train": tmp / "train.toml",
        "unknown_key": tmp / "unknown_key.toml",
        "paper_len": tmp / "paper_len.toml",
        "bad_ctrl_file": tmp / "bad_ctrl_file.toml",
        "not_toml": tmp / "not_toml.toml",
        "ctrl_corrupt": tmp / "ctrl_corrupt.json",
        "ctrl_line": tmp / "ctrl_line.json",
        "no_ckpt": tmp / "no_ckpt",
        "bad_ckpt": tmp / "bad_ckpt",
        "a_dir": tmp / "a_dir",
        "tau_neg": tmp / "tau_neg.json",
        "tau_zero": tmp / "tau_zero.json",
        "tau_nan": tmp / "tau_nan.json",
        "tau_cnn": tmp / "tau_cnn.json",
        "tau_scenario": tmp / "tau_scenario.toml",
        # issue 26: input no one means, each of a class the scenario checks refuse
        "huge_h": tmp / "huge_h.toml",
        "inf_a": tmp / "inf_a.toml",
        "old_format": tmp / "old_format.toml",
        "inf_paper": tmp / "inf_paper.toml",
        "no_durations": tmp / "no_durations.toml",
        "huge_alpha": tmp / "huge_alpha.toml",
        "far_start": tmp / "far_start.toml",
    }
    f["good"].write_text(GOOD_SCENARIO)
    f["train"].write_text(TRAIN_SCENARIO)
    f["unknown_key"].write_text(GOOD_SCENARIO + "[vehicle]\nwheelbass = 0.045\n")
    f["paper_len"].write_text(GOOD_SCENARIO + "[paper]\nnaive = [1.0, 2.0]\n")
    f["bad_ctrl_file"].write_text(
        GOOD_SCENARIO.replace("sigmas = [0.05]", 'sigmas = [0.05]\ncontrollers = ["r"]')
        + '[controllers.r]\ntype = "rbf"\nfile = "missing.json"\n'
    )
    f["not_toml"].write_text("[experiment\n")
    f["ctrl_corrupt"].write_text('{"type": "rbf", "centres": [0, 1], "wid')
    f["ctrl_line"].write_text(json.dumps({"type": "line", "a": 0.5}))
    f["no_ckpt"].mkdir()
    f["bad_ckpt"].mkdir()
    (f["bad_ckpt"] / "checkpoint.json").write_text('{"format": 1, "fingerprint": "x", "k"')
    f["a_dir"].mkdir()
    line = {"type": "line", "a": 0.3}
    f["tau_neg"].write_text(json.dumps({**line, "filter": {"tau": -0.5}}))
    f["tau_zero"].write_text(json.dumps({**line, "filter": {"tau": 0}}))
    f["tau_nan"].write_text('{"type": "line", "a": 0.3, "filter": {"tau": NaN}}')
    f["tau_cnn"].write_text(json.dumps({"type": "cnn", "filter": {"tau": 0.8}}))
    f["tau_scenario"].write_text(
        GOOD_SCENARIO.replace("sigmas = [0.05]", 'sigmas = [0.05]\ncontrollers = ["f"]')
        + '[controllers.f]\ntype = "line"\na = 0.3\nfilter_tau = -0.8\n'
    )
    f["huge_h"].write_text(GOOD_SCENARIO + "[sim]\nh = 1e300\n")
    f["inf_a"].write_text(GOOD_SCENARIO + "[stimulus]\nA = [[inf, 0.0], [0.0, 1.0]]\n")
    f["old_format"].write_text("format_version = -1\n" + GOOD_SCENARIO)
    f["inf_paper"].write_text(GOOD_SCENARIO + "[paper]\nnaive = [inf]\n")
    f["no_durations"].write_text(GOOD_SCENARIO + "durations = []\n")
    f["huge_alpha"].write_text(TRAIN_SCENARIO + "alpha = 1e300\n")
    f["far_start"].write_text(GOOD_SCENARIO + "start = [1e300, 0.0, 0.0]\n")
    return f


# (command line with {name} placeholders, a fragment of the expected message)
CASES: list[tuple[str, str]] = [
    # run
    ("run {tmp}/nope.toml --out {out}", "scenario file not found"),
    ("run {unknown_key} --out {out}", "unknown key vehicle.wheelbass"),
    ("run {not_toml} --out {out}", "not valid TOML"),
    ("run {paper_len} --out {out}", "paper.naive has 2 values for 1 sigmas"),
    ("run {bad_ctrl_file} --out {out}", "not found"),
    ("run {good} --out /proc/bvphys-out", "not writable"),
    ("run {good} --out {out} --seed -1", "--seed must be >= 0"),
    # evaluate
    ("evaluate --sigma -0.1 --out {out}", "--sigma must be >= 0"),
    ("evaluate --sigma 0.1 --vehicles 0 --out {out}", "--vehicles must be >= 1"),
    ("evaluate --sigma 0.1 --duration 0 --out {out}", "--duration must be > 0"),
    ("evaluate --sigma 0.1 --dt 0 --out {out}", "--dt must be > 0"),
    ("evaluate --sigma 0.1 --threads 0 --out {out}", "--threads must be >= 1"),
    ("evaluate --sigma 0.1 --controller rbf --out {out}", "needs a weights file (--weights"),
    ("evaluate --sigma 0.1 --controller rbf --weights {tmp}/no.json --out {out}", "not found"),
    # sensor filters (issue 17): a bad tau, a filter on an unknown controller type
    (
        "evaluate --sigma 0.1 --controller line --weights {tau_neg} --out {out}",
        "filter tau must be > 0",
    ),
    (
        "evaluate --sigma 0.1 --controller line --weights {tau_zero} --out {out}",
        "filter tau must be > 0",
    ),
    ("evaluate --sigma 0.1 --controller line --weights {tau_nan} --out {out}", "finite number"),
    (
        "evaluate --sigma 0.1 --controller rbf --weights {tau_cnn} --out {out}",
        "unknown controller 'cnn'",
    ),
    ("run {tau_scenario} --out {out}", "filter tau must be > 0"),
    (
        "evaluate --sigma 0.1 --controller rbf --weights {ctrl_corrupt} --out {out}",
        "not valid JSON",
    ),
    ("evaluate --sigma 0.1 --controller rbf --weights {ctrl_line} --out {out}", "not a rbf one"),
    ("evaluate --sigma 0.1 --controller magic --out {out}", "unknown controller 'magic'"),
    ("evaluate --sigma 0.1 --start 1 2 --out {out}", "--start: expected 3 arguments"),
    ("evaluate --sigma 0.1 --backend magic --out {out}", "invalid choice"),
    # issue 22: on e0987ed this drove through the wall (success 0.905, contact 0), exit 0
    (
        "evaluate --scenario obstacles/wall --backend kinematic --controller naive "
        "--sigma 0.05 --out {out}",
        "use --backend physics",
    ),
    (
        "evaluate --scenario obstacles/wall --backend sde --sigma 0.05 --out {out}",
        "use --backend physics",
    ),
    ("evaluate --sigma 0.1 --threshold -1 --out {out}", "--threshold must be >= 0"),
    ("evaluate --sigma 0.1 --out {a_dir}", "is a directory"),
    ("evaluate --sigma 0.1 --scenario {unknown_key} --out {out}", "unknown key"),
    ("evaluate --sigma 0.1 --seed -3 --out {out}", "--seed must be >= 0"),
    ("evaluate --out {out}", "the following arguments are required: --sigma"),
    # issue 38: every conflict or ignored option refused; one name per option
    ("evaluate --sigma 0.1 --controller naive --weights {ctrl_line} --out {out}", "no weights"),
    ("evaluate --sigma 0.1 --controller line --out {out}", "needs a weights file"),
    ("evaluate --sigma 0.1 --json {out}", "unrecognized arguments: --json"),
    ("evaluate --sigma 0.1 --h 0.1 --out {out}", "unrecognized arguments: --h"),
    ("evaluate --sigma 0.1 --trajectories 5 --out {out}", "unrecognized arguments"),
    ("evaluate --sigma 0.1 --vehicle 5 --out {out}", "unrecognized arguments"),
    ("train paper/table1 --out {out}", "not a training scenario"),
    # train
    ("train {train} --iterations 0 --out {out}", "--iterations must be >= 1"),
    ("train {train} --episodes 0 --out {out}", "--episodes must be >= 1"),
    ("train {train} --preset fastest --out {out}", "unknown preset 'fastest'"),
    ("train {train} --backend magic --out {out}", "invalid choice"),
    ("train {train} --out {no_ckpt} --resume", "no checkpoint to resume"),
    ("train {train} --out {bad_ckpt} --resume", "not valid JSON"),
    ("train --resume", "--out DIR --resume"),
    ("train {train} --resume {bad_ckpt}", "unrecognized arguments"),
    ("train {train} --seed -1 --out {out}", "--seed must be >= 0"),
    ("train {tmp}/nope.toml --out {out}", "scenario file not found"),
    ("train {train} --out /proc/bvphys-out", "not writable"),
    # sweep
    ("sweep {train} --runs 0 --out {out}", "--runs must be >= 1"),
    ("sweep {train} --workers 0 --out {out}", "--workers must be >= 1"),
    ("sweep {train} --sigma -0.1 --out {out}", "--sigma must be >= 0"),
    ("sweep {train} --preset fastest --out {out}", "unknown preset"),
    ("sweep {train} --iterations 0 --out {out}", "--iterations must be >= 1"),
    ("sweep {train} --episodes 0 --out {out}", "--episodes must be >= 1"),
    ("sweep {train} --scheduler tcp://127.0.0.1:9 --out {out}", "cannot reach the Dask"),
    ("sweep {train} --seed -1 --out {out}", "--seed must be >= 0"),
    ("sweep {unknown_key} --out {out}", "unknown key"),
    # reproduce
    ("reproduce --quick --workers 0 --out {out}", "--workers must be >= 1"),
    ("reproduce --quick --scheduler tcp://127.0.0.1:9 --out {out}", "cannot reach the Dask"),
    ("reproduce --quick --out /proc/bvphys-out", "not writable"),
    ("reproduce --quick --seed -1 --out {out}", "--seed must be >= 0"),
    # render
    ("render {good} --out {out}.gif --vehicles 0", "--vehicles must be >= 1"),
    ("render {good} --out {out}.gif --fps 0", "--fps must be a positive number"),
    ("render {good} --out {out}.gif --size 8x8", "between 16x16 and 8192x8192"),
    ("render {good} --out {out}.gif --size big", "WIDTHxHEIGHT"),
    ("render {good} --out {out}.avi", "avi"),
    ("render {unknown_key} --out {out}.gif", "unknown key"),
    ("render {good} --out {out}.gif --seed -1", "--seed must be >= 0"),
    ("render {good} --out {out}.gif --compare naive,magic", "unknown controller 'magic'"),
    ("render {good} --out {out}.gif --compare naive,rbf", "needs --weights"),
    ("render {good} --out {out}.gif --every 0", "--every must be >= 1"),
    ("render {good} --out {out}.gif --sigma -1", "--sigma must be >= 0"),
    ("render {good} --out {out}.gif --start 1", "--start: expected 3 arguments"),
    ("render {good} --out {out}.gif --controller rbf --weights {ctrl_line}", "not a rbf one"),
    ("view {good} --compare naive", "takes 2 to 4 controllers"),
    ("view {good} --compare naive,bayes,naive,bayes,naive", "takes 2 to 4 controllers"),
    ("view {good} --compare naive,rbf=", "must be KIND or KIND=FILE"),
    ("render {good} --out {out}.gif --controller naive --compare naive,naive", "not both"),
    ("view {good} --duration -2", "--duration must be a positive number"),
    # view
    ("view {good} --vehicles 0", "--vehicles must be >= 1"),
    ("view {good} --frames 0", "--frames must be >= 1"),
    ("view {good} --size 1x1", "between 16x16 and 8192x8192"),
    # bench
    ("bench --batch 0", "--batch must be >= 1"),
    ("bench --threads 0", "--threads must be >= 1"),
    # baseline
    ("baseline --sigma -1 --out {out}", "--sigma must be >= 0"),
    ("baseline --a 0 --out {out}", "--a must be a positive number"),
    ("baseline --duration 0 --out {out}", "--duration must be a positive number"),
    ("baseline --vehicles 0 --out {out}", "--vehicles must be >= 1"),
    ("baseline --table2-vehicles 0 --out {out}", "--table2-vehicles must be >= 1"),
    ("baseline --out {a_dir}", "is a directory"),
    ("baseline --seed -1 --out {out}", "--seed must be >= 0"),
    # issue 26: absurd magnitudes and empty lists, refused before anything is written
    ("evaluate --sigma 0.1 --start 1e300 0 0 --out {out}", "--start must be within 1000"),
    ("evaluate --sigma inf --out {out}", "a finite number"),
    ("evaluate --sigma 1e300 --out {out}", "--sigma must be at most 1000"),
    ("evaluate --sigma 0.1 --dt 1e300 --out {out}", "no longer than the run"),
    ("evaluate --sigma 0.1 --duration 1e300 --out {out}", "steps, more than"),
    ("evaluate --sigma 0.1 --vehicles 1000000000 --out {out}", "at most 1000000"),
    ("evaluate --sigma 0.1 --threads 100000 --out {out}", "--threads must be at most"),
    ("evaluate --sigma 0.1 --threshold inf --out {out}", "a finite number"),
    ("baseline --table2-vehicles 100000000 --out {out}", "--table2-vehicles must be at most"),
    ("render paper/fig5 --vehicles 10000000 --out {out}.gif", "--vehicles must be at most"),
    ("sweep {train} --workers 100000 --out {out}", "--workers must be at most"),
    ("run {huge_h} --out {out}", "longer than the run"),
    ("run {inf_a} --out {out}", "matrix A must be finite"),
    ("run {old_format} --out {out}", "format_version must be an integer >= 1"),
    ("run {inf_paper} --out {out}", "paper.naive must be finite"),
    ("run {no_durations} --out {out}", "durations needs at least one"),
    ("train {huge_alpha} --out {out}", "training.spsa.alpha must be at most"),
    ("run {far_start} --out {out}", "start must be three numbers of at most 1000"),
    # no command at all, an unknown one
    ("frobnicate", "invalid choice"),
]


def _run(line: str, tmp: Path, files: dict[str, Path], i: int) -> tuple[str, int, str, Path]:
    out = tmp / f"out{i}"
    argv = line.format(tmp=tmp, out=out, **files).split()
    res = subprocess.run(
        [BVPHYS, *argv, "--quiet"] if argv[0] != "frobnicate" else [BVPHYS, *argv],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp,
    )
    return line, res.returncode, res.stderr, out


def test_bad_input_matrix(tmp_path: Path) -> None:
    files = _files(tmp_path)
    with cf.ThreadPoolExecutor(2) as pool:
        runs = list(pool.map(lambda c: _run(c[1][0], tmp_path, files, c[0]), enumerate(CASES)))
    problems = []
    for (line, code, err, out), (_, fragment) in zip(runs, CASES):
        lines = err.strip().splitlines()
        if code != 2:
            problems.append(f"{line}: exit {code}, stderr {err[-300:]!r}")
        elif len(lines) != 1 or not lines[0].startswith("bvphys: error: "):
            problems.append(f"{line}: not one error line: {err!r}")
        elif fragment not in lines[0]:
            problems.append(f"{line}: {lines[0]!r} lacks {fragment!r}")
        for p in (out, out.with_suffix(".gif"), Path(f"{out}.gif"), Path(f"{out}.avi")):
            if p.exists():
                problems.append(f"{line}: left {p} behind")
    assert not problems, "\n".join(problems)
    # nothing else appeared either (results/ in the working directory, caches)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in files.values())


@pytest.mark.parametrize("cmd", ["run", "train", "sweep", "render", "view"])
def test_every_command_with_a_scenario_is_in_the_matrix(cmd: str) -> None:
    assert any(line.startswith(cmd + " ") for line, _ in CASES)

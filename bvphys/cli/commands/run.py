"""``bvphys run``: a scenario, beside the paper."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from bvphys.cli.args import DEFAULT_SCENARIO, compiled, seed_of

if TYPE_CHECKING:
    from bvphys.experiments.common import Result

NAME = "run"
HELP = "run a scenario and compare with the paper"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        help="scenario .toml file or built-in name (default: the built-in default)",
    )
    p.add_argument("--out", type=Path, help="output directory (default results/NAME)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out (a killed one, or again: its trainings are reused)",
    )
    p.add_argument(
        "--tables", action="store_true", help="print every table too (they are in the results)"
    )


def main(args: argparse.Namespace) -> int:
    from bvphys.experiments import check_inputs, run_experiment
    from bvphys.experiments.cost import check_scenario
    from bvphys.io.files import check_writable_dir
    from bvphys.io.rundir import digest, run_dir
    from bvphys.io.scenario import load_scenario

    seed = seed_of(args)
    scenario = load_scenario(args.scenario)
    check_inputs(scenario)
    check_scenario(scenario, allow_large=args.allow_large)
    out = check_writable_dir(args.out or Path("results") / scenario.name)
    owner = {
        "command": "run",
        "scenario": scenario.name,
        "seed": seed,
        "sha256": digest(scenario.raw),
    }
    compiled(args, sde=scenario.sim.backend == "sde")
    with run_dir(out, owner, args.resume) as rd:
        result = run_experiment(scenario, seed, out)
        rd.commit(result.files(seed))
    if args.tables:
        for table in result.tables:
            print(table.format())
            print()
    for line in summary(scenario.name, seed, bool(scenario.experiment.quick), result, out):
        print(line)
    return 0


#: Most claims the summary lists one by one (beyond it, only those not supported).
MAX_LISTED = 24


def summary(name: str, seed: int, quick: bool, result: Result, out: Path) -> list[str]:
    """What ``bvphys run`` prints (at most about 30 lines): a banner for a reduced run,
    the claims' verdicts one line each, where the report and the numbers are."""
    import shutil

    width = max(60, min(shutil.get_terminal_size((100, 24)).columns, 120))
    n = len(result.tables)
    lines = [f"bvphys run {name} (seed {seed}): {n} table{'' if n == 1 else 's'}"]
    if quick:
        lines.append(
            "REDUCED RUN: short training, fewer runs and vehicles; its verdicts show that "
            "everything works, not the paper's figures (bvphys reproduce for those)"
        )
    claims = result.claims
    if claims:
        counts: dict[str, int] = {}
        for c in claims:
            counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
        lines.append(f"{len(claims)} claims: " + ", ".join(f"{n} {v}" for v, n in counts.items()))
        listed = (
            claims
            if len(claims) <= MAX_LISTED
            else [c for c in claims if c["verdict"] != "supported"][:MAX_LISTED]
        )
        for c in listed:
            text = f"  [{c['verdict']}] {c['claim']}"
            lines.append(text if len(text) <= width else text[: width - 3] + "...")
    else:
        lines += [f"  {t.title}" for t in result.tables[:10]]
        if len(result.tables) > 10:
            lines.append(f"  ... and {len(result.tables) - 10} more")
    if "report.md" in result.extra:
        lines.append(f"report: {out / 'report.md'} (and report.html)")
    lines.append(f"numbers: {out / 'results.json'}, {out / 'results.csv'} (one row per value)")
    return lines

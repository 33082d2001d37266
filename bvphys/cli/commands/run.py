"""``bvphys run``: a scenario, beside the paper."""

from __future__ import annotations

import argparse
from pathlib import Path

from bvphys.cli.args import DEFAULT_SCENARIO, seed_of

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
    with run_dir(out, owner, args.resume) as rd:
        result = run_experiment(scenario, seed, out)
        rd.commit(result.files(seed))
    for table in result.tables:
        print(table.format())
        print()
    for claim in result.claims:
        print(f"[{claim['verdict']}] {claim['claim']} — {claim['evidence']}")
    print(f"results written to {out}/results.json and results.csv")
    return 0

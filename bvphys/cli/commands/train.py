"""``bvphys train``: one training run (SPSA + Adam, or CMA-ES), resumable."""

from __future__ import annotations

import argparse
from pathlib import Path

from bvphys.cli.args import seed_of, training_overrides
from bvphys.errors import BvphysError
from bvphys.io.training import OPTIMIZERS, PARAMETRISATIONS, PRESETS
from bvphys.sim.backends import backend_names

NAME = "train"
HELP = "train an RBF controller (SPSA + Adam, or CMA-ES)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="training scenario (e.g. train/sigma_0.08)")
    p.add_argument(
        "--preset",
        help=f"a named recipe: {' | '.join(PRESETS)} (default: the scenario's, else paper)",
    )
    p.add_argument("--iterations", type=int, help="iterations (default: the preset's)")
    p.add_argument("--episodes", type=int, help="episodes per iteration (default: the preset's)")
    p.add_argument("--backend", choices=backend_names(), help="default: the scenario's")
    p.add_argument("--optimizer", choices=OPTIMIZERS, help="spsa | cmaes (default: the scenario's)")
    p.add_argument(
        "--parametrisation",
        choices=PARAMETRISATIONS,
        help="rbf (the weights) | monotone (decreasing weights); default: the scenario's",
    )
    p.add_argument("--out", type=Path, help="run directory (default results/train/NAME)")
    p.add_argument("--resume", type=Path, metavar="DIR", help="continue the run in DIR")


def main(args: argparse.Namespace) -> int:
    from bvphys.analysis.equilibrium import equilibrium
    from bvphys.io.files import check_writable_dir
    from bvphys.io.scenario import load_scenario
    from bvphys.io.training import override
    from bvphys.learn.trainer import Trainer

    seed = seed_of(args)
    scenario = load_scenario(args.scenario)
    params = override(scenario.training_for(args.preset), **training_overrides(args))
    if args.resume is not None:
        if args.out is not None:
            raise BvphysError("give either --out DIR (a new run) or --resume DIR, not both")
        out = Path(args.resume)
        trainer = Trainer(scenario, params, seed, out)
        trainer.load()  # refuses a missing, corrupt or foreign checkpoint
    else:
        out = Path(args.out or Path("results") / "train" / scenario.name)
        if (out / "checkpoint.json").exists():
            raise BvphysError(
                f"{out} already holds a training run; continue it with --resume "
                f"{out} or choose another --out"
            )
        check_writable_dir(out)
        trainer = Trainer(scenario, params, seed, out)
    ctrl = trainer.run(resume=args.resume is not None, desc=f"training {scenario.name}")
    from bvphys.viz.plots import history_figure, save_figure

    title = f"{scenario.name} ({params.preset})"
    save_figure(history_figure(trainer.history, title=title), out / "history")
    eq = equilibrium(ctrl)
    eq_text = "no zero in range" if eq.s is None else f"S = {eq.s:.4f} ({eq.method})"
    print(f"trained {params.iterations} iterations ({params.preset} preset); equilibrium {eq_text}")
    print(f"controller: {out / 'controller.json'}; history: {out / 'history.csv'}")
    return 0

"""``bvphys train``: one training run (SPSA + Adam, or CMA-ES), resumable."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from bvphys.cli.args import compiled, seed_of, training_overrides
from bvphys.errors import BvphysError
from bvphys.io.ladder import RUNGS
from bvphys.io.training import OPTIMIZERS, PARAMETRISATIONS, PRESETS
from bvphys.sim.backends import backend_names

if TYPE_CHECKING:
    from bvphys.io.scenario import Scenario
    from bvphys.learn.trainer import Trainer
    from bvphys.model.protocol import Controller

NAME = "train"
HELP = "train an RBF controller (SPSA + Adam, or CMA-ES)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scenario",
        nargs="?",
        help="training scenario (e.g. train/sigma_0.08); with --out DIR --resume alone, the "
        "run's own",
    )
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
    p.add_argument(
        "--controller",
        metavar="KIND",
        help="train a controller of one's own that declares theta, bounds and with_theta "
        "(package.module:Class, an entry point's name; --weights for its start) instead of "
        "the RBF; best with --optimizer cmaes",
    )
    p.add_argument("--weights", type=Path, help="the controller's start (a controller file)")
    p.add_argument(
        "--rung",
        choices=RUNGS,
        help="train a ladder class instead (filtered | steer | steer2 | trend | recurrent): "
        "CMA-ES from the Table II start at the scenario's sigma, on its [ladder] recipe "
        "(--iterations, --episodes override generations and episodes)",
    )
    p.add_argument("--out", type=Path, help="run directory (default results/train/NAME)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out (its checkpoint knows its scenario, options and seed)",
    )


def _training_scenario(name: str) -> Scenario:
    """The scenario ``train`` was given, refused unless it says how to train
    (a ``[training]`` table): a table or figure scenario is not trained at sigma 0 by
    default without a word."""
    from bvphys.io.scenario import load_scenario

    scenario = load_scenario(name)
    if "training" not in scenario.raw:
        raise BvphysError(
            f"{name} is not a training scenario (it has no [training] table): give one such "
            "as train/sigma_0.08, or --rung for the ladder"
        )
    return scenario


def main(args: argparse.Namespace) -> int:
    from bvphys.analysis.equilibrium import equilibrium
    from bvphys.experiments.cost import training_cost
    from bvphys.io.budget import check
    from bvphys.io.files import check_writable_dir
    from bvphys.io.rundir import run_dir
    from bvphys.io.training import override
    from bvphys.learn.trainer import Trainer
    from bvphys.model.protocol import has

    if args.rung is not None:
        if args.controller is not None or args.weights is not None:
            raise BvphysError("--rung trains a ladder class: drop --controller / --weights")
        return _train_rung(args)
    if args.weights is not None and args.controller is None:
        raise BvphysError("--weights is the start of --controller KIND: give the kind too")
    if args.scenario is None:
        if not args.resume or args.out is None:
            raise BvphysError(
                "give a training scenario (e.g. train/sigma_0.08), or --out DIR --resume to "
                "continue the run in DIR"
            )
        out = Path(args.out)
        trainer = Trainer.from_checkpoint(out)  # its own scenario, settings and seed
        _same_as_the_run(args, trainer)
        trainer.load()
        scenario, params = trainer.scenario, trainer.params
    elif args.resume:
        seed = seed_of(args)
        scenario = _training_scenario(args.scenario)
        params = override(scenario.training_for(args.preset), **training_overrides(args))
        out = Path(args.out or Path("results") / "train" / scenario.name)
        trainer = Trainer(scenario, params, seed, out, _start(args, scenario))
        trainer.load()  # refuses a missing, corrupt or foreign checkpoint
    else:
        seed = seed_of(args)
        scenario = _training_scenario(args.scenario)
        params = override(scenario.training_for(args.preset), **training_overrides(args))
        start = _start(args, scenario)
        out = Path(args.out or Path("results") / "train" / scenario.name)
        if (out / "checkpoint.json").exists():
            raise BvphysError(
                f"{out} already holds a training run; continue it with --resume "
                "(the same command) or choose another --out"
            )
        check_writable_dir(out)
        trainer = Trainer(scenario, params, seed, out, start)
    from bvphys.viz.plots import history_figure, save_figure

    vs, mem = training_cost(params, None, scenario.sim.h)
    check(f"this training ({params.iterations:,} iterations)", vs, mem, args.allow_large)
    owner = {"command": "train", "scenario": scenario.name, "fingerprint": trainer.fp}
    resume = bool(args.resume)
    compiled(args)
    with run_dir(out, owner, resume, known=("checkpoint.json",)):
        ctrl = trainer.run(resume=resume, desc=f"training {scenario.name}")
        title = f"{scenario.name} ({params.preset})"
        save_figure(history_figure(trainer.history, title=title), out / "history")
    eq_text = ""
    if has(ctrl, "connection"):
        eq = equilibrium(ctrl)  # type: ignore[arg-type]
        eq_text = "no zero in range" if eq.s is None else f"S = {eq.s:.4f} ({eq.method})"
        eq_text = f"; equilibrium {eq_text}"
    how = f"{params.preset} preset, {params.optimizer}"
    print(f"trained {params.iterations} iterations ({how}){eq_text}")
    print(f"controller: {out / 'controller.json'}; history: {out / 'history.csv'}")
    return 0


def _start(args: argparse.Namespace, scenario: Scenario) -> Controller | None:
    """The start of a controller of one's own (``--controller``, ``--weights``), or None
    for the RBF."""
    if args.controller is None:
        return None
    from bvphys.cli.showing import chosen_controller

    return chosen_controller(args.controller, args.weights, None, scenario.world)


def _same_as_the_run(args: argparse.Namespace, trainer: Trainer) -> None:
    """Refuse an option given with ``--out DIR --resume`` alone that differs from the
    run's."""
    params, seed = trainer.params, trainer.seed
    given = training_overrides(args)
    if args.preset is not None:
        given["preset"] = args.preset
    clash = [
        f"--{k} {v} (the run has {getattr(params, k)})"
        for k, v in given.items()
        if getattr(params, k) != v
    ]
    if args.seed is not None and args.seed != seed:
        clash.append(f"--seed {args.seed} (the run has {seed})")
    if clash:
        raise BvphysError(
            f"--resume continues the run as it was started; these options differ: "
            f"{'; '.join(clash)}. Leave them out, or start a new run with --out"
        )


def _train_rung(args: argparse.Namespace) -> int:
    """``--rung``: one ladder training (`bvphys.learn.ladder.train`), written as
    ``OUT/controller.json`` and ``OUT/history.csv`` (a minute or so: not resumable)."""
    from dataclasses import replace

    from bvphys.io.files import check_writable_dir, csv_text, to_json_text
    from bvphys.io.rundir import digest, run_dir
    from bvphys.io.scenario import load_scenario
    from bvphys.learn.ladder import train

    given = [k for k in ("preset", "backend", "optimizer", "parametrisation") if getattr(args, k)]
    if args.resume or given:
        what = "--resume" if args.resume else f"--{given[0]}"
        raise BvphysError(f"--rung trains with the ladder's own recipe: drop {what}")
    if args.scenario is None:
        raise BvphysError("--rung needs a scenario (e.g. paper/ladder) for its world and recipe")
    scenario = load_scenario(args.scenario)
    lp = scenario.ladder
    if args.iterations is not None:
        lp = replace(lp, generations=args.iterations)
    if args.episodes is not None:
        lp = replace(lp, episodes=args.episodes)
    recipe = lp.recipe(8.0)
    sigma = scenario.world.noise.sigma
    out = Path(args.out or Path("results") / "train" / f"{scenario.name}_{args.rung}")
    check_writable_dir(out)
    seed = seed_of(args)
    owner = {"command": "train --rung", "scenario": scenario.name, "rung": args.rung, "seed": seed}
    owner["sha256"] = digest([scenario.raw, lp.generations, lp.episodes])
    compiled(args)
    with run_dir(out, owner) as rd:
        ctrl, history = train(args.rung, scenario.world, sigma, recipe, seed)
        rows = list(enumerate(history, 1))
        rd.commit(
            {
                "controller.json": to_json_text(ctrl.to_json()),
                "history.csv": csv_text(["generation", "objective"], rows),
            }
        )
    print(
        f"trained {args.rung} at sigma {sigma:g}: {recipe.generations} generations x "
        f"{recipe.population} x {recipe.episodes} episodes; controller: {out / 'controller.json'}"
    )
    return 0

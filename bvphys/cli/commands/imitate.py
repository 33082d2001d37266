"""``bvphys imitate``: a recurrent vehicle taught by the Bayesian seeker (behaviour
cloning, then DAgger; `bvphys.learn.imitation`). Needs torch (the ``rl`` extra)."""

from __future__ import annotations

import argparse
from dataclasses import fields
from pathlib import Path

from bvphys.cli.args import at_least, seed_of, sigma_range

NAME = "imitate"
HELP = "teach a recurrent vehicle by imitating the Bayesian seeker (needs the rl extra)"

#: the recipe's integer settings the command line may change (`ImitationRecipe`'s
#: names), with their help
OPTIONS = {
    "rounds": "rounds: the first behaviour cloning, the rest DAgger",
    "episodes": "episodes per round",
    "steps": "Adam steps per round",
    "batch": "episodes per Adam step",
    "hidden": "the student's GRU units",
    "odd": "the student's odd integrators",
    "grid": "the teacher's lattice cells per side",
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    from bvphys.learn.imitation import ImitationRecipe

    defaults = {f.name: f.default for f in fields(ImitationRecipe)}
    p.add_argument(
        "scenario",
        nargs="?",
        default="paper/ladder",
        help="the world (stimulus, body, noise form) to learn in (default: %(default)s)",
    )
    p.add_argument(
        "--sigma",
        type=float,
        help="noise intensity of the episodes (default: the scenario's noise sigma)",
    )
    for key, what in OPTIONS.items():
        p.add_argument(
            f"--{key}", type=int, default=defaults[key], help=f"{what} (default: %(default)s)"
        )
    p.add_argument(
        "--duration",
        type=float,
        default=defaults["duration"],
        help="time units per episode (default: %(default)s)",
    )
    p.add_argument(
        "--feedback",
        action="store_true",
        help="the student's own last wheels as inputs too (RecurrentController feedback)",
    )
    p.add_argument("--out", type=Path, help="run directory (default results/imitate/NAME_SIGMA)")


def main(args: argparse.Namespace) -> int:
    from bvphys.io.budget import VEHICLE_BYTES, check
    from bvphys.io.files import check_writable_dir, csv_text, to_json_text
    from bvphys.io.rundir import digest, run_dir
    from bvphys.io.scenario import load_scenario
    from bvphys.learn.imitation import ImitationRecipe, imitate, needs_torch
    from bvphys.model.seeker import BayesSeeker

    sigma_range("--sigma", args.sigma)
    for key in OPTIONS:
        at_least(f"--{key}", getattr(args, key))
    scenario = load_scenario(args.scenario)
    world = scenario.world
    sigma = world.noise.sigma if args.sigma is None else float(args.sigma)
    settings = {key: getattr(args, key) for key in OPTIONS}
    settings["feedback"] = bool(args.feedback)
    recipe = ImitationRecipe(sigma=sigma, duration=args.duration, **settings)
    BayesSeeker(grid=recipe.grid)  # the grid's own bounds and line
    needs_torch()
    n = recipe.rounds * recipe.episodes * recipe.n_steps
    teacher_bytes = 8 * recipe.episodes * (recipe.grid**2) * 8  # the posterior's temporaries
    data_bytes = 8 * 4 * n + recipe.episodes * VEHICLE_BYTES
    check(
        f"this imitation ({recipe.rounds} rounds x {recipe.episodes} episodes)",
        float(n) * (1 + recipe.grid**2),
        float(teacher_bytes + data_bytes),
        args.allow_large,
    )
    out = Path(args.out or Path("results") / "imitate" / f"{scenario.name}_{sigma:g}")
    check_writable_dir(out)
    seed = seed_of(args)
    owner = {"command": "imitate", "scenario": scenario.name, "seed": seed}
    owner["sha256"] = digest([scenario.raw, sigma, settings, recipe.duration])

    def progress(rnd: int, loss: float) -> None:
        if not args.quiet:
            print(f"  round {rnd + 1}/{recipe.rounds}: loss {loss:.4f}", flush=True)

    with run_dir(out, owner) as rd:
        result = imitate(world, recipe, seed, progress=progress)
        rows = [
            (k + 1, share, loss, final)
            for k, (share, loss, final) in enumerate(
                zip(result.teacher_share, result.loss, result.student_final, strict=True)
            )
        ]
        header = ["round", "teacher_share", "loss", "student_final_stimulus"]
        rd.commit(
            {
                "controller.json": to_json_text(result.student.to_json()),
                "history.csv": csv_text(header, rows),
            }
        )
    print(
        f"imitated the seeker at sigma {sigma:g}: {recipe.rounds} rounds x {recipe.episodes} "
        f"episodes; controller: {out / 'controller.json'}"
    )
    return 0

"""What the swarm studies share (kinds ``crowd`` and ``mutual``): their worlds, their
classes' controllers, one run of M worlds, and the rendering.

A study's class is a ladder class (``naive``, the learnt rungs trained alone on the
kinematic body with the scenario's ``[ladder]`` recipe and seeds, as the ladder trains
them, ``bayes`` the seeker of the scenario's world) or a ``[controllers]`` name. Every
class drives the swarm's vehicles unchanged: the controllers know nothing of the other
vehicles (the seeker's model has one source and no other bodies; what that costs is
what the studies measure).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.experiments.common import built_controller
from bvphys.experiments.trained import train_rungs
from bvphys.io.controllers import controller_from_json
from bvphys.io.ladder import RUNGS, LadderParams
from bvphys.io.scenario import Scenario
from bvphys.io.swarm import SwarmStudyParams
from bvphys.model.controllers import LinearController
from bvphys.model.protocol import Controller
from bvphys.model.seeker import BayesSeeker
from bvphys.model.swarm import Swarm
from bvphys.model.world import World
from bvphys.sim.rollout import simulate

FloatArray = NDArray[np.float64]


def swarm_world(world: World, sp: SwarmStudyParams, n: int) -> World:
    """``world`` holding N = ``n`` vehicles per world as ``sp`` says."""
    return replace(world, swarm=Swarm(n, sp.collide, sp.vehicle_light, sp.fixed_light))


def check_physics(scenario: Scenario, what: str) -> None:
    """Refuse a study on a backend that cannot model the swarm (one line)."""
    if scenario.sim.backend != "physics":
        raise BvphysError(
            f"the {what} study's vehicles touch or see each other: set sim.backend = "
            f'"physics" (got {scenario.sim.backend!r})'
        )


def class_controllers(
    scenario: Scenario,
    sp: SwarmStudyParams,
    lp: LadderParams,
    sigmas: list[float],
    pool: Any,
    train_root: int,
    out: Path,
    label: str,
) -> dict[tuple[str, float], list[Any]]:
    """``(class, sigma) -> [controller per training seed]``: a JSON where the class has
    one (sent to the workers as it is), else the controller itself; one entry for a
    class that is not learnt."""
    world = scenario.world
    learnt = [c for c in sp.classes if c in RUNGS]
    trained = train_rungs(
        pool, learnt, sigmas, lp, world, scenario.sim.h, "kinematic", train_root,
        out / "controllers", label,
    )  # fmt: skip
    out_map: dict[tuple[str, float], list[Any]] = {}
    for sigma in sigmas:
        for c in sp.classes:
            if c in RUNGS:
                out_map[(c, sigma)] = [trained[(c, sigma, k)] for k in range(lp.seeds)]
            elif c == "naive" and c not in scenario.controllers:
                out_map[(c, sigma)] = [LinearController().to_json()]
            elif c == "bayes" and c not in scenario.controllers:
                seeker = BayesSeeker.for_world(world, grid=lp.grid, box=lp.box)
                out_map[(c, sigma)] = [seeker.to_json()]
            else:
                ctrl = built_controller(scenario, scenario.controllers[c])
                out_map[(c, sigma)] = [ctrl.to_json() if hasattr(ctrl, "to_json") else ctrl]
    return out_map


def as_controller(c: Any, world: World) -> Controller:
    """A class's controller from what `class_controllers` gave."""
    return controller_from_json(c, world=world) if isinstance(c, dict) else c


def run_worlds(
    world: World,
    ctrl: Any,
    poses0: FloatArray,
    sigma: float,
    duration: float,
    h: float,
    seed: int,
) -> tuple[FloatArray, NDArray[np.int64]]:
    """One physics run of the ``B = M N`` vehicles from ``poses0``: every recorded
    pose ``(T + 1, B, 3)`` and the control steps each spent touching ``(B,)``."""
    r = simulate(
        world, as_controller(ctrl, world), poses0, duration, h, seed, backend="physics",
        sigma=sigma,
    )  # fmt: skip
    return r.poses, r.contacts


def render_world(
    world: World, poses: FloatArray, h: float, sigma: float, path: Path, label: str
) -> str:
    """An animation of one world's recorded poses ``(T + 1, N, 3)`` with a trail per
    vehicle and contacts ringed (`bvphys.viz.render`); returns the file's path."""
    from bvphys.viz.render import Renderer, frames_of_rollout
    from bvphys.viz.video import write_video

    every = max(1, round(0.2 / h))  # five frames a second of simulated time
    one = replace(world, swarm=replace(world.swarm, size=poses.shape[1])) if world.swarm else world
    rend = Renderer(one, size=(480, 480))
    try:
        frames = frames_of_rollout(rend, poses, None, h, sigma, every=every, trail=40, label=label)
    finally:
        rend.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    write_video(frames, path, fps=10.0)  # twice as fast as simulated
    return str(path)

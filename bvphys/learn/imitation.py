"""Imitation of the Bayesian seeker: behaviour cloning, then DAgger (issue 36, the
ladder's "learnt from the model" recipe).

The student is a `RecurrentController` (it knows nothing of the field's formula); the
teacher is the `BayesSeeker`, which does (its row says "learnt from the model"). Each
round drives ``episodes`` vehicles for ``duration`` time units on the kinematic body
(eqs. 1-2 readings, the unicycle of MODEL.md, wheels clipped to ``[0, v_max]``) from
starts on a ring around the source with headings spread about it:

* every step the teacher reads the same noisy readings the student reads, updates its
  grid posterior over the source (at the sensors of the vehicle's true pose: on the
  kinematic body its dead reckoning is exact) and *labels* the step with the wheels it
  would command;
* an episode is driven by the teacher with probability ``beta_r = beta ** r`` (round
  ``r = 0, 1, ...``: round 0 is behaviour cloning, the teacher drives every episode),
  else by the student, so that later rounds label the states the student itself
  reaches (DAgger, Ross et al. 2011);
* the student's parameters are fitted by Adam with back-propagation through time over
  all rounds' episodes so far (each whole episode from the memory's zero start), on the
  loss ``mean(err^2)`` with ``err`` the distance of the student's command from the set
  of commands the body turns into the teacher's: ``u - y`` inside ``(0, v_max)``,
  ``max(u, 0)`` where the teacher commands 0 and ``max(v_max - u, 0)`` where it
  commands ``v_max``; zero exactly where ``clip(u, 0, v_max)`` is the teacher's wheel.

The student's forward pass here is the student's own step
(`bvphys.model.recurrent.step`) on torch arrays (float64), held to the numpy run at 1e-9
by the tests. Needs torch (the ``rl`` extra). Randomness: one ``SeedSequence(seed)``
spawned into the starts, the noise, the driver coins, the mini-batch order and the
student's first weights, each a `numpy.random.Generator` of its own; the same seed
gives the same student.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.params import positive
from bvphys.model.recurrent import RecurrentController, RecurrentState, split, step
from bvphys.model.seeker import BayesSeeker, SeekerState
from bvphys.model.world import World
from bvphys.sim.episodes import start_poses
from bvphys.sim.loop import KinematicBody
from bvphys.sim.rollout import fit_body

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ImitationRecipe:
    """One imitation run's settings.

    Attributes:
        sigma: the noise intensity of the episodes (stimulus sqrt(time)).
        rounds: data-gathering rounds (the first behaviour cloning, the rest DAgger).
        episodes: episodes per round (vehicles driven at once).
        duration: time units per episode; ``h`` the control step (time units).
        beta: the teacher drives a round-``r`` episode with probability ``beta ** r``.
        steps: Adam steps per round, on mini-batches of ``batch`` episodes.
        lr: Adam's step size.
        init_scale: the student starts at its designed start plus normals of this
            standard deviation on every weight (the designed start's zero GRU is a
            saddle: with the readouts of its state zero too, no gradient reaches them).
        ring: start radii ``(r_min, r_max)`` around the source (length units).
        heading_spread: start headings within this of the direction to the source (rad).
        hidden, odd: the student's GRU units and odd integrators (`RecurrentController`);
            feedback: whether its own last wheels are inputs too.
        grid: the teacher's lattice cells per side; box: its prior (length units).
    """

    sigma: float = 0.1
    rounds: int = 6
    episodes: int = 256
    duration: float = 10.0
    h: float = 0.05
    beta: float = 0.5
    steps: int = 200
    batch: int = 128
    lr: float = 0.01
    init_scale: float = 0.3
    ring: tuple[float, float] = (2.0, 4.0)
    heading_spread: float = math.pi
    hidden: int = 8
    odd: int = 2
    feedback: bool = False
    grid: int = 97
    box: tuple[float, float, float, float] = (-6.0, 6.0, -6.0, 6.0)

    def __post_init__(self) -> None:
        for name in ("rounds", "episodes", "steps", "batch"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise BvphysError(f"imitation {name} must be an integer >= 1, got {value!r}")
        if not (math.isfinite(self.init_scale) and self.init_scale >= 0):
            raise BvphysError(f"imitation init_scale must be >= 0, got {self.init_scale}")
        for name in ("duration", "h", "lr"):
            positive(f"imitation {name}", getattr(self, name))
        if not (math.isfinite(self.sigma) and self.sigma >= 0):
            raise BvphysError(f"imitation sigma must be >= 0, got {self.sigma}")
        if not 0.0 <= self.beta <= 1.0:
            raise BvphysError(f"imitation beta must be in [0, 1], got {self.beta}")
        r0, r1 = self.ring
        if not 0 <= r0 <= r1:
            raise BvphysError(f"imitation ring must be 0 <= r_min <= r_max, got {self.ring}")

    @property
    def n_steps(self) -> int:
        """Control steps per episode."""
        return int(round(self.duration / self.h))


@dataclass(frozen=True)
class Imitation:
    """An imitation run's result: the student, and per round the share of episodes
    the teacher drove, the loss after fitting and the episodes' mean final true
    stimulus (the student's own episodes only; NaN where none)."""

    student: RecurrentController
    teacher_share: list[float] = field(default_factory=list)
    loss: list[float] = field(default_factory=list)
    student_final: list[float] = field(default_factory=list)


def needs_torch() -> Any:
    """The torch module, or the one-line refusal naming the extra that brings it."""
    try:
        import torch
    except ImportError:  # pragma: no cover - the rl extra is installed in CI
        raise BvphysError("imitation needs torch: pip install 'bvphys[rl]'") from None
    return torch


def torch_commands(student: RecurrentController, theta: Any, readings: Any, h: float) -> Any:
    """The student's commands ``(T, B, 2)`` (unclipped, speed units) on readings ``(T,
    B, 2)`` from the zero memory, step ``h``: `bvphys.model.recurrent.step` on torch
    arrays (differentiable in ``theta (P,)``; float64 throughout)."""
    torch = needs_torch()
    w = split(theta, student.hidden, student.odd, student.feedback)
    b = readings.shape[1]
    c = readings.new_zeros((b, 2)) if student.feedback else None
    state = RecurrentState(
        readings.new_zeros((b, student.hidden)), readings.new_zeros((b, student.odd)), c
    )
    out = []
    for s in readings:
        commands, state = step(torch, w, student, state, s, h)
        out.append(commands)
    return torch.stack(out)


def clip_loss(commands: Any, labels: Any, v_max: float) -> Any:
    """``mean(err^2)`` (module docstring): zero exactly where the clipped commands ``(...,
    2)`` are the labels ``(..., 2)`` (the teacher's wheels, in ``[0, v_max]``)."""
    torch = needs_torch()
    inside = commands - labels
    err = torch.where(
        labels <= 0.0,
        torch.relu(commands),
        torch.where(labels >= v_max, torch.relu(v_max - commands), inside),
    )
    return torch.mean(err * err)


def gather(
    world: World,
    student: RecurrentController,
    teacher: BayesSeeker,
    sigma: float,
    poses: FloatArray,
    teacher_drives: NDArray[np.bool_],
    noise: np.random.Generator,
    n_steps: int,
    h: float,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Drive ``B`` episodes from ``poses (B, 3)`` on ``world``'s kinematic body
    (`bvphys.sim.loop.KinematicBody`, its clip), the teacher where ``teacher_drives
    (B,)``, else the student; returns the readings ``(T, B, 2)``, the teacher's labels
    ``(T, B, 2)`` and the final poses ``(B, 3)``."""
    b = poses.shape[0]
    sig = np.full(b, float(sigma))
    body = KinematicBody(world, sig, h)
    post = np.zeros((b, teacher.size))
    state = student.init(np.zeros((b, 2)), h)
    readings = np.empty((n_steps, b, 2))
    labels = np.empty((n_steps, b, 2))
    for t in range(n_steps):
        s = body.sense(poses, None, noise.standard_normal((b, 2)))
        label, seen = teacher.act(SeekerState(poses, sig, post), s, h)
        post = seen.log_posterior
        own, state = student.act(state, s, h)
        wheels = np.where(teacher_drives[:, None], label, world.vehicle.clip(own))
        readings[t], labels[t] = s, label
        poses = body.move(poses, None, wheels)
    return readings, labels, poses


def imitate(
    world: World,
    recipe: ImitationRecipe,
    seed: int,
    *,
    student: RecurrentController | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> Imitation:
    """Behaviour cloning then DAgger of the seeker that knows ``world`` (module
    docstring), from ``student`` (default: the designed start of ``recipe.hidden`` units
    and ``recipe.odd`` integrators on ``world``'s body), driven in ``world`` with the
    body the student was made for (`bvphys.sim.rollout.fit_body`); ``progress(round,
    loss)`` after each round."""
    torch = needs_torch()
    if student is None:
        student = RecurrentController.for_world(
            world, hidden=recipe.hidden, odd=recipe.odd, feedback=recipe.feedback
        )
    world = fit_body(world, student)  # the body the student drives
    teacher = BayesSeeker.for_world(world, grid=recipe.grid, box=recipe.box)
    starts, noise, coins, order, init = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(5)
    )
    lo, hi = student.bounds.T
    theta0 = np.clip(student.theta + init.normal(0.0, recipe.init_scale, lo.shape), lo, hi)
    theta = torch.tensor(theta0, dtype=torch.float64, requires_grad=True)
    lo, hi = torch.from_numpy(lo.copy()), torch.from_numpy(hi.copy())
    opt = torch.optim.Adam([theta], lr=recipe.lr)
    data_r: list[FloatArray] = []
    data_y: list[FloatArray] = []
    shares: list[float] = []
    losses: list[float] = []
    finals: list[float] = []
    for rnd in range(recipe.rounds):
        poses = start_poses(
            starts, recipe.episodes, world, ring=recipe.ring, heading_spread=recipe.heading_spread
        )
        drives = coins.random(recipe.episodes) < recipe.beta**rnd
        current = student.with_theta(theta.detach().numpy().copy())
        r, y, final = gather(
            world, current, teacher, recipe.sigma, poses, drives, noise, recipe.n_steps, recipe.h
        )
        data_r.append(r)
        data_y.append(y)
        reach = world.stimulus.value(final[:, 0], final[:, 1])
        shares.append(float(drives.mean()))
        finals.append(float(reach[~drives].mean()) if (~drives).any() else math.nan)
        all_r = torch.from_numpy(np.concatenate(data_r, axis=1))
        all_y = torch.from_numpy(np.concatenate(data_y, axis=1))
        n = all_r.shape[1]
        loss = torch.tensor(math.nan)
        for _ in range(recipe.steps):
            pick = torch.from_numpy(order.choice(n, size=min(recipe.batch, n), replace=False))
            commands = torch_commands(student, theta, all_r[:, pick], recipe.h)
            loss = clip_loss(commands, all_y[:, pick], teacher.v_max)
            opt.zero_grad()
            loss.backward()
            opt.step()
            with torch.no_grad():
                theta.copy_(torch.clamp(theta, lo, hi))
        losses.append(float(loss.detach()))
        if progress is not None:
            progress(rnd, losses[-1])
    meta = {"sigma": recipe.sigma, "seed": seed, "meta": {"teacher": "bayes", "recipe": "dagger"}}
    taught = dataclasses.replace(student.with_theta(theta.detach().numpy().copy()), meta=meta)
    return Imitation(taught, shares, losses, finals)

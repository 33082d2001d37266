"""Learning the RBF connection function: SPSA (eqs. 8-9) + Adam (eq. 10) on the return.

The return R (eq. 7 truncated at ``t_f``) is estimated from E episodes (MODEL.md,
Section II-A): start positions uniform in ``centre + [-w, w]^2`` (the stimulus' primary
centre), headings uniform within ``theta_t +- spread`` of the direction to that centre;
reward eq. (11), the sum of the two noisy readings times h while alive and moving
forward; an episode ends once the heading is more than 90 degrees off the source.

Each iteration k draws P perturbations, and runs all 2P perturbed weight vectors on the
*same* E episodes (start poses and noise: common random numbers) as one batch of 2PE
vehicles. Randomness of iteration k comes from ``SeedSequence(seed, spawn_key=(k,))``,
so a resumed run draws exactly what the uninterrupted one did.

Files in the run directory: ``checkpoint.json`` (every ``checkpoint_every`` iterations
and at the end, atomically: weights, Adam state, history), ``history.csv`` (one row per
iteration, appended as it goes), ``controller.json`` (the learnt controller, with the
scenario and seed). The trainer draws nothing: :attr:`Trainer.history` holds the rows
after :meth:`Trainer.run`, and the caller plots them (:func:`bvphys.viz.plots.history_figure`).
"""

from __future__ import annotations

import csv
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.io.files import read_json, write_csv, write_json
from bvphys.io.progress import bar, say
from bvphys.io.scenario import Scenario
from bvphys.io.training import TrainParams, override
from bvphys.learn.spsa import Adam, perturbations, spsa_gradient
from bvphys.model.controllers import MAX_PARAMETER, LinearController, RBFBatch, RBFController
from bvphys.model.world import World
from bvphys.sim.episodes import start_poses
from bvphys.sim.rollout import simulate

FloatArray = NDArray[np.float64]

HISTORY_COLUMNS = [
    "iteration",
    "return",
    "return_plus",
    "return_minus",
    "c_k",
    "alpha_k",
    "grad_norm",
    "completed",
]
CHECKPOINT_FORMAT = 1


def episode_starts(
    rng: np.random.Generator, n: int, params: TrainParams, world: World
) -> FloatArray:
    """``(n, 3)`` random start poses of the training episodes (Section II-A), placed around
    and aimed at the stimulus' primary centre: :func:`bvphys.sim.episodes.start_poses`
    with the square, ring and heading spread of ``params``."""
    return start_poses(
        rng,
        n,
        world,
        half_width=params.start_half_width,
        ring=params.start_ring,
        heading_spread=params.heading_spread,
    )


def episode_sigmas(
    rng: np.random.Generator, n: int, params: TrainParams, sigma: float
) -> FloatArray:
    """``(n,)`` noise intensity of each episode: ``sigma``, or uniform over the preset's range."""
    rng_range = params.sigma_range
    if rng_range is None and params.sigma_spread > 0:
        rng_range = (sigma, sigma + params.sigma_spread)
    if rng_range is None:
        return np.full(n, sigma)
    return rng.uniform(rng_range[0], rng_range[1], size=n)


def episode_returns(
    world: World,
    base: RBFController,
    weights: FloatArray,
    starts: FloatArray,
    sigmas: FloatArray,
    rng: np.random.Generator,
    params: TrainParams,
    h: float,
) -> tuple[FloatArray, FloatArray]:
    """Returns ``(M, E)`` of M weight vectors ``(M, N)`` on the same E episodes (shared
    starts and noise), and the fraction ``(M,)`` of episodes that ran to ``t_f``."""
    m, e = weights.shape[0], starts.shape[0]
    ctrl = RBFBatch.stack(base, np.repeat(weights, e, axis=0))
    kw: dict[str, Any] = dict(
        backend=params.backend,
        sigma=np.tile(sigmas, m),
        terminate=params.terminate,
        record=False,
        noise_index=np.tile(np.arange(e), m),
        reward_moving_only=params.reward_moving_only,
    )
    if params.reward == "paper":
        roll = simulate(world, ctrl, np.tile(starts, (m, 1)), params.t_f, h, rng, **kw)
        returns = roll.returns.reshape(m, e)
        lost = roll.lost
    else:
        # the true stimulus (or success) at each reward time, averaged: run in segments
        times = sorted(params.reward_times or (params.t_f,))
        poses, t0 = np.tile(starts, (m, 1)), 0.0
        total = np.zeros(m * e)
        lost = np.zeros(m * e, dtype=bool)
        for t in times:
            if t > t0:
                roll = simulate(world, ctrl, poses, t - t0, h, rng, **kw)
                poses, t0 = roll.final_poses, t
                lost |= roll.lost
            s_final = world.stimulus.value(poses[:, 0], poses[:, 1])
            if params.reward == "success":
                s_final = (s_final >= params.success_threshold).astype(np.float64)
            total += s_final
        returns = (total / len(times)).reshape(m, e)
    completed = (~lost).reshape(m, e).mean(axis=1)
    return returns, completed


@dataclass
class TrainState:
    """Where a run is: ``k`` iterations done, weights ``phi (N,)``, Adam, history rows."""

    k: int
    phi: FloatArray
    adam: Adam
    history: list[dict[str, Any]] = field(default_factory=list)


def fingerprint(scenario: Scenario, params: TrainParams, seed: int) -> str:
    """A hash of everything that determines a run's numbers (world, settings, seed)."""
    text = json.dumps(
        {
            "world": repr(scenario.world),
            "h": scenario.sim.h,
            "params": params.to_dict(),
            "seed": seed,
        },
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class Trainer:
    """One SPSA + Adam training run of an RBF controller on a scenario.

    Args:
        scenario: the world and noise to train in (``noise.sigma``) and the settings.
        params: the training settings (a preset merged with the scenario's table).
        seed: root seed of the run.
        out: the run directory (checkpoints, history, controller).
    """

    def __init__(self, scenario: Scenario, params: TrainParams, seed: int, out: Path) -> None:
        self.scenario, self.params, self.seed, self.out = scenario, params, seed, Path(out)
        line = LinearController(params.init_slope, params.s_max)
        self.base = RBFController.fit_line(params.neurons, params.s_max, line)
        self.fp = fingerprint(scenario, params, seed)
        #: the history rows (one dict per iteration) after :meth:`run`.
        self.history: list[dict[str, Any]] = []

    # -- state ----------------------------------------------------------------------
    def fresh(self) -> TrainState:
        a = Adam(self.params.beta1, self.params.beta2, self.params.adam_eps)
        return TrainState(0, self.base.weights_array.copy(), a)

    def load(self) -> TrainState:
        """The state of ``out/checkpoint.json``; refuses one from another run."""
        path = self.out / "checkpoint.json"
        if not path.is_file():
            raise BvphysError(
                f"no checkpoint to resume in {self.out}; start the run without --resume"
            )
        ck = self._read(path)
        if ck.get("fingerprint") != self.fp:
            raise BvphysError(
                f"{path} is from a different run (scenario {ck.get('scenario')!r}, "
                f"preset {ck.get('preset')!r}, seed {ck.get('seed')}); resume it with the same "
                "scenario, preset, options and seed, or use another --out"
            )
        return _state_of(ck, path, self.base.n, self.params)

    @staticmethod
    def _read(path: Path) -> dict[str, Any]:
        """The checkpoint's JSON object, its format checked."""
        ck = read_json(path, "checkpoint")
        if not isinstance(ck, dict) or "format" not in ck:
            raise BvphysError(f"{path} is not a bvphys training checkpoint")
        fmt = ck["format"]
        if isinstance(fmt, int) and not isinstance(fmt, bool) and fmt > CHECKPOINT_FORMAT:
            raise BvphysError(
                f"{path} has checkpoint format {fmt}, newer than this bvphys reads "
                f"({CHECKPOINT_FORMAT}); upgrade bvphys"
            )
        if fmt != CHECKPOINT_FORMAT:
            raise BvphysError(f"{path} is not a bvphys training checkpoint")
        return ck

    def has_own_checkpoint(self) -> bool:
        """Whether ``out`` holds a checkpoint of this very run (same fingerprint); a
        checkpoint that cannot be read is refused, not taken for someone else's."""
        path = self.out / "checkpoint.json"
        return path.is_file() and self._read(path).get("fingerprint") == self.fp

    def save(self, state: TrainState) -> None:
        write_json(
            self.out / "checkpoint.json",
            {
                "format": CHECKPOINT_FORMAT,
                "fingerprint": self.fp,
                "scenario": self.scenario.name,
                "preset": self.params.preset,
                "seed": self.seed,
                "k": state.k,
                "phi": state.phi,
                "adam": state.adam.state(),
                "history": state.history,
            },
            indent=None,  # compact: written every few iterations, and grows with the run
        )

    # -- one iteration --------------------------------------------------------------
    def iteration(self, state: TrainState) -> None:
        p = self.params
        k = state.k + 1
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(k,)))
        c_k = p.c_k(k)
        deltas = perturbations(rng, p.perturbations, self.base.n, c_k)
        starts = episode_starts(rng, p.episodes, p, self.scenario.world)
        sigmas = episode_sigmas(rng, p.episodes, p, self.scenario.world.noise.sigma)
        weights = np.concatenate([state.phi + deltas, state.phi - deltas])
        returns, completed = episode_returns(
            self.scenario.world, self.base, weights, starts, sigmas, rng, p, self.scenario.sim.h
        )
        r = returns.mean(axis=1)
        dR = r[: p.perturbations] - r[p.perturbations :]
        grad = spsa_gradient(deltas, dR)
        alpha = p.alpha_k(k)
        state.phi = state.adam.step(state.phi, grad, alpha)
        state.k = k
        state.history.append(
            {
                "iteration": k,
                "return": float(r.mean()),
                "return_plus": float(r[: p.perturbations].mean()),
                "return_minus": float(r[p.perturbations :].mean()),
                "c_k": c_k,
                "alpha_k": alpha,
                "grad_norm": float(np.linalg.norm(grad)),
                "completed": float(completed.mean()),
                "weights": state.phi.tolist(),
            }
        )

    # -- the run --------------------------------------------------------------------
    def run(self, resume: bool = False, desc: str = "training") -> RBFController:
        """Train to ``params.iterations`` (continuing a checkpoint with ``resume``)."""
        state = self.load() if resume else self.fresh()
        if not resume:
            self.out.mkdir(parents=True, exist_ok=True)
            self.save(state)
        hist_path = self.out / "history.csv"
        write_csv(
            hist_path,
            HISTORY_COLUMNS + [f"w{i}" for i in range(self.base.n)],
            [_row(h) for h in state.history],
        )
        p = self.params
        with open(hist_path, "a", newline="") as fh:
            writer = csv.writer(fh)
            for _ in bar(range(state.k, p.iterations), desc, total=p.iterations - state.k):
                self.iteration(state)
                writer.writerow(_row(state.history[-1]))
                fh.flush()
                if state.k % p.checkpoint_every == 0 or state.k == p.iterations:
                    self.save(state)
        ctrl = self.base.with_weights(state.phi)
        meta = {
            "scenario": self.scenario.name,
            "seed": self.seed,
            "preset": p.preset,
            "sigma": self.scenario.world.noise.sigma,
        }
        ctrl = RBFController(ctrl.centres, ctrl.width, ctrl.weights, meta)
        write_json(self.out / "controller.json", ctrl.to_json())
        self.history = state.history
        return ctrl


def _floats(value: Any, n: int | None, what: str, path: Path) -> FloatArray:
    """``value`` as ``n`` finite floats (any length if ``n`` is None), or a clear refusal."""
    ok = isinstance(value, list) and all(
        isinstance(v, int | float) and not isinstance(v, bool) for v in value
    )
    arr = np.asarray(value if ok else [], dtype=float)
    if not ok or (n is not None and arr.size != n) or not np.all(np.isfinite(arr)):
        want = "numbers" if n is None else f"{n} numbers"
        raise BvphysError(f"{path} is corrupt: {what} must be a list of {want} (finite)")
    return arr


def _state_of(ck: dict[str, Any], path: Path, n: int, params: TrainParams) -> TrainState:
    """A checkpoint's state, every field checked: a truncated or edited file is refused
    with a line that says so, never resumed from garbage or silently restarted."""
    k = ck.get("k")
    if not isinstance(k, int) or isinstance(k, bool) or not 0 <= k <= params.iterations:
        raise BvphysError(f"{path} is corrupt: k must be an iteration in 0..{params.iterations}")
    phi = _floats(ck.get("phi"), n, "phi", path)
    if np.any(np.abs(phi) > MAX_PARAMETER):
        raise BvphysError(f"{path} is corrupt: a weight exceeds {MAX_PARAMETER:g}")
    adam_state = ck.get("adam")
    if not isinstance(adam_state, dict) or adam_state.get("k") != k:
        raise BvphysError(f"{path} is corrupt: the Adam state does not match iteration {k}")
    m = _floats(adam_state.get("m"), n if k else None, "adam.m", path)
    v = _floats(adam_state.get("v"), n if k else None, "adam.v", path)
    if np.any(v < 0) or m.size != v.size:
        raise BvphysError(f"{path} is corrupt: adam.v must be >= 0, the size of adam.m")
    history = ck.get("history")
    if not isinstance(history, list) or len(history) != k:
        raise BvphysError(f"{path} is corrupt: the history must have {k} rows")
    for row in history:
        if not isinstance(row, dict) or any(c not in row for c in HISTORY_COLUMNS):
            raise BvphysError(f"{path} is corrupt: a history row lacks its columns")
        _floats([row[c] for c in HISTORY_COLUMNS], None, "history values", path)
        _floats(row.get("weights"), n, "history weights", path)
    adam = Adam(params.beta1, params.beta2, params.adam_eps)
    adam.load(adam_state)
    return TrainState(k, phi, adam, list(history))


def _row(h: dict[str, Any]) -> list[Any]:
    return [h[c] for c in HISTORY_COLUMNS] + list(h["weights"])


def train_or_load(
    scenario: Scenario,
    out: Path,
    seed: int,
    preset: str | None = None,
    **overrides: Any,
) -> RBFController:
    """The controller trained with ``scenario`` into ``out``: the finished run when
    ``out`` holds one with the same settings (its checkpoint is the record), else that
    run resumed from its checkpoint, else a run from scratch (a checkpoint of other
    settings is replaced; one that cannot be read is refused)."""
    params = override(scenario.training_for(preset), **overrides)
    trainer = Trainer(scenario, params, seed, out)
    if trainer.has_own_checkpoint():
        # resume (or, when it is complete, rewrite controller.json from it: no iterations)
        return trainer.run(resume=True, desc=f"training {scenario.name}")
    if (out / "checkpoint.json").is_file():
        say(f"{out}: its checkpoint is from other settings; training afresh")
    return trainer.run(resume=False, desc=f"training {scenario.name}")

"""Gymnasium environments of the stochastic Braitenberg vehicle 3a.

`BraitenbergEnv` (one vehicle) and `BraitenbergVectorEnv` (a batch stepped
as one array, no Python loop over sub-environments), registered as
``bvphys/Braitenberg3a-v0`` (``gym.make`` / ``gym.make_vec``).

## Objectives

- ``objective="reach"`` (default): reward ``10 (S(x_{k+1}) - S(x_k))`` per step, of the
  *true* stimulus, plus ``10`` at t_f when ``S >= 3.3``; the episode is only truncated,
  at t_f.
- ``objective="paper"``: eq. (11), ``(s_l + s_r) h`` of the raw noisy readings while
  ``v_l + v_r > 0``; terminated when the heading is more than 90 degrees off the source
  (Section II-A), truncated at t_f.

Why ``reach``: the return telescopes to ``10 (S_T - S_0) + 10 [S_T >= 3.3]``, a function of
the final position only, so its optimum is the Table II goal (be at the source at t_f);
the per-step differences are potential-based shaping (Ng et al. 1999), which gives a
dense signal without moving the optimum. The paper's reward is kept for reproduction:
with its termination, creeping straight on earns more than reaching the source.

## Action space

``Box(-1, 1, float32)``, mapped to the vehicle:

- ``action_mode="unicycle"`` (default), shape (2,): forward speed ``(a_0 + 1) v_max / 2``
  and turn rate ``a_1 turn_max`` (rad/s), as VMAS and IR-SIM drive differential robots;
  the wheels get ``u -+ omega d / 2``.
- ``action_mode="wheels"``, shape (2,): wheel speeds ``(a_i + 1) v_max / 2``.
- ``action_mode="rbf"``, shape (N,): the weights ``a w_max`` of the paper's RBF F
  (eq. 6), applied to the (filtered) readings; a constant action is a connection
  function.
- ``action_mode="speeds"``, shape (2,), ``Box(0, v_max, float64)``: the wheel speeds
  themselves, where a controller plugs in exactly (its policy adapter,
  `bvphys.envs.evaluation.controller_policy`).

Why ``unicycle`` by default: independent exploration noise on two wheels 0.045 apart
turns the vehicle by about 2 rad per step, so a Gaussian policy on wheels can only hold
a straight line with both wheels saturated.

An action outside the space, of the wrong shape, or not finite raises
`InvalidActionError`, which is both Gymnasium's ``gymnasium.error.InvalidAction``
and a ``ValueError`` (no silent clipping).

## Observation space

``Box(float32)`` with finite bounds: ``m = (s~_l + s~_r) / (2 g0)`` (the mean reading over
the peak), ``d = 5 (s~_l - s~_r)`` (the scaled left-right difference), then with
``time_left=True`` (default) the fraction of the episode left in ``[0, 1]``, then with
``include_pose=True`` the true pose relative to the source ``(x, y, theta / pi)``. The
readings ``s~`` are low-pass filtered (`bvphys.model.filters`) with ``filter_tau``
(default 0.5 s for ``reach``, raw readings for ``paper``; ``filter_start="settled"``).
Values are clipped to ``+-100`` (never reached at the noise levels accepted).

## Starts

``start="ring"`` (default for reach): uniform in area at 2 to 3.2 from the source;
``"square"`` (default for paper): uniform in ``centre + [-3, 3]^2`` (Section II-A);
headings within +-90 degrees of the source either way. ``reset(options={"pose": (x, y,
theta)})`` starts at a given pose (the vector env broadcasts it).

## Info

``pose``, ``stimulus`` (true S), ``lost`` (heading ever more than 90 degrees off),
``readings`` (the raw noisy readings, float64); at an episode's end ``is_success`` (true
S >= 3.3, Table II). The vector env gives arrays and the ``_is_success`` mask.

## The loop

The environment runs the simulators' closed loop (`bvphys.sim.loop`) with its
agent at the action seam: the same bodies, the same accounting, and the same step noise
as ``simulate`` from the same seed (`bvphys.envs.core`), so the first episode of a
policy that acts as a controller does is ``simulate``'s trajectory, bit for bit.
``env.loop`` is that loop (its float64 readings and episode starts).

## Episode end and time limit

The environment truncates its own episodes after ``t_f / h`` steps (160 for the default
8 s), so ``gym.make("bvphys/Braitenberg3a-v0", t_f=20.0)`` runs 400-step episodes and the
"time left" observation reaches 0 exactly there. The id is registered without a
``max_episode_steps`` (a registered number could not follow ``t_f``, and a ``TimeLimit``
of 160 steps would cut a 20 s episode at 8 s); a ``max_episode_steps`` given to
``gym.make`` adds a ``TimeLimit`` that ends episodes earlier, and the vector env takes it
as its episode length.

## Vector environment

``autoreset_mode`` ``"next_step"`` (default; the step after an episode ends resets that
sub-environment, its action ignored, reward 0), ``"same_step"`` (the reset happens in
the ending step: the returned observation starts the next episode, ``info["final_obs"]``
and ``info["final_info"]`` hold the ended one, with masks) or ``"disabled"`` (no
autoreset: reset ended sub-environments with ``reset(options={"reset_mask": mask})``;
stepping one that ended is refused). Every info key has its ``_key`` mask.

**Seeds, as Gymnasium's SyncVectorEnv.** Each vehicle draws its own counter-based random
streams (`bvphys.model.philox`) keyed by its seed: with ``reset(seed=[s_0, ...])``
(one per sub-environment) or ``reset(seed=s)`` (sub-environment i gets ``s + i``),
sub-environment i is the single environment reset with its seed, episode for episode
through its autoresets (tested against ``SyncVectorEnv``). ``render()`` tiles the first
`RENDER_TILES` sub-environments. `BraitenbergVectorEnv.set_attr` changes a
running setting (a noise curriculum).

The same seed gives the same episodes, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from bvphys.envs.core import Batch
from bvphys.envs.params import EnvParams
from bvphys.errors import BvphysError
from bvphys.model.seeding import run_seed

FloatArray = NDArray[np.float64]
ObsArray = NDArray[np.float32]
ENV_ID = "bvphys/Braitenberg3a-v0"
AUTORESET_MODES = {
    "next_step": AutoresetMode.NEXT_STEP,
    "same_step": AutoresetMode.SAME_STEP,
    "disabled": AutoresetMode.DISABLED,
}
#: trail length drawn by render() (steps)
TRAIL = 200
#: Most sub-environments the vector env's render() tiles (a 4 x 4 grid).
RENDER_TILES = 16


class InvalidActionError(gym.error.InvalidAction, ValueError):
    """An action not in the action space: Gymnasium's ``InvalidAction`` (its error for
    this case) and a ``ValueError``, so either ``except`` catches it."""


def _check_action(space: Any, action: Any, shape: tuple[int, ...] | None) -> NDArray[Any]:
    """The action as an array of ``shape``; raises `InvalidActionError` if its
    shape is wrong or an entry is not finite or outside ``space`` (no silent clipping)."""
    a = np.asarray(action)
    if a.shape != shape:
        raise InvalidActionError(f"action has shape {a.shape}, expected {shape}")
    if not np.issubdtype(a.dtype, np.number):
        raise InvalidActionError(f"action must be numeric, got dtype {a.dtype}")
    if not np.all(np.isfinite(a)) or np.any(a < space.low) or np.any(a > space.high):
        raise InvalidActionError(f"action {a.tolist()} is outside the action space {space}")
    return a


class _Frames:
    """The render state of the drawn vehicles (the first ``lanes`` of the batch): a lazily
    made renderer per tile and each vehicle's trail; `draw` tiles them in a grid."""

    def __init__(self, params: EnvParams, render_mode: str | None, lanes: int = 1) -> None:
        if render_mode not in (None, "rgb_array"):
            raise BvphysError(f"render_mode must be None or rgb_array, got {render_mode!r}")
        self.params, self.mode, self.lanes = params, render_mode, lanes
        self.renderers: list[Any] = []
        self.trails: list[list[FloatArray]] = [[] for _ in range(lanes)]

    def record(self, poses: FloatArray, restart: NDArray[np.bool_] | bool = False) -> None:
        """Add the drawn vehicles' positions (from ``poses (B, 3)``); ``restart`` (per
        vehicle, or all) begins a new trail: a new episode."""
        if self.mode is None:
            return
        again = np.broadcast_to(np.asarray(restart, dtype=bool), (len(poses),))
        for i in range(self.lanes):  # the few drawn vehicles, not the batch
            if again[i]:
                self.trails[i] = []
            self.trails[i] = [*self.trails[i][-(TRAIL - 1) :], poses[i, :2].copy()]

    def draw(self, poses: FloatArray, t: NDArray[Any]) -> NDArray[np.uint8] | None:
        """``(H, W, 3)`` uint8: one tile per drawn vehicle (its pose, trail and time
        ``t[i]``), ``ceil(sqrt(lanes))`` tiles a row; one vehicle fills 400 x 400."""
        if self.mode != "rgb_array":
            return None
        from bvphys.viz.render import Renderer

        cols = math.ceil(math.sqrt(self.lanes))
        size = 400 if self.lanes == 1 else 200
        if not self.renderers:
            self.renderers = [Renderer(self.params.world, (size, size)) for _ in range(self.lanes)]
        tiles = []
        for i, r in enumerate(self.renderers):
            trail = np.array(self.trails[i])[:, None, :] if self.trails[i] else None
            r.draw(poses[i][None, :], None, trail, float(t[i]), self.params.sigma)
            tiles.append(r.rgb_array())
        while len(tiles) % cols:
            tiles.append(np.zeros_like(tiles[0]))
        rows = [np.concatenate(tiles[k : k + cols], axis=1) for k in range(0, len(tiles), cols)]
        return np.concatenate(rows, axis=0)

    def close(self) -> None:
        for r in self.renderers:
            r.close()
        self.renderers = []


class BraitenbergEnv(gym.Env[ObsArray, ObsArray]):
    """One stochastic Braitenberg vehicle 3a; the module docstring is the manual."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self.params = EnvParams(**kwargs)
        self._b = Batch(1, self.params)
        self.observation_space = self._b.observation_space()  # type: ignore[assignment]
        self.action_space = self._b.action_space()  # type: ignore[assignment]
        self._frames = _Frames(self.params, render_mode)
        self.render_mode = render_mode

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsArray, dict[str, Any]]:
        super().reset(seed=seed)
        lane = np.array([0])
        if seed is not None or self._b.streams is None:
            # the vehicle's streams are keyed by the seed (or, unseeded, by a draw of
            # np_random): a sub-environment of the vector env with this seed is this env
            self._b.seed(lane, [seed if seed is not None else _fresh_seed(self.np_random)])
        if options and "pose" in options:
            pose = np.asarray(options["pose"], dtype=float).reshape(1, 3)
        else:
            pose = self._b.starts(lane)
        self._b.reset(lane, pose)
        self._frames.record(self._b.state.poses, restart=True)
        return self._b.obs()[0], self._info(None)

    def _info(self, done: bool | None) -> dict[str, Any]:
        info = self._b.info(None if done is None else np.array([done]))
        out = {"pose": info["pose"][0], "stimulus": float(info["stimulus"][0])}
        out["lost"] = bool(info["lost"][0])
        out["readings"] = info["readings"][0]
        if done:
            out["is_success"] = bool(info["is_success"][0])
        return out

    def step(self, action: Any) -> tuple[ObsArray, float, bool, bool, dict[str, Any]]:
        a = _check_action(self.action_space, action, self.action_space.shape)
        r, term, trunc = self._b.step(a[None, :])
        self._frames.record(self._b.state.poses)
        done = bool(term[0] or trunc[0])
        return self._b.obs()[0], float(r[0]), bool(term[0]), bool(trunc[0]), self._info(done)

    def render(self) -> NDArray[np.uint8] | None:
        """The vehicle, its trail and the field as an ``(H, W, 3)`` uint8 frame."""
        return self._frames.draw(self._b.state.poses, self._b.steps * self.params.h)

    def close(self) -> None:
        self._frames.close()

    @property
    def loop(self) -> Batch:
        """The closed loop the environment runs (`Batch`, one
        vehicle): its float64 readings, episode starts and `start_of`, what a
        controller's policy adapter reads (`bvphys.envs.evaluation.controller_policy`)."""
        return self._b


class BraitenbergVectorEnv(VectorEnv[ObsArray, ObsArray, Any]):
    """``num_envs`` vehicles stepped as one batch; the module docstring is the manual."""

    metadata = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": 20,
    }

    def __init__(
        self,
        num_envs: int = 16,
        max_episode_steps: int | None = None,
        autoreset_mode: str | AutoresetMode = "next_step",
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise BvphysError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if max_episode_steps is not None and max_episode_steps < 1:
            raise BvphysError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
        if isinstance(autoreset_mode, AutoresetMode):  # Gymnasium's member, by its name
            mode: Any = {v: k for k, v in AUTORESET_MODES.items()}[autoreset_mode]
        else:
            mode = autoreset_mode
        if mode not in AUTORESET_MODES:
            raise BvphysError(
                f"autoreset_mode must be one of {', '.join(AUTORESET_MODES)}, got {mode!r}"
            )
        self.params = EnvParams(**kwargs)
        self.num_envs = num_envs
        self.autoreset_mode = AUTORESET_MODES[mode]
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self._b = Batch(num_envs, self.params, max_episode_steps)
        self.single_observation_space = self._b.observation_space()
        self.single_action_space = self._b.action_space()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._frames = _Frames(self.params, render_mode, min(num_envs, RENDER_TILES))
        self.render_mode = render_mode
        self._needs_reset = True

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsArray, dict[str, Any]]:
        options = dict(options or {})
        mask = _reset_mask(options.pop("reset_mask", None), self.num_envs)
        if mask is not None and self._needs_reset:
            raise BvphysError("the first reset() resets every sub-environment: no reset_mask")
        lanes = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        if isinstance(seed, list | tuple):
            # one seed per sub-environment, as SyncVectorEnv takes them: sub-environment i
            # is the single env seeded with seed[i] (np_random_seed is then -1, as
            # Gymnasium has it for a generator not set from one int)
            if len(seed) != self.num_envs:
                raise BvphysError(
                    f"reset(seed=...) takes one seed per sub-environment: {self.num_envs}, "
                    f"got {len(seed)}"
                )
            seeds = [run_seed(s) for s in seed]
            self._np_random = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seeds)))
            self._np_random_seed = -1
            self._b.seed(lanes, [seeds[i] for i in lanes])
        elif seed is not None:  # one int seeds sub-environment i with seed + i
            seed = run_seed(seed)
            self._np_random, self._np_random_seed = seeding.np_random(seed)
            self._b.seed(lanes, [seed + int(i) for i in lanes])
        elif self._b.streams is None:  # unseeded: seeds drawn from np_random
            self._b.seed(lanes, [_fresh_seed(self.np_random) for _ in range(self.num_envs)])
        self._needs_reset = False
        if "pose" in options:
            poses = np.broadcast_to(np.asarray(options["pose"], float), (len(lanes), 3))
        else:
            poses = self._b.starts(lanes)
        self._b.reset(lanes, np.array(poses))
        self._autoreset[lanes] = False
        restart = np.zeros(self.num_envs, dtype=bool)
        restart[lanes] = True
        self._frames.record(self._b.state.poses, restart=restart)
        info = self._b.info()
        if mask is not None:  # the info of the reset sub-environments (Gymnasium's masks)
            for key in [k for k in info if not k.startswith("_")]:
                info[f"_{key}"] = mask.copy()
        return self._b.obs(), info

    def _restart(self, idx: NDArray[np.intp]) -> None:
        self._b.reset(idx, self._b.starts(idx))

    def step(
        self, actions: Any
    ) -> tuple[ObsArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        if self._needs_reset:
            raise ResetNeeded("call reset() before step() (Gymnasium's order)")
        a = _check_action(self.single_action_space, actions, self.action_space.shape)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            return self._step_same(a)
        if self.autoreset_mode == AutoresetMode.DISABLED:
            ended = np.flatnonzero(self._autoreset)
            if len(ended):
                raise BvphysError(
                    f"sub-environments {ended.tolist()} ended their episodes: reset them with "
                    "reset(options={'reset_mask': mask}) before stepping (autoreset disabled)"
                )
            reward, term, trunc = self._b.step(a)
            self._autoreset = term | trunc
            self._frames.record(self._b.state.poses)
            return self._b.obs(), reward, term, trunc, self._b.info(self._autoreset)
        done_before = self._autoreset.copy()
        # the sub-environments that reset this step do not step (as SyncVectorEnv)
        reward, term, trunc = self._b.step(a, np.flatnonzero(~done_before))
        idx = np.flatnonzero(done_before)
        if len(idx):
            self._restart(idx)
            reward[idx] = 0.0
            term[idx] = False
            trunc[idx] = False
        self._autoreset = term | trunc
        info = self._b.info(self._autoreset)
        self._frames.record(self._b.state.poses, restart=done_before)
        return self._b.obs(), reward, term, trunc, info

    def _step_same(
        self, a: NDArray[Any]
    ) -> tuple[ObsArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        reward, term, trunc = self._b.step(a)
        done = term | trunc
        idx = np.flatnonzero(done)
        self._frames.record(self._b.state.poses)
        if not len(idx):
            return self._b.obs(), reward, term, trunc, self._b.info()
        final_obs = np.full(self.num_envs, None, dtype=object)
        last = self._b.obs()
        for i in idx:  # object array of rows, as Gymnasium's own vector envs give
            final_obs[i] = last[i]
        final_info = self._b.info(done)
        self._restart(idx)
        self._frames.record(self._b.state.poses, restart=done)
        info = self._b.info()
        info.update(
            final_obs=final_obs, _final_obs=done.copy(), final_info=final_info, _final_info=done
        )
        return self._b.obs(), reward, term, trunc, info

    def render(self) -> NDArray[np.uint8] | None:  # type: ignore[override]
        """The first ``min(num_envs, RENDER_TILES)`` sub-environments tiled in one ``(H,
        W, 3)`` uint8 frame (rgb_array mode): 200 x 200 pixels each, ``ceil(sqrt(N))`` a
        row, each with its trail since its episode began."""
        return self._frames.draw(self._b.state.poses, self._b.steps * self.params.h)

    def close_extras(self, **kwargs: Any) -> None:
        self._frames.close()

    @property
    def loop(self) -> Batch:
        """The closed loop the environment runs (`Batch`): its
        float64 readings, episode starts and `start_of`, what a controller's
        policy adapter reads (`bvphys.envs.evaluation.controller_policy`)."""
        return self._b

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """A setting of every sub-environment (they share `params`), as Gymnasium's
        vector envs give it: one value per sub-environment."""
        if not hasattr(self.params, name):
            raise BvphysError(f"unknown setting {name!r}; the settings are EnvParams' fields")
        return (getattr(self.params, name),) * self.num_envs

    def set_attr(self, name: str, values: Any) -> None:
        """Change a setting of the running simulation (a noise curriculum, say): one of
        `SETTABLE`, one value (or a list of one per sub-environment, all equal: the
        batch shares its settings). Takes effect from the next step; anything else is
        refused, never silently ignored."""
        if name not in SETTABLE:
            raise BvphysError(
                f"cannot set {name!r} on a running environment; settable: {', '.join(SETTABLE)}"
            )
        if isinstance(values, list | tuple):
            if len(values) != self.num_envs or any(v != values[0] for v in values):
                raise BvphysError(
                    f"set_attr({name!r}, ...) takes one value, or {self.num_envs} equal ones "
                    "(the sub-environments share their settings)"
                )
            values = values[0]
        self.params = replace(self.params, **{name: values})  # validated by EnvParams
        self._b.retune(self.params)


#: Settings `BraitenbergVectorEnv.set_attr` changes while the simulation runs (none
#: of them changes the spaces).
SETTABLE = ("sigma", "v_max", "turn_max", "w_max", "start_half_width", "heading_spread")


def _reset_mask(mask: Any, n: int) -> NDArray[np.bool_] | None:
    """``options["reset_mask"]`` checked as Gymnasium has it: a bool array ``(n,)`` with
    at least one True (None: reset every sub-environment)."""
    if mask is None:
        return None
    if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,):
        raise BvphysError(f"options['reset_mask'] must be a numpy bool array of shape ({n},)")
    if not mask.any():
        raise BvphysError("options['reset_mask'] must reset at least one sub-environment")
    return mask


def _fresh_seed(rng: np.random.Generator) -> int:
    """A seed for an unseeded reset, drawn from the environment's ``np_random``."""
    return int(rng.integers(0, 2**63))


def register() -> None:
    """Register ``bvphys/Braitenberg3a-v0`` (single and vector entry points)."""
    if ENV_ID in gym.registry:
        return
    gym.register(
        id=ENV_ID,
        entry_point="bvphys.envs:BraitenbergEnv",
        vector_entry_point="bvphys.envs:BraitenbergVectorEnv",
        # no max_episode_steps: the env ends its episodes at t_f / h itself, whatever
        # t_f gym.make passes (a registered number would override it)
    )

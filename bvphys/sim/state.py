"""The one explicit state of B simulated vehicles (brax / gymnax shape).

`SimState` holds, batch-first, everything a run carries from one step to the next:
the poses, the episode flags, the summed reward, the contact counts, the controller's
state (`bvphys.model.protocol`: the class's own, e.g. a filter's
`FilterState`; None for a memoryless F) and, for the
physics backend only, its pymunk ``space`` (the bodies, whose velocities are state
too). A backend makes one with ``init`` and advances it with ``step``
(`bvphys.sim.backends`); `bvphys.sim.simulate` returns the last one, and
handing it back (``simulate(..., state=...)``) continues the run exactly where it
stopped: a vehicle stopped in one segment stays stopped, a filter keeps its value, the
physics bodies keep their velocities.

The dataclass is frozen, its arrays are not: a backend's ``step`` may reuse the arrays of
the state it is given (as JAX's donated buffers), so `bvphys.sim.simulate` hands
it a `SimState.copy` and never touches a caller's state. A copy shares nothing
with the original, the physics space included (`copy` copies it).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model import tree
from bvphys.model.philox import step_normals

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class SimState:
    """B vehicles between two steps.

    Attributes:
        poses: ``(B, 3)`` poses ``(x, y, theta)`` (length units, radians).
        alive: ``(B,)`` not yet lost (training episodes stop where it turns false).
        lost: ``(B,)`` ever lost the source (heading more than 90 degrees off).
        returns: ``(B,)`` reward of eq. (11) summed so far.
        contacts: ``(B,)`` control steps spent touching an obstacle (physics).
        ctrl_state: the controller's state (its ``init`` / ``act``; batch-first), or
            None.
        steps: control steps taken since the run began (the step noise's counter).
        noise_key: ``(2,)`` uint32, the run's key of the step noise
            (`bvphys.model.philox.step_normals`): with ``steps`` it fixes every
            draw still to come, so a continued run draws what one run would. A
            backend's ``init`` draws it; None in a bare `start` state, which
            `bvphys.sim.simulate` then keys from its Generator.
        space: the physics backend's pymunk bodies (`bvphys.sim.physics.Space`),
            else None.
    """

    poses: FloatArray
    alive: BoolArray
    lost: BoolArray
    returns: FloatArray
    contacts: NDArray[np.int64]
    ctrl_state: Any = None
    steps: int = 0
    noise_key: NDArray[np.uint32] | None = None
    space: Any = None

    @property
    def batch_size(self) -> int:
        return int(self.poses.shape[0])

    @classmethod
    def start(cls, poses: FloatArray, ctrl_state: Any = None) -> SimState:
        """A fresh state at ``poses (B, 3)``: alive, not lost, no reward, no contacts."""
        b = poses.shape[0]
        return cls(
            np.array(poses, dtype=np.float64),
            np.ones(b, dtype=bool),
            np.zeros(b, dtype=bool),
            np.zeros(b),
            np.zeros(b, dtype=np.int64),
            ctrl_state,
        )

    def copy(self) -> SimState:
        """The same state in new arrays and, for physics, a new space (nothing shared)."""
        return replace(
            self,
            poses=self.poses.copy(),
            alive=self.alive.copy(),
            lost=self.lost.copy(),
            returns=self.returns.copy(),
            contacts=self.contacts.copy(),
            ctrl_state=tree.copy(self.ctrl_state),
            noise_key=None if self.noise_key is None else self.noise_key.copy(),
            space=None if self.space is None else self.space.copy(),
        )

    def check(self) -> SimState:
        """Validate shapes and values (a state handed in by a caller); returns itself."""
        b = self.poses.shape[0] if self.poses.ndim == 2 else -1
        if b < 1 or self.poses.shape[1] != 3 or not np.all(np.isfinite(self.poses)):
            raise BvphysError(f"a state's poses must be finite (B, 3), got {self.poses.shape}")
        for name in ("alive", "lost", "returns", "contacts"):
            if getattr(self, name).shape != (b,):
                raise BvphysError(f"a state's {name} must have shape ({b},)")
        rows = tree.batch_size(self.ctrl_state)
        if rows not in (None, b):
            raise BvphysError(f"a state's controller state must have {b} rows, got {rows}")
        if self.noise_key is not None and np.shape(self.noise_key) != (2,):
            raise BvphysError("a state's noise_key must be two uint32 words")
        return self

    def normals(self, steps: int, columns: NDArray[np.intp] | None = None) -> FloatArray:
        """``(steps, B, 2)`` the step noise of the next ``steps`` control steps (vehicle b
        drawing column ``columns[b]``, default b): the numpy reference of the draws
        every engine makes (`bvphys.model.philox.step_normals`)."""
        return step_normals(self.key(), self.columns(columns), self.steps, steps)

    def key(self) -> NDArray[np.uint32]:
        """The run's noise key; a state without one (a bare `start`) cannot step."""
        if self.noise_key is None:
            raise BvphysError(
                "this state has no noise key: make it with a backend's init or simulate"
            )
        return self.noise_key

    def columns(self, noise_index: NDArray[np.intp] | None) -> NDArray[np.intp]:
        """``(B,)`` the noise column of each vehicle: ``noise_index``, or b."""
        return np.arange(self.batch_size) if noise_index is None else noise_index

"""What a run keeps (diffrax's ``SaveAt``): every step, given times, spans, finals only.

`bvphys.sim.simulate` runs once and keeps what `SaveAt` asks for, so no
caller splits a run to observe it: evaluation's arrival window is a trailing span, the
ladder's success at 8 s and 20 s two times of one run, the trainer's reward times and
their windows times and spans of one run. The start (step 0) and the end (step T) are
always kept. The run is the same whatever is kept: the step noise is counter-based, and
the blocks the kept steps cut the run into continue each other exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.model.params import steps_for

IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class SaveAt:
    """What `simulate` keeps of a run (times in time units from the
    run's start; a time is kept at the step nearest it, ``round(t / h)``).

    Attributes:
        steps: every step: poses ``(T+1, B, 3)``, readings and wheels ``(T, B, 2)``.
        ts: these times' poses (and ``fn`` of the controller state there).
        spans: ``(t0, t1)`` pairs: the poses at every step from ``t0`` to ``t1``.
        window: the trailing span ``(duration - window, duration)`` (clipped at 0).
        fn: ``fn(ctrl_state) -> value``, kept at each time of ``ts`` (a dead-reckoning
            vehicle's estimate, say); ``Rollout.values`` holds them. ``fn`` is handed the
            run's own state, not a copy (a 4000-vehicle posterior is 300 MB): it must
            return new arrays and keep no reference (a compiled twin updates the state in
            place).
    """

    steps: bool = False
    ts: tuple[float, ...] = ()
    spans: tuple[tuple[float, float], ...] = ()
    window: float = 0.0
    fn: Callable[[Any], Any] | None = None

    def __post_init__(self) -> None:
        times = [*self.ts, *(t for span in self.spans for t in span), self.window]
        if not all(np.isfinite(t) and t >= 0 for t in times):
            raise BvphysError("SaveAt times, spans and window must be finite and >= 0")
        if any(t0 > t1 for t0, t1 in self.spans):
            raise BvphysError("a SaveAt span (t0, t1) needs t0 <= t1")

    def plan(self, n: int, h: float) -> Plan:
        """The kept steps of a run of ``n`` steps of ``h`` (`Plan`)."""
        for t in self.ts:
            if steps_for(t, h) > n if t > 0 else False:
                raise BvphysError(f"SaveAt time {t:g} is after the run's end ({n * h:g})")
        ts = np.array([steps_for(t, h) if t > 0 else 0 for t in self.ts], dtype=np.intp)
        if self.steps:
            kept = np.arange(n + 1, dtype=np.intp)
        else:
            parts = [np.array([0, n], dtype=np.intp), ts]
            for t0, t1 in self.spans:
                k0 = steps_for(t0, h) if t0 > 0 else 0
                k1 = min(n, steps_for(t1, h) if t1 > 0 else 0)
                parts.append(np.arange(min(k0, k1), k1 + 1, dtype=np.intp))
            if self.window > 0:
                w = steps_for(self.window, h) if self.window < n * h else n
                parts.append(np.arange(max(0, n - w), n + 1, dtype=np.intp))
            kept = np.unique(np.concatenate(parts))
        return Plan(n, kept, np.unique(ts), self.steps)


@dataclass(frozen=True)
class Plan:
    """The kept steps of one run: ``kept (K,)`` the sorted step indices whose poses are
    kept (0 and ``n`` among them), ``ts (J,)`` those of `SaveAt.ts`, ``readings``
    whether the readings and wheels of every step are kept too."""

    n: int
    kept: IntArray
    ts: IntArray
    readings: bool

    def segments(self) -> list[tuple[int, int, bool]]:
        """``(k0, k1, recorded)``: the run cut at the kept steps into blocks from step
        ``k0`` to ``k1``. Between two kept steps further apart than one step a block is
        unrecorded (only its end is kept); a run of consecutive kept steps is one
        recorded block (every step it reaches kept), cut at the times of `ts` (where
        ``fn`` looks at the state)."""
        ts = set(self.ts.tolist())
        kept = self.kept.tolist()
        out: list[tuple[int, int, bool]] = []
        i = 0
        while i < len(kept) - 1:
            a, b = kept[i], kept[i + 1]
            if b > a + 1:
                out.append((a, b, False))
                i += 1
                continue
            j = i + 1
            while j < len(kept) - 1 and kept[j + 1] == kept[j] + 1 and kept[j] not in ts:
                j += 1
            out.append((a, kept[j], True))
            i = j
        return out

    def position(self, k: int) -> int:
        """Where step ``k`` sits among the kept steps."""
        return int(np.searchsorted(self.kept, k))

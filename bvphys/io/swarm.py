"""``[swarm]``: settings of the swarm studies (kinds ``crowd`` and ``mutual``, issue 37)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from bvphys.errors import BvphysError
from bvphys.model.params import positive
from bvphys.model.swarm import MAX_SWARM, VehicleLight

STARTS = ("crowd", "scatter")
#: what the mutual study's verdict can say of a pattern ("": nothing expected)
PATTERNS = ("cluster", "spread", "")


@dataclass(frozen=True)
class SwarmStudyParams:
    """``[swarm]``: the worlds a swarm study fills and what it measures.

    - `classes` (default naive, trend, bayes): the vehicle classes, each a ladder class
      (naive, filtered, steer, steer2, trend, bayes: the learnt ones trained by the
      scenario's [ladder] recipe on one vehicle) or a [controllers] name
    - `expect` (default none): per class, the pattern Braitenberg describes for it
      (`cluster`, `spread` or ""), which the mutual study's verdict is set beside
    - `sizes` (default 1 10 30 100): vehicles per world N
    - `vehicles` (default 400): at least this many vehicles per size (M = ceil(vehicles /
      N) worlds); the learnt classes are trained with [ladder]'s recipe and seeds
    - `collide` (default true): the chassis collide with each other
    - `light` (default false): every vehicle emits light (`light_g0`, `light_eta`)
    - `light_g0`, `light_eta` (default 1, 10): the vehicles' light (MODEL.md)
    - `fixed_light` (default true): the world's own source shines
    - `start` (default crowd): `crowd` (the ring through the Table II start) or `scatter`
      (uniform in the square of half width `scatter_half_width` around the source)
    - `scatter_half_width` (default 2.5): length units
    - `times` (default 0 2 5 10 20): when the mutual study measures the pattern (s)
    - `render` (default true): write one animation of the largest world
    """

    classes: tuple[str, ...] = ("naive", "trend", "bayes")
    expect: tuple[str, ...] = ()
    sizes: tuple[int, ...] = (1, 10, 30, 100)
    vehicles: int = 400
    collide: bool = True
    light: bool = False
    light_g0: float = 1.0
    light_eta: float = 10.0
    fixed_light: bool = True
    start: str = "crowd"
    scatter_half_width: float = 2.5
    times: tuple[float, ...] = (0.0, 2.0, 5.0, 10.0, 20.0)
    render: bool = True

    def __post_init__(self) -> None:
        if not self.classes or len(set(self.classes)) != len(self.classes):
            raise BvphysError("swarm.classes must name at least one class, each once")
        if self.expect and len(self.expect) != len(self.classes):
            raise BvphysError("swarm.expect needs one entry per class (or none at all)")
        for e in self.expect:
            if e not in PATTERNS:
                raise BvphysError(f"swarm.expect entries must be one of {PATTERNS}, got {e!r}")
        if not self.sizes or any(not 1 <= n <= MAX_SWARM for n in self.sizes):
            raise BvphysError(f"swarm.sizes must be vehicles per world in 1..{MAX_SWARM}")
        if not 1 <= self.vehicles <= 100_000:
            raise BvphysError(f"swarm.vehicles must be in 1..100000, got {self.vehicles}")
        if self.start not in STARTS:
            raise BvphysError(f"swarm.start must be one of {', '.join(STARTS)}")
        positive("swarm.scatter_half_width", self.scatter_half_width)
        if not self.times or any(not (math.isfinite(t) and t >= 0) for t in self.times):
            raise BvphysError("swarm.times must be times >= 0 (s)")
        if list(self.times) != sorted(self.times):
            raise BvphysError("swarm.times must be in increasing order")
        _ = self.vehicle_light  # checks g0 and eta
        if not self.fixed_light and not self.light:
            raise BvphysError("a swarm without the fixed light needs swarm.light = true")

    @property
    def vehicle_light(self) -> VehicleLight | None:
        return VehicleLight(self.light_g0, self.light_eta) if self.light else None

    def worlds(self, n: int) -> int:
        """M, the worlds of size ``n`` that hold at least `vehicles` vehicles."""
        return max(1, math.ceil(self.vehicles / n))

    def quick(self) -> SwarmStudyParams:
        """The reduced version of ``--quick``: the two smallest sizes, a tenth of the
        vehicles (at least two worlds of each size)."""
        sizes = tuple(sorted(self.sizes)[:2])
        return replace(self, sizes=sizes, vehicles=max(2 * max(sizes), self.vehicles // 10))

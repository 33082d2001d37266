"""Work bounded up front: a command's memory and vehicle-steps, estimated before anything
runs and checked against the machine and the model.

* **Memory** — the estimate (the vehicles' states, what is recorded, the frames held)
  must fit in the memory the machine has available now (``MemAvailable``), with a
  margin: asking for more is refused, whatever the options, since the run would be
  killed or swap for hours.
* **Work** — the vehicle-steps (vehicles x steps, summed over a command's runs) are
  bounded by `MAX_VEHICLE_STEPS`, about an hour of the compiled kernels on one
  core; ``--allow-large`` (or ``BVPHYS_ALLOW_LARGE=1``) passes it on purpose.

Each refusal is one line with the estimate and the limit.
"""

from __future__ import annotations

import os
from typing import Any

from bvphys.errors import BvphysError
from bvphys.model.protocol import has

#: The work limit (vehicle-steps): an hour of the compiled kernels at their ~50 M
#: vehicle-steps per second on one core; the full reproduction is about 6e10.
MAX_VEHICLE_STEPS = 2e11
#: The share of the available memory one command may plan to use.
MEMORY_SHARE = 0.8
#: Bytes a vehicle costs beyond its controller's state: pose, flags, reward, noise,
#: readings and wheels of a step, a numpy loop's temporaries (a few dozen float64).
VEHICLE_BYTES = 512
#: The environment variable that passes the work limit (as ``--allow-large`` does).
ALLOW_ENV = "BVPHYS_ALLOW_LARGE"


def available_memory() -> int:
    """Bytes of memory available now (Linux ``MemAvailable``; else the free pages)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:  # pragma: no cover - not Linux
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return 1 << 40


def state_bytes(controller: Any, b: int) -> int:
    """Bytes of ``b`` vehicles' controller state: the class's ``state_bytes(b)`` where it
    has one (the seeker's posterior), else 64 a vehicle (a filter's readings)."""
    if has(controller, "state_bytes"):
        return int(controller.state_bytes(b))
    return 64 * b


def allowed(flag: bool = False) -> bool:
    """Whether the work limit is passed: ``--allow-large`` or ``BVPHYS_ALLOW_LARGE``."""
    return flag or os.environ.get(ALLOW_ENV, "") not in ("", "0")


def check(what: str, vehicle_steps: float, memory: float, allow_large: bool = False) -> None:
    """Refuse ``what`` (a command's work, named in the message) when its ``memory``
    (bytes) exceeds `MEMORY_SHARE` of the available memory, or its
    ``vehicle_steps`` exceed `MAX_VEHICLE_STEPS` unless allowed."""
    free = available_memory()
    if memory > MEMORY_SHARE * free:
        raise BvphysError(
            f"{what} needs about {memory / 2**30:.1f} GiB of memory and "
            f"{MEMORY_SHARE * free / 2**30:.1f} GiB is available; ask for fewer vehicles, "
            "steps or frames (or a coarser grid)"
        )
    if vehicle_steps > MAX_VEHICLE_STEPS and not allowed(allow_large):
        raise BvphysError(
            f"{what} is {vehicle_steps:.2g} vehicle-steps, more than the {MAX_VEHICLE_STEPS:.0e} "
            f"(about an hour on one core) a command takes unasked; pass --allow-large (or "
            f"{ALLOW_ENV}=1) to run it on purpose"
        )


def run_cost(controller: Any, vehicles: int, steps: int, kept_rows: int = 2) -> tuple[float, float]:
    """``(vehicle-steps, bytes)`` of one run of ``vehicles`` for ``steps`` steps that keeps
    ``kept_rows`` poses per vehicle (every step: ``steps + 1``)."""
    memory = vehicles * (VEHICLE_BYTES + 3 * 8 * kept_rows) + state_bytes(controller, vehicles)
    return float(vehicles) * steps, float(memory)

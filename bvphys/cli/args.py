"""Argument helpers shared by the command modules and the parser: the option validators
(thin wrappers of the one set in `bvphys.model.params`, taking None for an option
not given), ``--seed`` / ``--quiet``, the training overrides and the scheduler check."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from bvphys.errors import BvphysError
from bvphys.model import params

DEFAULT_SCENARIO = "default"
#: The root seed of a command run without ``--seed``.
DEFAULT_SEED = 0


def plain(text: str | None) -> str | None:
    """A docstring as plain help text: ``code`` and :role:`name` markup dropped."""
    import re

    if text is None:
        return None
    text = re.sub(r":[a-z]+:`~?([^`]+)`(\\ )?", r"\1", text)
    return text.replace("``", "")


class Parser(argparse.ArgumentParser):
    r"""An ``ArgumentParser`` whose usage errors become one-line `BvphysError`s,
    and that takes each option by its one full name (no abbreviations: ``--h`` is not
    ``--help``)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        raise BvphysError(f"{message} (see '{self.prog} --help')")


def add_start(p: argparse.ArgumentParser, default: str) -> None:
    """``--start X Y THETA``: three numbers (a negative X needs no ``=``)."""
    p.add_argument(
        "--start",
        nargs=3,
        type=float,
        metavar=("X", "Y", "THETA"),
        help=f"start pose: x, y and heading in rad (default: {default})",
    )


def parse_start(vals: list[float]) -> tuple[float, float, float]:
    """The three numbers of ``--start``, checked finite and within reach."""
    text = " ".join(f"{v:g}" for v in vals)
    if len(vals) != 3 or not all(np.isfinite(vals)):
        raise BvphysError(f"--start must be X Y THETA (three finite numbers), got {text!r}")
    if not all(abs(v) <= params.MAX_LENGTH for v in vals):
        raise BvphysError(
            f"--start must be within {params.MAX_LENGTH:g} of the origin in x and y (farther "
            f"no stimulus matters) and theta at most {params.MAX_LENGTH:g} rad, got {text!r}"
        )
    return float(vals[0]), float(vals[1]), float(vals[2])


def seed_of(args: argparse.Namespace) -> int:
    """The root seed of a command, checked."""
    if args.seed is None:  # not given: the default root seed
        return DEFAULT_SEED
    if args.seed < 0:
        raise BvphysError(f"--seed must be >= 0, got {args.seed}")
    return int(args.seed)


#: Most pixels a side of a picture may have (a 4K frame is 3840 wide).
MAX_PIXELS = 8192


def size_of(text: str) -> tuple[int, int]:
    """``"WIDTHxHEIGHT"`` -> two pixel counts (16 to `MAX_PIXELS` each)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise BvphysError(f"--size must be WIDTHxHEIGHT, e.g. 640x480, got {text!r}") from None
    if not (16 <= w <= MAX_PIXELS and 16 <= h <= MAX_PIXELS):
        raise BvphysError(
            f"--size must be between 16x16 and {MAX_PIXELS}x{MAX_PIXELS}, got {text!r}"
        )
    return w, h


def add_vehicles(p: argparse.ArgumentParser, default: int, what: str, dest: str) -> None:
    """The vehicle count, ``--vehicles N`` in every command."""
    p.add_argument(
        "--vehicles",
        dest=dest,
        metavar="N",
        type=int,
        default=default,
        help=f"{what} (default: %(default)s)",
    )


def add_out_file(p: argparse.ArgumentParser, what: str) -> None:
    """``--out FILE``: the one output option of a command that writes one file."""
    p.add_argument("--out", type=Path, metavar="FILE", help=f"also write {what} here (atomically)")


def add_common(p: argparse.ArgumentParser) -> None:
    """``--seed`` and ``--quiet``, on every command."""
    p.add_argument("--seed", type=int, help=f"root seed (default {DEFAULT_SEED})")
    p.add_argument("--quiet", action="store_true", help="no progress bars or status lines")
    p.add_argument(
        "--allow-large",
        action="store_true",
        help="run work beyond the limit of about an hour (2e11 vehicle-steps) on purpose",
    )


def at_least(option: str, value: int | None, low: int = 1) -> None:
    """Refuse an integer option below ``low`` (None: not given)."""
    if value is not None and value < low:
        raise BvphysError(f"{option} must be >= {low}, got {value}")


#: Most vehicles (trajectories, trials) one option may ask for per sigma.
MAX_COUNT = 1_000_000
#: Most vehicles a picture shows (per panel of render and view): more are a blur.
MAX_VEHICLES = 10_000


def count(option: str, value: int | None, top: int = MAX_COUNT) -> None:
    """Refuse a count below 1 or above ``top`` (None: not given)."""
    at_least(option, value)
    if value is not None and value > top:
        raise BvphysError(f"{option} must be at most {top}, got {value}")


def threads(option: str, value: int | None) -> None:
    """Refuse a thread or worker count below 1 or above this machine's cores."""
    import os

    count(option, value, os.cpu_count() or 1)


def positive(option: str, value: float | None) -> None:
    """Refuse a non-positive or non-finite number (None: not given)."""
    if value is not None:
        params.positive(option, value)


def non_negative(option: str, values: float | list[float] | None) -> None:
    """Refuse a negative or non-finite number, or any such in a list (None: not given)."""
    if values is None:
        return
    for v in values if isinstance(values, list) else [values]:
        params.non_negative(option, v)


def sigma_range(option: str, values: float | list[float] | None) -> None:
    """Refuse a noise intensity that is negative, not finite or above the model's bound."""
    non_negative(option, values)
    for v in [] if values is None else values if isinstance(values, list) else [values]:
        params.at_most(option, v, params.MAX_SIGMA)


def check_file_out(option: str, path: Path | None) -> None:
    """Refuse an output file path that is a directory, exists and is not a regular file,
    or cannot be written (creates nothing)."""
    if path is None:
        return
    from bvphys.io.files import check_target, check_writable_dir

    if path.is_dir():
        raise BvphysError(f"{option} {path} is a directory; give a file name")
    check_target(path)  # a device, a FIFO or a socket is not ours to replace
    check_writable_dir(path.parent)


#: The training settings a command line may override, by option name.
TRAINING_OPTIONS = ("iterations", "episodes", "backend", "optimizer", "parametrisation")


def training_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The training settings given on the command line (integers checked >= 1)."""
    out: dict[str, Any] = {}
    for key in TRAINING_OPTIONS:
        val = getattr(args, key, None)
        if val is not None:
            if isinstance(val, int):
                at_least(f"--{key}", val)
            out[key] = val
    return out


def check_scheduler(scheduler: str | None) -> None:
    """Reach the Dask scheduler now, before any work (and before anything is written)."""
    if scheduler:
        from bvphys.learn.sweep import make_executor

        make_executor(scheduler, None).close()


def compiled(args: argparse.Namespace, sde: bool = False) -> None:
    """The numba kernels compiled once for this install, before the command's work, with
    one line saying so (none with ``--quiet``; `bvphys.sim.warm.ensure_compiled`); the
    sde backend's too where the command runs it (``--backend sde``, or ``sde``)."""
    from bvphys.sim import warm

    say = None if getattr(args, "quiet", False) else warm._say
    warm.ensure_compiled(say)
    if sde or getattr(args, "backend", None) == "sde":
        warm.ensure_compiled(say, ("sde",))

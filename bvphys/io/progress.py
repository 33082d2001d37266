"""Progress bars (tqdm) that switch themselves off when output is not a terminal."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

T = TypeVar("T")

_QUIET = False


def set_quiet(quiet: bool) -> None:
    """Turn all progress bars off (``--quiet``)."""
    global _QUIET
    _QUIET = quiet


def enabled() -> bool:
    return not _QUIET and sys.stderr.isatty()


def bar(iterable: Iterable[T], desc: str, total: int | None = None, **kw: Any) -> Iterator[T]:
    """Wrap ``iterable`` in a tqdm bar on stderr (with time left), or pass it through."""
    if not enabled():
        yield from iterable
        return
    from tqdm import tqdm

    yield from tqdm(iterable, desc=desc, total=total, leave=False, dynamic_ncols=True, **kw)


def say(msg: str) -> None:
    """A status line on stderr unless quiet."""
    if not _QUIET:
        print(msg, file=sys.stderr, flush=True)


def warn(msg: str) -> None:
    """``bvphys: warning: msg`` on stderr, even when quiet (``--quiet`` silences
    progress, never what a user must know: a result that was thrown away and redone)."""
    print(f"bvphys: warning: {msg}", file=sys.stderr, flush=True)

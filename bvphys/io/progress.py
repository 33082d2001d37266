"""Progress on stderr: tqdm bars on a terminal, and periodic lines when stderr is a file
or a pipe (a log), so a long run piped to a file is never silent for minutes; none with
``--quiet``. Sweep workers show none (their parent's one bar counts their runs)."""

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


#: Seconds between two progress lines when stderr is not a terminal.
EVERY = 15.0


def enabled() -> bool:
    return not _QUIET and sys.stderr.isatty()


def bar(iterable: Iterable[T], desc: str, total: int | None = None, **kw: Any) -> Iterator[T]:
    """Wrap ``iterable`` in a tqdm bar on stderr (with time left); when stderr is not a
    terminal, a line ``desc: k/total (p%), elapsed, about N s left`` every `EVERY`
    seconds instead; nothing when quiet."""
    if _QUIET:
        yield from iterable
        return
    if not sys.stderr.isatty():
        yield from _lines(iterable, desc, total)
        return
    from tqdm import tqdm

    yield from tqdm(iterable, desc=desc, total=total, leave=False, dynamic_ncols=True, **kw)


def _lines(iterable: Iterable[T], desc: str, total: int | None) -> Iterator[T]:
    import time

    t0 = last = time.monotonic()
    for k, item in enumerate(iterable):
        now = time.monotonic()
        if k and now - last >= EVERY:
            last = now
            done = f"{k}/{total} ({100 * k / total:.0f}%)" if total else f"{k}"
            left = f", about {(now - t0) * (total - k) / k:.0f} s left" if total else ""
            print(f"{desc}: {done}, {now - t0:.0f} s{left}", file=sys.stderr, flush=True)
        yield item


def say(msg: str) -> None:
    """A status line on stderr unless quiet."""
    if not _QUIET:
        print(msg, file=sys.stderr, flush=True)


def warn(msg: str) -> None:
    """``bvphys: warning: msg`` on stderr, even when quiet (``--quiet`` silences
    progress, never what a user must know: a result that was thrown away and redone)."""
    print(f"bvphys: warning: {msg}", file=sys.stderr, flush=True)

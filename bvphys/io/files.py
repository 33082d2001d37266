"""Atomic writes and small JSON/CSV helpers.

Every result file is written to a temporary file in the same directory, flushed,
fsync'd and renamed over the target, so a reader (or a killed run) never sees a
half-written file. The file gets the mode a plain ``open`` would give it, ``0o666``
less the user's umask (0644 under the usual 022), not the temporary file's 0600, so
collaborators and workers on a shared file system can read the results.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import tempfile
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.errors import BvphysError

_UMASK_LOCK = threading.Lock()


def file_mode() -> int:
    """``0o666`` less the process's umask: the mode ``open`` gives a new file."""
    with _UMASK_LOCK:  # reading the umask means setting it: keep other threads out
        mask = os.umask(0o022)
        os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w") -> Iterator[Any]:
    """Open a temporary file beside ``path``; on success rename it to ``path``.

    On an exception the temporary file is removed and ``path`` is left untouched.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise BvphysError(
            f"cannot write to {path.parent}: {exc.strerror}; choose a writable --out directory"
        ) from None
    try:
        os.fchmod(fd, file_mode())
        with os.fdopen(fd, mode) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _default(obj: Any) -> Any:
    if hasattr(obj, "to_dict"):  # typed results (bvphys.analysis.evaluate.Evaluation, ...)
        return obj.to_dict()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def to_json_text(data: Any, indent: int | None = 2) -> str:
    """JSON text of ``data`` (numpy arrays and scalars allowed), newline-terminated;
    ``indent=None`` gives compact text (Python's C encoder: many times faster)."""
    return json.dumps(data, indent=indent, default=_default) + "\n"


def write_json(path: str | os.PathLike[str], data: Any, indent: int | None = 2) -> None:
    """Write ``data`` as JSON to ``path`` atomically."""
    text = to_json_text(data, indent)
    with atomic_open(path) as fh:
        fh.write(text)


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_open(path) as fh:
        fh.write(text)


def write_csv(
    path: str | os.PathLike[str], header: Sequence[str], rows: Sequence[Sequence[Any]]
) -> None:
    """Write a CSV file atomically."""
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    writer.writerows(rows)
    write_text(path, buf.getvalue())


def read_json(path: str | os.PathLike[str], what: str = "file") -> Any:
    """Read a JSON file, turning a missing or malformed file into a :class:`BvphysError`."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise BvphysError(f"{what} not found: {path}; check the path") from None
    except OSError as exc:
        raise BvphysError(f"cannot read {what} {path}: {exc.strerror}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise BvphysError(
            f"{what} {path} is not valid JSON (line {exc.lineno}: {exc.msg})"
        ) from None


def check_writable_dir(path: str | os.PathLike[str]) -> Path:
    """Check, creating nothing, that ``path`` is (or can become) a directory files can be
    written in: it is a directory, or does not exist and its nearest existing ancestor is
    a directory where a file can be created (probed with a temporary file, removed at
    once). Returns ``path``; the writers create it when they first write."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise BvphysError(f"output {path} exists and is not a directory; choose another --out")
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise BvphysError(f"output {path} lies inside {probe}, which is not a directory")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".probe.", dir=probe)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise BvphysError(
            f"output directory {path} is not writable ({exc.strerror}); choose another --out"
        ) from None
    return path

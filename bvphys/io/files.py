"""Atomic writes, bounded reads and small JSON/CSV helpers.

Every result file is written to a temporary file in the same directory, flushed,
fsync'd and renamed over the target, so a reader (or a killed run) never sees a
half-written file. The file gets the mode a plain ``open`` would give it, ``0o666``
less the user's umask (0644 under the usual 022), not the temporary file's 0600, so
collaborators and workers on a shared file system can read the results. Only regular
files are bvphys's to replace: a target that exists and is not one (a directory, a
device, a FIFO, a socket) is refused; inside a run (`bvphys.io.rundir`) every path
written is checked to resolve inside the run's directory (`confined`).

Every file read is a regular file, read with a size bound (`read_bounded`: the
largest legitimate file of its kind) and decoded as UTF-8, each failure one line.
"""

from __future__ import annotations

import contextlib
import csv
import errno
import io
import json
import os
import stat
import tempfile
import threading
from collections.abc import Iterator, Sequence
from contextvars import ContextVar
from pathlib import Path
from typing import Any

import numpy as np

from bvphys.errors import BvphysError

_UMASK_LOCK = threading.Lock()
#: The directory of the run in progress (`bvphys.io.rundir.RunDir`), where every
#: path written must resolve; None outside a run.
WRITE_ROOT: ContextVar[Path | None] = ContextVar("bvphys_write_root", default=None)


def confined(root: Path, path: Path) -> Path:
    """``path`` if it resolves inside ``root`` (both resolved, links followed), else a
    one-line refusal: the one check every path a run writes goes through."""
    base = Path(root).resolve()
    target = Path(path).resolve()
    if target != base and base not in target.parents:
        raise BvphysError(f"{path} would be written outside {root}; bvphys writes only inside it")
    return Path(path)


def remove_stale(path: Path) -> None:
    """Remove the temporaries a killed writer of ``path`` left beside it
    (``.NAME.<random>.tmp``): the next start of a command that writes one file."""
    for tmp in Path(path).parent.glob(f".{Path(path).name}.*.tmp"):
        if tmp.is_file() and not tmp.is_symlink():
            tmp.unlink(missing_ok=True)


def check_target(path: Path) -> Path:
    """Refuse an output target that exists and is not a regular file (a directory, a
    device, a FIFO, a socket: not bvphys's to replace), or, inside a run, one that
    would be written outside its directory."""
    root = WRITE_ROOT.get()
    if root is not None:
        confined(root, path)
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise BvphysError(
            f"{path} exists and is not a regular file; bvphys replaces only its own files: "
            "choose another output"
        )
    return path


def file_mode() -> int:
    """``0o666`` less the process's umask: the mode ``open`` gives a new file."""
    with _UMASK_LOCK:  # reading the umask means setting it: keep other threads out
        mask = os.umask(0o022)
        os.umask(mask)
    return 0o666 & ~mask


#: The errors on creating a file that are the environment's failure (a disk that is
#: full or failing, the system out of resources: exit 1); any other (a permission, a
#: read-only or special file system, a path that is no directory) says the user named a
#: directory bvphys may not write: bad input, exit 2.
_FAILURES = (errno.EIO, errno.ENOSPC, errno.EDQUOT, errno.ENOMEM, errno.EMFILE, errno.ENFILE)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w") -> Iterator[Any]:
    """Open a temporary file beside ``path``; on success rename it to ``path``.

    On an exception the temporary file is removed and ``path`` is left untouched.
    """
    path = check_target(Path(path))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        if exc.errno in _FAILURES:
            raise  # the disk's failure (EIO, ENOSPC): exit 1, not the user's input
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


def csv_text(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """CSV text of a header and rows."""
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    writer.writerows(rows)
    return buf.getvalue()


def write_csv(
    path: str | os.PathLike[str], header: Sequence[str], rows: Sequence[Sequence[Any]]
) -> None:
    """Write a CSV file atomically."""
    write_text(path, csv_text(header, rows))


#: The largest file of each kind bvphys reads (bytes), derived from what a legitimate one
#: holds: a scenario's longest lists (10,000 sigmas, paper values or obstacles at about 24
#: bytes a number) four times over; a controller file's parameters (the 1000-neuron
#: steering class's 3 x 1000 numbers, 96 kB) with room for a network of one's own of
#: 100,000 parameters at 32 bytes each; a checkpoint's history: 100,000 iterations (the
#: most a run may take) of rows of at most 2,100 numbers (1000 weights, 1001 parameters,
#: a population's fitness) at 26 bytes each, 5.5 GB; a sweep run's result, one controller
#: and a few numbers.
MAX_BYTES = {
    "scenario": 1 << 20,
    "controller": 4 << 20,
    "run result": 4 << 20,
    "run record": 64 << 10,
    "results manifest": 1 << 20,
    "checkpoint": 6 << 30,
}


def read_bounded(path: str | os.PathLike[str], what: str, limit: int) -> str:
    """The text of ``path``: a regular file of at most ``limit`` bytes, UTF-8; anything
    else (missing, a directory, a device or FIFO, too large, not text) is refused in one
    line, before anything is read from a file that is not regular."""
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise BvphysError(f"{what} not found: {path}; check the path") from None
    except OSError as exc:
        raise BvphysError(f"cannot read {what} {path}: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise BvphysError(f"{what} {path} is not a regular file; give a file")
    if st.st_size > limit:
        raise BvphysError(
            f"{what} {path} is {st.st_size:,} bytes, more than the {limit:,} a {what} can be"
        )
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise BvphysError(f"cannot read {what} {path}: {exc.strerror}") from None
    if len(data) > limit:
        raise BvphysError(f"{what} {path} is more than the {limit:,} bytes a {what} can be")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BvphysError(
            f"{what} {path} is not UTF-8 text (byte {exc.start}); give a text file"
        ) from None


def read_json(path: str | os.PathLike[str], what: str = "file", limit: int | None = None) -> Any:
    """Read a JSON file (bounded as `read_bounded`: ``limit`` bytes, by default the
    bound of its kind ``what``), turning a missing, oversized, non-UTF-8, too deeply
    nested or malformed file into a `BvphysError`."""
    path = Path(path)
    text = read_bounded(path, what, limit or MAX_BYTES.get(what, 16 << 20))
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise BvphysError(
            f"{what} {path} is not valid JSON (line {exc.lineno}: {exc.msg})"
        ) from None
    except RecursionError:
        raise BvphysError(f"{what} {path} nests too deeply to be a {what}") from None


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
        if exc.errno in _FAILURES:
            raise  # the disk's failure (EIO, ENOSPC): exit 1, not the user's input
        raise BvphysError(
            f"output directory {path} is not writable ({exc.strerror}); choose another --out"
        ) from None
    return path

"""The output directory of a run: confined paths, one writer, results as one unit.

What bvphys promises for a directory a command writes (``--out DIR``):

* **Confinement.** Every path written resolves inside ``DIR`` (`confined`, the one
  check), and every name that becomes a path (a scenario's ``name``, a training
  scenario's) is a plain name (`check_name`: letters, digits, ``.``, ``_``, ``-``;
  not empty, not ``.`` or ``..``).
* **One run per directory.** ``DIR/run.json`` records which run owns it (the command,
  the scenario, the seed). Another run is refused with one line naming ``--resume`` or
  a new ``--out``; the same run continues with ``--resume``. A directory that holds
  other files and no run is refused too.
* **One writer.** An advisory lock on ``DIR/.bvphys.lock`` (``filelock``; released by the
  system when the process dies): a second writer is refused with one line.
* **Results as one unit** (`RunDir.commit`). The result files are written under
  temporary names (each fsynced), then a journal naming them is written atomically (the
  commit point), then each is renamed into place and ``manifest.json`` (their SHA-256)
  replaces the journal. A run killed before the commit point leaves the old set; one
  killed after it is rolled forward by the next start in that directory
  (`recover`). Either way a reader finds one set, never a mix; `verify`
  checks the manifest.
* **Clean starts.** The temporaries of a dead run are removed when the next run starts
  in the directory; a start that fails (bad input, a full disk) removes the directory
  it created when nothing of value is in it.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import re
import secrets
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

from filelock import FileLock, Timeout

from bvphys.errors import BvphysError
from bvphys.io.files import (
    WRITE_ROOT,
    atomic_open,
    check_writable_dir,
    confined,
    read_json,
    to_json_text,
    write_json,
)

#: A plain name: what a scenario's ``name`` must be before it becomes a path.
NAME = re.compile(r"^[A-Za-z0-9._-]+$")
#: The files of bvphys's own bookkeeping in a run directory.
OWNER, LOCK, MANIFEST, JOURNAL = "run.json", ".bvphys.lock", "manifest.json", ".commit.json"
#: Suffix of every temporary file bvphys writes (``.NAME.<random>.tmp``).
TEMP_SUFFIX = ".tmp"


def check_name(name: Any, what: str = "name") -> str:
    """``name`` if it is a plain name (module docstring), else a one-line refusal."""
    if not isinstance(name, str) or not NAME.match(name) or name in (".", ".."):
        raise BvphysError(
            f"{what} must be a plain name (letters, digits, '.', '_', '-'; not empty, not "
            f"'.' or '..'), got {name!r}"
        )
    return name


def digest(data: Any) -> str:
    """A short SHA-256 of ``data``'s JSON (a run's settings, for its record)."""
    text = json.dumps(data, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _fsync_dir(path: Path) -> None:
    """Make the renames in ``path`` durable; a file system that cannot sync a directory
    says EINVAL (or ENOTSUP), which is no failure; any other error (EIO) is one."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    except OSError as exc:
        if exc.errno not in (errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
            raise
    finally:
        os.close(fd)


def stale_temporaries(root: Path) -> list[Path]:
    """bvphys's temporary files in ``root`` and below (``.NAME.<random>.tmp``)."""
    return [
        p
        for p in Path(root).rglob(f".*{TEMP_SUFFIX}")
        if p.is_file() and not p.is_symlink() and p.name.count(".") >= 3
    ]


def _journal_entries(root: Path) -> dict[str, dict[str, str]] | None:
    """The commit journal's entries as `RunDir.commit` writes them (each result
    inside ``root``, its temporary the result's own temporary beside it), or None for a
    journal that is not one: it is written atomically, so a torn or foreign journal was
    never bvphys's, and it names nothing to move (not a file from elsewhere)."""
    try:
        doc = read_json(root / JOURNAL, "commit journal")
    except BvphysError:
        return None
    entries = doc.get("files") if isinstance(doc, dict) else None
    if not isinstance(entries, dict):
        return None
    for name, item in entries.items():
        if not isinstance(item, dict) or not all(
            isinstance(item.get(k), str) for k in ("tmp", "sha256")
        ):
            return None
        try:
            final = confined(root, root / name)
            tmp = confined(root, root / item["tmp"])
        except BvphysError:
            return None
        prefix = f".{final.name}."
        if (
            tmp.parent != final.parent
            or not tmp.name.startswith(prefix)
            or not tmp.name.endswith(TEMP_SUFFIX)
            or tmp.is_symlink()
        ):
            return None
    return entries


def recover(root: Path) -> None:
    """Finish or undo what a killed run left in ``root`` (hold its lock): a journal is
    rolled forward (its files renamed into place where their temporaries are whole,
    then the manifest written), and the other temporaries are removed."""
    root = Path(root)
    journal = root / JOURNAL
    if journal.is_file():
        entries = _journal_entries(root)
        if entries is not None:
            done: dict[str, str] = {}
            for name, item in entries.items():
                final, tmp = root / name, root / item["tmp"]
                if tmp.is_file() and _sha256(tmp) == item["sha256"]:
                    os.replace(tmp, final)
                if final.is_file() and _sha256(final) == item["sha256"]:
                    done[name] = item["sha256"]
            if len(done) == len(entries):
                write_json(root / MANIFEST, {"files": done})
        journal.unlink(missing_ok=True)
    for tmp in stale_temporaries(root):
        tmp.unlink(missing_ok=True)


def verify(root: Path) -> dict[str, str]:
    """The manifest of ``root``'s results, every file checked against its SHA-256; a
    missing or mismatching file is refused with one line."""
    root = Path(root)
    doc = read_json(root / MANIFEST, "results manifest")
    files = doc.get("files") if isinstance(doc, dict) else None
    if not isinstance(files, dict):
        raise BvphysError(f"{root / MANIFEST} is not a bvphys results manifest")
    for name, digest in files.items():
        path = confined(root, root / name)
        if not path.is_file() or _sha256(path) != digest:
            raise BvphysError(
                f"{path} does not match {root / MANIFEST}: the results were changed or are "
                "incomplete; run again with --resume"
            )
    return dict(files)


class RunDir:
    """A run's output directory (module docstring), as a context manager.

    Args:
        root: the directory the user named.
        owner: what identifies the run (command, scenario, seed, ...): a run with
            another owner is refused; with ``resume`` the same one continues.
        resume: continue the run ``root`` holds (refused when it holds another, or
            none).
        known: files that mark a run of this kind written before run records.
    """

    def __init__(
        self,
        root: Path,
        owner: Mapping[str, Any],
        resume: bool = False,
        known: tuple[str, ...] = (),
    ) -> None:
        self.root = Path(root)
        self.owner = dict(owner)
        self.resume = resume
        #: files whose presence marks a run of this kind made before run records (a
        #: training's checkpoint): resumed on that run's own checks
        self.known = known
        self._lock: FileLock | None = None
        self._created: list[Path] = []
        self._token: Any = None

    # -- opening ------------------------------------------------------------------------
    def __enter__(self) -> RunDir:
        root = check_writable_dir(self.root)
        self._check_owner(before=True)
        probe = root
        while not probe.exists():
            self._created.append(probe)
            probe = probe.parent
        try:
            root.mkdir(parents=True, exist_ok=True)
            self._lock = FileLock(str(root / LOCK))
            self._lock.acquire(timeout=0)
        except Timeout:
            self._lock = None
            raise BvphysError(
                f"another bvphys run is writing to {root}; wait for it to finish or choose "
                "another --out"
            ) from None
        except BaseException:
            self._remove_created()
            raise
        try:
            recover(root)
            self._check_owner(before=False)
            write_json(root / OWNER, self.owner)
        except BaseException:
            self.close(failed=True)
            raise
        self._token = WRITE_ROOT.set(root)
        return self

    def _check_owner(self, before: bool) -> None:
        """Refuse a directory that holds another run (or, before the lock is taken,
        files and no run at all); ``resume`` needs the same run there."""
        root = self.root
        if not root.is_dir():
            if self.resume:
                raise BvphysError(f"there is no run to resume in {root}; start it without --resume")
            return
        owner_file = root / OWNER
        if owner_file.is_file():
            saved = read_json(owner_file, "run record")
            if not isinstance(saved, dict):
                raise BvphysError(f"{owner_file} is not a bvphys run record; choose another --out")
            if saved != self.owner:
                what = ", ".join(f"{k} {saved.get(k)!r}" for k in ("command", "scenario", "seed"))
                raise BvphysError(
                    f"{root} holds another run ({what}); choose another --out (bvphys never "
                    "replaces a run's results)"
                )
            if not self.resume and before:
                raise BvphysError(
                    f"{root} already holds this run's results; run the same command with "
                    "--resume to continue it, or choose another --out"
                )
            return
        if self.resume and any((root / k).is_file() for k in self.known):
            return
        if self.resume:
            raise BvphysError(f"there is no run to resume in {root}; start it without --resume")
        ours = {LOCK}
        others = [p.name for p in root.iterdir() if p.name not in ours]
        if before and others:
            raise BvphysError(
                f"{root} is not empty and holds no bvphys run ({others[0]!r} is there); "
                "choose an empty or new --out"
            )

    # -- writing ------------------------------------------------------------------------
    def path(self, *parts: str) -> Path:
        """``root / parts...``, confined to the root."""
        return confined(self.root, self.root.joinpath(*parts))

    def commit(self, files: Mapping[str, str | bytes]) -> None:
        """Write the result files (name relative to the root -> content) as one unit
        (module docstring)."""
        root = self.root
        token = secrets.token_hex(4)
        entries: dict[str, dict[str, str]] = {}
        for name, content in files.items():
            final = self.path(name)
            final.parent.mkdir(parents=True, exist_ok=True)
            tmp = final.parent / f".{final.name}.{token}{TEMP_SUFFIX}"
            data = content.encode() if isinstance(content, str) else content
            with open(tmp, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            entries[name] = {
                "tmp": str(tmp.relative_to(root)),
                "sha256": hashlib.sha256(data).hexdigest(),
            }
        with atomic_open(root / JOURNAL) as fh:  # the commit point
            fh.write(to_json_text({"files": entries}))
        for name, item in entries.items():
            os.replace(root / item["tmp"], self.path(name))
        _fsync_dir(root)
        manifest = {name: item["sha256"] for name, item in entries.items()}
        with atomic_open(root / MANIFEST) as fh:
            fh.write(to_json_text({"files": manifest}))
        (root / JOURNAL).unlink(missing_ok=True)

    # -- closing ------------------------------------------------------------------------
    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close(failed=exc is not None)

    def close(self, failed: bool = False) -> None:
        """Release the lock; after a failure, first finish a commit that passed its
        commit point and remove the other temporaries (`recover`), then remove what
        this run created when nothing but bvphys's bookkeeping is in it. The lock and
        the write root are released whatever happens (a recovery the disk refuses is
        left, journal and all, to the next start)."""
        try:
            if failed and self._lock is not None and self.root.is_dir():
                with contextlib.suppress(OSError, BvphysError):
                    recover(self.root)
        finally:
            if self._lock is not None:
                self._lock.release()
                self._lock = None
            if self._token is not None:
                WRITE_ROOT.reset(self._token)
                self._token = None
        if failed:
            self._remove_created()

    def _remove_created(self) -> None:
        """Remove the directories this run created, where they hold nothing of value."""
        for d in self._created:
            if not d.is_dir():
                continue
            left = [p for p in d.iterdir() if p.name not in (OWNER, LOCK)]
            if left:
                return
            for name in (OWNER, LOCK):
                (d / name).unlink(missing_ok=True)
            with contextlib.suppress(OSError):
                d.rmdir()


@contextlib.contextmanager
def run_dir(
    root: Path, owner: Mapping[str, Any], resume: bool = False, known: tuple[str, ...] = ()
) -> Iterator[RunDir]:
    """``with run_dir(out, owner, resume) as rd:`` — `RunDir`."""
    with RunDir(root, owner, resume, known) as rd:
        yield rd

"""A copy of the committed tree for a pass of ``.ci/mutation`` that needs its own
configuration (mutmut reads ``[tool.mutmut]`` from the working directory's
pyproject.toml): every tracked file as it is in the working tree, and, with ``--table
FILE``, pyproject.toml's ``[tool.mutmut]`` table replaced by FILE's.

    python .ci/mutation_copy.py DIR [--table .ci/mutation_kernels.toml]
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
from pathlib import Path

HEAD = re.compile(r"^\[tool\.mutmut\]$", re.M)


def copy_tree(target: Path, table: Path | None = None) -> None:
    """Copy the tracked files into ``target`` (created), with ``table`` as its mutmut
    configuration if given."""
    files = subprocess.run(["git", "ls-files", "-z"], capture_output=True, check=True).stdout.split(
        b"\0"
    )
    for name in filter(None, files):
        src = Path(name.decode())
        if src.is_file():
            dst = target / src
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    if table is not None:
        path = target / "pyproject.toml"
        text = path.read_text()
        new = table.read_text()
        new = new[HEAD.search(new).start() :]  # type: ignore[union-attr]
        start = HEAD.search(text).start()  # type: ignore[union-attr]
        after = re.search(r"^\[tool\.(?!mutmut\])", text[start + 1 :], re.M)
        end = after.start() + start + 1 if after else len(text)
        path.write_text(text[:start] + new + "\n" + text[end:])


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("target", type=Path)
    ap.add_argument("--table", type=Path, default=None)
    args = ap.parse_args()
    copy_tree(args.target, args.table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The ``bvphys`` command line: :func:`main`.

Every user error is one line on stderr (``bvphys: error: ...``) and exit code 2, with
nothing written; results are written atomically.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from bvphys.errors import BvphysError


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: returns the exit code (0 ok, 2 bad input)."""
    from bvphys.cli.parser import build_parser
    from bvphys.io import progress

    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        progress.set_quiet(getattr(args, "quiet", False))
        return int(args.func(args))
    except BvphysError as exc:
        print(f"bvphys: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("bvphys: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

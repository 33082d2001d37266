"""The ``bvphys`` command line: `main`.

Every failure is one line on stderr (``bvphys: error: ...``), no traceback, and an exit
code that says whose it is:

- `0`: done
- `1`: the environment failed: the disk is full or read-only, a permission, out of memory, a
  worker lost; or bvphys itself (an internal error: please report it)
- `2`: bad input: an option, a scenario, a file; nothing was created
- `130`: interrupted (Ctrl-C)

``BVPHYS_TRACEBACK=1`` shows the traceback of an unexpected error instead. Results are
committed as one unit (`bvphys.io.rundir`).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from bvphys.errors import BvphysError


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: returns the exit code (module docstring: 0 ok, 1 the environment
    failed, 2 bad input)."""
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
        return _say(str(exc), 2)
    except KeyboardInterrupt:
        print("bvphys: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        return _say("out of memory: ask for fewer vehicles, steps or frames", 1)
    except OSError as exc:
        where = f" ({exc.filename})" if exc.filename else ""
        return _say(f"{exc.strerror or exc}{where}; check the disk and its permissions", 1)
    except RecursionError:
        return _say("an input nests too deeply to be bvphys's", 2)
    except Exception as exc:  # noqa: BLE001 - a bug: one line, unless asked for the trace
        if os.environ.get("BVPHYS_TRACEBACK"):
            raise
        return _say(f"internal error ({type(exc).__name__}: {exc}); please report it", 1)


def _say(message: str, code: int) -> int:
    """Print ``bvphys: error: message`` as one line and return ``code``."""
    line = " ".join(message.split())
    print(f"bvphys: error: {line}", file=sys.stderr)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

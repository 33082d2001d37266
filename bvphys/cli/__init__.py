"""The ``bvphys`` command line (the top layer: it may import every other package).

Modules: ``main`` (the entry point, error handling), ``parser`` (assembles the commands),
``commands`` (one module per command: its options and its run), ``args`` (argument
helpers and validators), ``showing`` (what ``render`` and ``view`` share).
"""

from bvphys.cli.main import main

__all__ = ["main"]

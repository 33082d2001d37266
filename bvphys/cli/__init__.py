"""The ``bvphys`` command line (the top layer: it may import every other package).

Modules: ``main`` (the entry point, error handling), ``parser`` (commands and options),
``args`` (argument helpers), and the command handlers by theme: ``run`` (run,
evaluate), ``learning`` (train, sweep, baseline, reproduce), ``media`` (render, view,
bench).
"""

from bvphys.cli.main import main

__all__ = ["main"]

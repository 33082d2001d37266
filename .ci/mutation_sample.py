"""Print a seeded sample of a pass's mutant names (``.ci/mutation`` runs them).

Every mutant of the modules in ``--config``'s ``[tool.mutmut] only_mutate`` (default
``.ci/mutation_kernels.toml``: the kernel pass; ``pyproject.toml`` for the fast tier's
reference pass) is listed the way mutmut names it (mutmut's own generator, in the
mutation environment); ``--per-module`` of each module are drawn without replacement
with ``numpy.random.default_rng(35)`` (the issue's number), so a rerun draws the same
sample.

    python .ci/mutation_sample.py [--per-module N] [--config FILE]
"""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

import numpy as np
from mutmut.mutation.file_mutation import mutate_file_contents

CONFIG = Path(__file__).with_name("mutation_kernels.toml")


def names(path: str) -> list[str]:
    module = path.removesuffix(".py").replace("/", ".")
    mutated = mutate_file_contents(path, Path(path).read_text())
    return [f"{module}.{n}" for n in mutated.mutant_names]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--per-module", type=int, default=10)
    ap.add_argument("--config", type=Path, default=CONFIG)
    args = ap.parse_args()
    rng = np.random.default_rng(35)
    for path in tomllib.loads(args.config.read_text())["tool"]["mutmut"]["only_mutate"]:
        every = names(path)
        k = min(args.per_module, len(every))
        for i in sorted(rng.choice(len(every), size=k, replace=False)):
            print(every[i])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Planted kernel-only errors (issue 35): each is written into a copy of the compiled
kernels' source (the numpy reference untouched), and the default run's kernel tests
(``test_differential.py``, ``test_kernels.py``) are run on that copy: at least two of
them must fail.

The copy compiles its kernels afresh (about three minutes each), so this is ``pytest -m
slow`` only. Deterministic: the differential tests draw their examples derandomized.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: name -> (kernel file, the text, what it becomes, how often it occurs)
PLANTS = {
    # the sde step's noise-slope term (Ito drift of a state-dependent noise), shared by
    # the SIMD and the scalar kernels
    "sde noise slope": ("scalar.py", "dsg = sig * nc1", "dsg = -sig * nc1", 1),
    # the sensors' affine noise, SIMD kernels
    "affine sensor noise": (
        "simd.py",
        "rl = sl + scale * (nc0 + nc1 * sl) * el",
        "rl = sl + scale * (nc0 - nc1 * sl) * el",
        1,
    ),
    # the stimulus's off-diagonal A term at the left sensor, SIMD kernels
    "off-diagonal A": (
        "simd.py",
        "qa = 1.0 + eta * (a11 * dx * dx + 2.0 * a12 * dx * dy + a22 * dy * dy)",
        "qa = 1.0 + eta * (a11 * dx * dx + a12 * dx * dy + a22 * dy * dy)",
        1,
    ),
    # the long Horner loop cut to 13 terms: RBFs of more than 13 centres lose terms
    "Horner beyond 12 centres": ("simd.py", ", NMAX)", ", SHORT + 1)", 2),
    # the recurrent vehicle's carry of its last turn into the integrators, negated
    "recurrent turn carry": (
        "recurrent.py",
        "q = q + sc[AN * CHUNK + i] * sc[TURN * CHUNK + i]",
        "q = q - sc[AN * CHUNK + i] * sc[TURN * CHUNK + i]",
        1,
    ),
}

DEFAULT_TESTS = [
    "tests/kernels/test_differential.py",
    "tests/kernels/test_kernels.py",
    "tests/kernels/test_recurrent_kernel.py",
]


def _copy(dest: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc")
    for part in ("bvphys", "tests"):
        shutil.copytree(ROOT / part, dest / part, ignore=ignore)
    shutil.copy2(ROOT / "pyproject.toml", dest / "pyproject.toml")


@pytest.mark.slow
@pytest.mark.parametrize("plant", list(PLANTS))
def test_a_planted_kernel_error_fails_two_default_tests(plant: str, tmp_path: Path) -> None:
    name, old, new, count = PLANTS[plant]
    _copy(tmp_path)
    src = tmp_path / "bvphys" / "kernels" / name
    text = src.read_text()
    assert text.count(old) == count, f"the plant's text is not in {name} as expected"
    src.write_text(text.replace(old, new))
    res = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *DEFAULT_TESTS],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    failed = re.search(r"(\d+) failed", res.stdout)
    n = int(failed.group(1)) if failed else 0
    print(f"{plant}: {n} default tests failed")
    assert n >= 2, res.stdout[-3000:]

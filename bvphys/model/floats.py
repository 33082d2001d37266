"""The float64 contract: every numeric input is cast to float64 at the boundary, here.

The model computes in float64 throughout (MODEL.md). NumPy 2 keeps float32 where every
operand is float32 or a Python scalar (NEP 50), so a float32 position, reading or
weight that entered uncast would make part of a run float32 and move its numbers. Every
public entry of the numeric core casts its array inputs with `as_float64`, one function
(``tests/model/test_float64.py`` drives each entry with float32 and integer inputs and
asserts float64 results equal to the float64 inputs' bit for bit), so that no caller
needs an argument about promotion.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def as_float64(x: Any) -> FloatArray:
    """``x`` as a float64 array (no copy if it is one already); any shape."""
    return np.asarray(x, dtype=np.float64)

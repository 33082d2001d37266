"""exp, log, tanh, sin and cos that the compiler can vectorise, for the SIMD kernels.

PyPI's llvmlite has no vector maths library, so a loop that calls ``math.exp`` or
``math.sin`` stays scalar: one libm call per element. The functions here are plain
arithmetic (a reduction, a polynomial, a power of two built from bits), so LLVM turns a
loop over vehicles into AVX/AVX-512 code. They are inlined into their caller.

Accuracy (tested against numpy in ``tests/test_vecmath.py``):

- `vexp`: ``x = n ln2 + r`` with ``|r| <= ln2 / 2`` (Cody-Waite, ``ln2`` in two
  parts), ``e^r`` by its Taylor polynomial of degree 13 (truncation below
  ``0.347^14 / 14! = 3e-18``), times ``2^n`` assembled from the exponent bits. About 1
  ulp for ``-708 <= x <= 709``; arguments outside are clamped to that range (callers keep
  their arguments well inside it).
- `vsincos`: ``x = n pi/2 + r`` with ``|r| <= pi/4`` (Cody-Waite, ``pi/2`` in three
  parts of 33 bits so ``n * part`` is exact for ``|n| < 2^20``, i.e. ``|x| < 1.6e6``), then
  the Taylor polynomials of sin (to ``r^15``) and cos (to ``r^16``): truncation below
  ``(pi/4)^17 / 17! = 5e-17``; the quadrant ``n mod 4`` picks and signs them. About 1-2
  ulp in that range; headings in the simulations stay far inside it.
- `vlog`: ``x = 2^e m`` with ``m`` in ``[sqrt(1/2), sqrt(2))`` (from the exponent
  bits), ``ln m = 2 atanh(f)``, ``f = (m - 1) / (m + 1)``, ``|f| <= 0.1716``, by its odd
  series to ``f^23`` (truncation below ``0.1716^25 / 25 = 3e-21`` relative), plus ``e ln2``
  in two parts. About 1 ulp for positive normal ``x`` (the Box-Muller transform of the
  step noise takes it on ``[2^-53, 1]``).
- `vtanh`: ``(1 - t) / (1 + t)``, ``t = e^(-2|x|)`` by `vexp`, signed as ``x``: within
  1e-16 absolute (near 0 the error is ``t``'s rounding, as ``1 - t`` is exact there), a
  few ulp elsewhere (the recurrent vehicle's kernel, whose features and gates are tanh).

Rounding to an integer uses the shifter ``1.5 * 2^52``: ``(y + S) - S`` rounds ``y`` to
the nearest integer in IEEE arithmetic, and the integer sits in the low bits of
``y + S``. This needs strict IEEE evaluation, so kernels using these functions allow
only floating-point contraction (FMA), never reassociation: ``fastmath={"contract"}``.
"""

from __future__ import annotations

import math
import struct
from typing import Any

from llvmlite import ir
from numba import config, njit, types
from numba.extending import intrinsic

#: Compiler flags for every kernel built on these functions: FMA contraction only, and
#: numpy's error model (a division by zero gives inf, no exception branch in the loop).
FLAGS: dict[str, Any] = {"fastmath": {"contract"}, "error_model": "numpy", "cache": True}
#: FLAGS without reference counting: for kernels whose loops pass arrays to inlined
#: helpers (the counting calls would otherwise sit in the loop and block vectorisation;
#: numba removes them only after LLVM's vectoriser has run). Such kernels allocate nothing.
NO_NRT: dict[str, Any] = {**FLAGS, "_nrt": False}

_SHIFT = 6755399441055744.0  # 1.5 * 2**52: adding and subtracting it rounds to an integer
_LOG2E = 1.4426950408889634  # 1 / ln 2
_LN2_HI = 6.93147180369123816490e-01  # ln 2, leading 32 bits (n * _LN2_HI exact)
_LN2_LO = 1.90821492927058770002e-10  # ln 2 - _LN2_HI
_EXP_MAX = 709.0  # exp(709) < the largest double
_EXP_MIN = -708.0  # exp(-708) > the smallest normal double
_2_OVER_PI = 0.63661977236758134308
_PIO2_1 = 1.57079632673412561417e00  # pi/2, first 33 bits
_PIO2_2 = 6.07710050630396597660e-11  # next 33 bits
_PIO2_3 = 2.02226624871116645580e-21  # pi/2 - _PIO2_1 - _PIO2_2, leading bits

_SQRT2 = 1.4142135623730951
_MANT = (1 << 52) - 1  # the mantissa bits of a double
_ONE_BITS = 1023 << 52  # the bits of 1.0: exponent 0

# Taylor coefficients 1/k!, k = 0..16.
_F = [1.0 / math.factorial(k) for k in range(17)]
E2, E3, E4, E5, E6, E7, E8, E9, E10, E11, E12, E13 = _F[2:14]
S3, S5, S7, S9, S11, S13, S15 = (-_F[3], _F[5], -_F[7], _F[9], -_F[11], _F[13], -_F[15])
C2, C4, C6, C8, C10, C12, C14, C16 = (
    -_F[2],
    _F[4],
    -_F[6],
    _F[8],
    -_F[10],
    _F[12],
    -_F[14],
    _F[16],
)


# The two typers run inside numba's compiler only (the mutation run's Python source uses
# the twins below instead), so they are not mutated: a wrong bitcast would break every
# compiled kernel test.
def _f64_bits_typer(typingctx: Any, x: Any) -> Any:  # pragma: no mutate block
    """The IEEE bit pattern of a float64 as an int64 (an LLVM bitcast, no conversion)."""
    sig = types.int64(types.float64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.bitcast(args[0], ir.IntType(64))

    return sig, codegen


def _bits_f64_typer(typingctx: Any, x: Any) -> Any:  # pragma: no mutate block
    """The float64 whose IEEE bit pattern is the int64 ``x``."""
    sig = types.float64(types.int64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


_f64_bits: Any = intrinsic(_f64_bits_typer)
_bits_f64: Any = intrinsic(_bits_f64_typer)

# Under NUMBA_DISABLE_JIT the kernels run as Python (the mutation run, .ci/mutation): an
# intrinsic cannot, so the two bitcasts get Python twins there.
if config.DISABLE_JIT:  # type: ignore[attr-defined]
    _MASK64 = (1 << 64) - 1

    def _f64_bits(x: float) -> int:
        """Python twin of the bitcast: the int64 whose bits are the float64 ``x``."""
        return int(struct.unpack("<q", struct.pack("<d", float(x)))[0])

    def _bits_f64(b: int) -> float:
        """Python twin of the bitcast: ``b`` wrapped to 64 bits, as a float64 (numba's
        int64 arithmetic wraps; Python's integers do not)."""
        return float(struct.unpack("<d", struct.pack("<Q", int(b) & _MASK64))[0])


def vexp(x: float) -> float:
    """``e^x``, about 1 ulp, for ``x`` clamped to ``[-708, 709]``."""
    x = min(max(x, _EXP_MIN), _EXP_MAX)
    t = x * _LOG2E + _SHIFT
    n = t - _SHIFT
    r = (x - n * _LN2_HI) - n * _LN2_LO
    p = E13
    p = p * r + E12
    p = p * r + E11
    p = p * r + E10
    p = p * r + E9
    p = p * r + E8
    p = p * r + E7
    p = p * r + E6
    p = p * r + E5
    p = p * r + E4
    p = p * r + E3
    p = p * r + E2
    p = p * r + 1.0
    p = p * r + 1.0
    # 2^n: the low bits of t hold n (two's complement); shift it into the exponent field.
    return p * _bits_f64((_f64_bits(t) + 1023) << 52)


vexp = njit(**FLAGS)(vexp)


def vtanh(x: float) -> float:
    """``tanh x`` from `vexp`: ``(1 - t) / (1 + t)`` with ``t = e^(-2 |x|)``, signed as
    ``x``; within 1e-16 absolute of libm (``1 - t`` is exact near 0, so the error there is
    ``t``'s rounding; elsewhere a few ulp), and +-1 for ``|x| > 354``."""
    t = vexp(-2.0 * abs(x))
    y = (1.0 - t) / (1.0 + t)
    return y if x >= 0.0 else -y


vtanh = njit(**FLAGS)(vtanh)


def vsincos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)``, about 1-2 ulp for ``|x| < 1.6e6``."""
    t = x * _2_OVER_PI + _SHIFT
    n = t - _SHIFT
    r = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3
    q = _f64_bits(t) & 3
    r2 = r * r
    ps = S15
    ps = ps * r2 + S13
    ps = ps * r2 + S11
    ps = ps * r2 + S9
    ps = ps * r2 + S7
    ps = ps * r2 + S5
    ps = ps * r2 + S3
    sn = r + r * r2 * ps
    pc = C16
    pc = pc * r2 + C14
    pc = pc * r2 + C12
    pc = pc * r2 + C10
    pc = pc * r2 + C8
    pc = pc * r2 + C6
    pc = pc * r2 + C4
    pc = pc * r2 + C2
    cs = 1.0 + r2 * pc
    # quadrant q: sin x = sin r, cos r, -sin r, -cos r; cos x = cos r, -sin r, -cos r, sin r
    s_out = cs if q & 1 else sn
    c_out = sn if q & 1 else cs
    if q & 2:
        s_out = -s_out
    if (q + 1) & 2:
        c_out = -c_out
    return s_out, c_out


vsincos = njit(**FLAGS)(vsincos)


def vlog(x: float) -> float:
    """``ln x``, about 1 ulp, for positive normal ``x`` (module docstring)."""
    bits = _f64_bits(x)
    e = (bits >> 52) - 1023
    m = _bits_f64((bits & _MANT) | _ONE_BITS)  # in [1, 2)
    big = m > _SQRT2
    m = 0.5 * m if big else m
    e = e + 1 if big else e
    f = (m - 1.0) / (m + 1.0)
    s = f * f
    p = 1.0 / 23.0
    p = p * s + 1.0 / 21.0
    p = p * s + 1.0 / 19.0
    p = p * s + 1.0 / 17.0
    p = p * s + 1.0 / 15.0
    p = p * s + 1.0 / 13.0
    p = p * s + 1.0 / 11.0
    p = p * s + 1.0 / 9.0
    p = p * s + 1.0 / 7.0
    p = p * s + 1.0 / 5.0
    p = p * s + 1.0 / 3.0
    fe = float(e)
    return fe * _LN2_HI + (2.0 * f + (2.0 * f * s * p + fe * _LN2_LO))


vlog = njit(**FLAGS)(vlog)


def vlog_array(x: Any, out: Any) -> None:
    """``out[i] = vlog(x[i])`` for 1-D arrays (tests, benchmarks)."""
    for i in range(x.shape[0]):
        out[i] = vlog(x[i])


vlog_array = njit(**FLAGS)(vlog_array)


def vexp_array(x: Any, out: Any) -> None:
    """``out[i] = vexp(x[i])`` for 1-D arrays (tests, benchmarks)."""
    for i in range(x.shape[0]):
        out[i] = vexp(x[i])


vexp_array = njit(**FLAGS)(vexp_array)


def vtanh_array(x: Any, out: Any) -> None:
    """``out[i] = vtanh(x[i])`` for 1-D arrays (tests, benchmarks)."""
    for i in range(x.shape[0]):
        out[i] = vtanh(x[i])


vtanh_array = njit(**FLAGS)(vtanh_array)


def vsincos_array(x: Any, s_out: Any, c_out: Any) -> None:
    """``s_out[i], c_out[i] = vsincos(x[i])`` for 1-D arrays (tests, benchmarks)."""
    for i in range(x.shape[0]):
        s, c = vsincos(x[i])
        s_out[i] = s
        c_out[i] = c


vsincos_array = njit(**FLAGS)(vsincos_array)

"""Logarithm and two-argument arctangent that a compiler can vectorize.

The system matrix of the panel method needs one ``ln r**2`` per node pair and one angle per panel
and node. The C library's ``log`` and ``atan2`` are opaque calls that keep a loop scalar; these
versions are straight-line arithmetic (a bit cast, a division, a polynomial and a few selects), so
that Numba compiles a loop over them to SIMD code. Both are accurate to a few units in the last
place for the arguments the panel method gives them (finite, and for ``log`` positive and normal);
``tests/test_airfoil_panel.py`` checks them against NumPy.

The polynomial coefficients are not typed in: they are Chebyshev interpolants, computed at import,
of the smooth functions left after the range reduction, converted to powers of the interval's
scaled variable ``s`` in [-1, 1]:

- ``ln m = 2 u F(u**2)`` with ``u = (m - 1) / (m + 1)``, ``m`` in [sqrt(1/2), sqrt(2)), and
  ``F(w) = atanh(sqrt(w)) / sqrt(w)``;
- ``atan t = t G(t**2)`` for ``|t| <= tan(pi / 8)`` with ``G(z) = atan(sqrt(z)) / sqrt(z)``; larger
  ``t`` in [0, 1] use ``atan t = pi / 4 + atan((t - 1) / (t + 1))``.

Both are Numba functions meant to be inlined into other compiled code (this module imports
Numba; the panel solver imports it only when it first solves).
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic
from numpy.polynomial import Chebyshev, Polynomial

SQRT2 = math.sqrt(2.0)
LN2_HI = 0.6931471803691238  # ln 2 split so that e * LN2_HI is exact for |e| < 2**20
LN2_LO = 1.9082149292705877e-10
TAN_PI_8 = math.tan(math.pi / 8.0)
W_MAX = ((SQRT2 - 1.0) / (SQRT2 + 1.0)) ** 2  # largest u**2 of the logarithm
Z_MAX = TAN_PI_8**2  # largest t**2 of the arctangent
LOG_DEGREE = 9  # Chebyshev coefficients fall by about 1/134 (log) and 1/25 (atan) per degree
ATAN_DEGREE = 12


def _series(f, top: float, degree: int) -> tuple[float, ...]:
    """Coefficients (highest power first) in ``s = 2 x / top - 1`` of ``f`` on ``[0, top]``."""
    cheb = Chebyshev.interpolate(f, degree, domain=[0.0, top])
    power = Chebyshev(cheb.coef).convert(kind=Polynomial)  # the same series, in s
    return tuple(float(c) for c in power.coef[::-1])


def _atanh_ratio(w: np.ndarray) -> np.ndarray:
    r = np.sqrt(w)
    return np.where(w > 0, np.arctanh(r) / np.where(r > 0, r, 1.0), 1.0)


def _atan_ratio(z: np.ndarray) -> np.ndarray:
    r = np.sqrt(z)
    return np.where(z > 0, np.arctan(r) / np.where(r > 0, r, 1.0), 1.0)


LOG_COEF = _series(_atanh_ratio, W_MAX, LOG_DEGREE)
ATAN_COEF = _series(_atan_ratio, Z_MAX, ATAN_DEGREE)


def _estrin(coef: list[float]) -> str:
    """Estrin's scheme for ``sum coef[k] s**k`` (lowest power first) as an expression in the
    powers ``s0 = s``, ``s1 = s**2``, ``s2 = s**4``, ..."""
    if len(coef) == 1:
        return repr(coef[0])
    half = 1 << ((len(coef) - 1).bit_length() - 1)  # the largest power of two below len(coef)
    level = half.bit_length() - 1  # s**half is s{level}
    return f"({_estrin(coef[:half])} + s{level} * {_estrin(coef[half:])})"


def _polynomial(coef: tuple[float, ...]):
    """A Python function ``p(s)`` evaluating the polynomial (highest power first) by Estrin's
    scheme, a shallow tree of multiply-adds, with the coefficients written into its code as
    constants so that the compiler sees straight-line arithmetic."""
    low_first = list(coef[::-1])
    levels = max(1, (len(low_first) - 1).bit_length())
    lines = ["def p(s):", "    s0 = s"]
    lines += [f"    s{j} = s{j - 1} * s{j - 1}" for j in range(1, levels)]
    lines.append(f"    return {_estrin(low_first)}")
    namespace: dict = {}
    exec("\n".join(lines) + "\n", namespace)  # noqa: S102 - code built from our own numbers
    return namespace["p"]


@intrinsic
def _bits(typingctx, x):
    """The IEEE bit pattern of a float64 as an int64."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _float(typingctx, i):
    """The float64 whose bit pattern is the int64 ``i``."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


_JIT = {"inline": "always", "error_model": "numpy", "fastmath": {"contract"}}
_log_series = njit(**_JIT)(_polynomial(LOG_COEF))
_atan_series = njit(**_JIT)(_polynomial(ATAN_COEF))
_W_SCALE = 2.0 / W_MAX
_Z_SCALE = 2.0 / Z_MAX


@njit(**_JIT)
def log_positive(x: float) -> float:
    """Natural logarithm of a positive, normal, finite float."""
    bits = _bits(x)
    e = (bits >> 52) - 1023
    m = _float((bits & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)  # x = 2**e m, m in [1, 2)
    big = m > SQRT2
    m = m * 0.5 if big else m
    e = e + 1 if big else e
    u = (m - 1.0) / (m + 1.0)
    ef = float(e)
    return ef * LN2_HI + (2.0 * u * _log_series(u * u * _W_SCALE - 1.0) + ef * LN2_LO)


@njit(**_JIT)
def atan2(y: float, x: float) -> float:
    """Angle of the point (x, y) in [-pi, pi], as ``math.atan2`` for finite input."""
    ax, ay = abs(x), abs(y)
    hi = max(ax, ay)
    lo = min(ax, ay)
    hi = hi if hi > 0.0 else 1.0  # atan2(0, 0) = 0
    big = lo > TAN_PI_8 * hi  # t = lo / hi above tan(pi / 8): reduce about t = 1
    t = (lo - hi if big else lo) / (lo + hi if big else hi)
    r = t * _atan_series(t * t * _Z_SCALE - 1.0) + (0.25 * math.pi if big else 0.0)
    r = 0.5 * math.pi - r if ay > ax else r
    r = math.pi - r if x < 0.0 else r
    return -r if y < 0.0 else r

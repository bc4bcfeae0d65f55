"""Scalar math for compiled kernels that gives Python's own results, bit for bit.

numba compiles ``math.hypot`` to the C library's ``hypot``, which differs from CPython's
``math.hypot`` in the last bit for about 3 in 1000 inputs (CPython 3.10+ computes it with
its own, more accurate method). Code moved from Python into a kernel must keep Python's
bits, or a run's trajectory drifts apart from what it was. :func:`py_hypot` computes the
2-argument hypot the way CPython does: scale by a power of two so the larger magnitude is
in [0.5, 1), square each value exactly (Dekker's product of Veltkamp-split halves), add the
squares to 1.0 with a compensated (two-sum) addition, take the square root of the sum minus
1, then one differential (Newton) correction from the exact residual, and scale back.
``tests/planner/test_pymath.py`` checks it equals ``math.hypot`` on 200,000 random
pairs, zeros, infinities, NaN and subnormals.

The same holds for the small things Python code does with floats: :func:`py_min` and
:func:`py_max` are the two-argument builtins (``min(a, b)`` is ``b`` only when ``b < a``,
so ``min(0.0, -0.0)`` is ``0.0`` and a NaN first argument stays), and
:func:`py_wrap_angle` is :func:`planner.types.wrap_angle` of a float, with Python's float
modulo (``fmod``, moved to the divisor's sign).

Example::

    import math

    assert py_hypot(3.0, 4.0) == 5.0
    assert py_hypot(0.1, 0.7) == math.hypot(0.1, 0.7)
"""

from __future__ import annotations

import math

from planner.kernels import njit

_DBL_MIN = 2.2250738585072014e-308
_VELTKAMP = 134217729.0  # 2**27 + 1


@njit(cache=True, inline="always")
def _exact_square(x: float) -> tuple[float, float]:
    """``x * x`` as ``hi + lo`` exactly (Dekker's product of split halves)."""
    t = x * _VELTKAMP
    hi = t - (t - x)
    lo = x - hi
    p = hi * hi
    q = hi * lo + lo * hi
    z = p + q
    return z, p - z + q + lo * lo


@njit(cache=True, inline="always")
def _neg_square(h: float) -> tuple[float, float]:
    """``-h * h`` as ``hi + lo`` exactly."""
    t = -h * _VELTKAMP
    ah = t - (t - (-h))
    al = -h - ah
    t2 = h * _VELTKAMP
    bh = t2 - (t2 - h)
    bl = h - bh
    p = ah * bh
    q = ah * bl + al * bh
    z = p + q
    return z, p - z + q + al * bl


@njit(cache=True)
def py_hypot(x: float, y: float) -> float:
    """``math.hypot(x, y)`` as CPython computes it (see the module doc), compiled."""
    ax = abs(x)
    ay = abs(y)
    if math.isinf(ax) or math.isinf(ay):
        return math.inf
    if math.isnan(ax) or math.isnan(ay):
        return math.nan
    mx = max(ax, ay)
    if mx == 0.0:
        return mx
    post = 1.0
    _, e = math.frexp(mx)
    if e < -1023:  # subnormal: bring into the normal range first
        ax /= _DBL_MIN
        ay /= _DBL_MIN
        post = _DBL_MIN
        _, e = math.frexp(max(ax, ay))
    scale = math.ldexp(1.0, -e)
    csum = 1.0
    frac1 = 0.0
    frac2 = 0.0
    for k in range(2):
        v = (ax if k == 0 else ay) * scale
        hi, lo = _exact_square(v)
        s = csum + hi
        frac2 += (csum - s) + hi
        csum = s
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _neg_square(h)
    s = csum + hi
    frac2 += (csum - s) + hi
    csum = s
    frac1 += lo
    r = csum - 1.0 + (frac1 + frac2)
    h += r / (2.0 * h)
    return post * (h / scale)


@njit(cache=True, inline="always")
def py_min(a: float, b: float) -> float:
    """The builtin ``min(a, b)`` of two floats (``b`` only when ``b < a``)."""
    return b if b < a else a


@njit(cache=True, inline="always")
def py_max(a: float, b: float) -> float:
    """The builtin ``max(a, b)`` of two floats (``b`` only when ``b > a``)."""
    return b if b > a else a


_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def py_wrap_angle(x: float) -> float:
    """:func:`planner.types.wrap_angle` of a float (rad, to ``(-pi, pi]``; NaN when not
    finite): ``pi - (pi - x) % 2 pi``, then ``-pi`` to ``pi``."""
    if not math.isfinite(x):
        return math.nan
    r = math.pi - (math.pi - x) % _TWO_PI  # numba's float % is Python's (tested)
    return r + _TWO_PI if r <= -math.pi else r


__all__ = ["py_hypot", "py_max", "py_min", "py_wrap_angle"]

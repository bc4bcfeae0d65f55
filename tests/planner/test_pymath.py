"""planner.control.pymath: compiled scalar math equal to Python's bit for bit."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from planner.control.pymath import py_hypot


@njit(cache=True)
def _many(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty_like(a)
    for i in range(a.shape[0]):
        out[i] = py_hypot(a[i], b[i])
    return out


def test_py_hypot_equals_math_hypot_on_random_pairs() -> None:
    rng = np.random.default_rng(7)
    n = 200_000
    a = rng.normal(size=n) * 10.0 ** rng.uniform(-6, 6, size=n)
    b = rng.normal(size=n) * 10.0 ** rng.uniform(-6, 6, size=n)
    b[: n // 20] = 0.0
    a[n // 20 : n // 10] = -0.0
    expect = np.array([math.hypot(x, y) for x, y in zip(a.tolist(), b.tolist(), strict=True)])
    got = _many(a, b)
    assert np.array_equal(got.view(np.int64), expect.view(np.int64))
    # numpy / the C library differ in the last bit on some of these: the reason for py_hypot
    assert np.any(np.hypot(a, b) != expect)


def test_py_hypot_special_values() -> None:
    cases = [
        (0.0, 0.0),
        (-0.0, 0.0),
        (3.0, 4.0),
        (math.inf, math.nan),
        (math.nan, -math.inf),
        (math.nan, 1.0),
        (1e-310, 3e-312),
        (5e-324, 0.0),
        (1e308, 1e308),
        (2.2250738585072014e-308, 1e-300),
    ]
    for x, y in cases:
        e = math.hypot(x, y)
        g = py_hypot(x, y)
        assert (math.isnan(e) and math.isnan(g)) or e == g, (x, y, e, g)
        assert math.copysign(1.0, e) == math.copysign(1.0, g)

"""planner.types.as_points: the same array when it already is (M, 2) C float64, else the
conversion the callers did before (the same values, a C float64 (M, 2))."""

from __future__ import annotations

import numpy as np

from planner.types import as_points


def test_an_array_that_already_fits_is_returned_itself() -> None:
    pts = np.random.default_rng(0).random((7, 2))
    assert as_points(pts) is pts
    ro = pts.copy()
    ro.setflags(write=False)
    assert as_points(ro) is ro  # read-only stays read-only: no copy to write into


def test_anything_else_is_converted_as_before() -> None:
    rng = np.random.default_rng(1)
    wide = rng.random((6, 4))
    cases = [
        wide[:, ::2],  # (6, 2) not C-contiguous
        wide.astype(np.float32)[:, :2],  # another dtype
        wide.reshape(-1)[:12],  # flat
        [[0.0, 1.0], [2.0, 3.0]],  # a list
        np.zeros((0, 2)),
        wide.T.copy(order="F").T[:, :2],
    ]
    for a in cases:
        got = as_points(a)
        want = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 2)
        assert got.dtype == np.float64 and got.flags.c_contiguous and got.shape == want.shape
        assert np.array_equal(got, want)

"""The nearest-lethal-square searches (planner.world.geometry.distance_to_cells and the
collision predictor's _cells_distance) prune rows and columns that cannot be nearer than
the best so far: they return the full window's minimum, bit for bit."""

from __future__ import annotations

import math

import numpy as np

from planner.control.collision import _cells_distance
from planner.world.geometry import distance_to_cells


def _full_window(lethal: np.ndarray, fx: float, fy: float, r: int, none: float) -> float:
    """Every cell of the (2r + 1)^2 window, in row order (the search before pruning)."""
    h, w = lethal.shape
    cx, cy = math.floor(fx), math.floor(fy)
    best = none
    for iy in range(max(0, cy - r), min(h, cy + r + 1)):
        ddy = max(abs(fy - (iy + 0.5)) - 0.5, 0.0)
        for ix in range(max(0, cx - r), min(w, cx + r + 1)):
            if lethal[iy, ix]:
                ddx = max(abs(fx - (ix + 0.5)) - 0.5, 0.0)
                best = min(best, math.sqrt(ddx * ddx + ddy * ddy))
    return best


def test_the_pruned_searches_give_the_full_windows_minimum() -> None:
    rng = np.random.default_rng(21)
    found = 0
    for _ in range(300):
        h, w = int(rng.integers(1, 40)), int(rng.integers(1, 40))
        lethal = rng.random((h, w)) < float(rng.choice([0.0, 0.01, 0.05, 0.3, 0.9]))
        dist = np.where(lethal, 0.0, rng.uniform(0.1, 5.0, size=(h, w)))
        for _ in range(10):
            # inside, on cell edges and corners, and outside the map
            fx = float(rng.choice([rng.uniform(-3, w + 3), int(rng.integers(0, w + 1))]))
            fy = float(rng.choice([rng.uniform(-3, h + 3), int(rng.integers(0, h + 1))]))
            if rng.random() < 0.2:
                fx = math.floor(fx) + float(rng.choice([1e-12, 1 - 1e-12, 0.5]))
            r = int(rng.integers(0, 12))
            want = _full_window(lethal, fx, fy, r, math.inf)
            assert distance_to_cells(lethal, fx, fy, r) == want, (h, w, fx, fy, r)
            want_p = _full_window(lethal, fx, fy, r, 1e300)
            assert _cells_distance(dist, fx, fy, r) == want_p, (h, w, fx, fy, r)
            found += want < math.inf
    assert found > 500  # most windows hold a lethal cell

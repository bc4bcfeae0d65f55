"""Small compiled geometry queries used on every simulation step."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

import planner.kernels as nb


@nb.njit(cache=True)
def any_point_near_polyline(
    points: NDArray[np.float64], poly: NDArray[np.float64], radius: float
) -> bool:
    """True if any of ``points`` (M, 2) lies within ``radius`` of the polyline (K, 2)."""
    r2 = radius * radius
    k = poly.shape[0]
    if k == 0:
        return False
    # Bounding box of the polyline grown by the radius: most points fail this cheap test.
    x0 = x1 = poly[0, 0]
    y0 = y1 = poly[0, 1]
    for j in range(1, k):
        x0 = min(x0, poly[j, 0])
        x1 = max(x1, poly[j, 0])
        y0 = min(y0, poly[j, 1])
        y1 = max(y1, poly[j, 1])
    x0 -= radius
    x1 += radius
    y0 -= radius
    y1 += radius
    # each segment's box grown by the radius (and 1e-9 m, far above the rounding of the exact
    # test): a point outside it is not within the radius of that segment
    grow = abs(radius) + 1e-9  # the exact test accepts |radius| (it compares squares)
    boxes = np.empty((max(k - 1, 0), 4))
    for j in range(k - 1):
        boxes[j, 0] = min(poly[j, 0], poly[j + 1, 0]) - grow
        boxes[j, 1] = max(poly[j, 0], poly[j + 1, 0]) + grow
        boxes[j, 2] = min(poly[j, 1], poly[j + 1, 1]) - grow
        boxes[j, 3] = max(poly[j, 1], poly[j + 1, 1]) + grow
    for i in range(points.shape[0]):
        px = points[i, 0]
        py = points[i, 1]
        if px < x0 or px > x1 or py < y0 or py > y1:
            continue
        if k == 1:
            if (px - poly[0, 0]) ** 2 + (py - poly[0, 1]) ** 2 <= r2:
                return True
            continue
        for j in range(k - 1):
            if px < boxes[j, 0] or px > boxes[j, 1] or py < boxes[j, 2] or py > boxes[j, 3]:
                continue
            ax = poly[j, 0]
            ay = poly[j, 1]
            bx = poly[j + 1, 0] - ax
            by = poly[j + 1, 1] - ay
            l2 = bx * bx + by * by
            t = 0.0 if l2 <= 0.0 else ((px - ax) * bx + (py - ay) * by) / l2
            t = min(max(t, 0.0), 1.0)
            dx = px - (ax + t * bx)
            dy = py - (ay + t * by)
            if dx * dx + dy * dy <= r2:
                return True
    return False


@nb.njit(cache=True)
def distance_to_cells(occupied: NDArray[np.bool_], fx: float, fy: float, r: int) -> float:
    """Exact distance (cells) from continuous grid point (fx, fy) to the nearest occupied cell
    square within ``r`` cells (``inf`` if none there)."""
    return nearest_lethal_square(occupied, fx, fy, r, False, math.inf)


@nb.njit(cache=True)
def nearest_lethal_square(
    cells: NDArray[np.generic], fx: float, fy: float, r: int, zero_is_lethal: bool, none: float
) -> float:
    """Exact distance (cells) from continuous grid point (fx, fy) to the nearest lethal cell
    taken as a square, within ``r`` cells (``none`` if none there). A cell of ``cells``
    (H, W) is lethal when it is nonzero (an occupancy mask), or with ``zero_is_lethal`` when
    it is ``<= 0`` (a distance field: the collision predictor's)."""
    h, w = cells.shape
    cx = int(math.floor(fx))
    cy = int(math.floor(fy))
    best = none
    x0 = max(0, cx - r)
    x1 = min(w, cx + r + 1)
    # rows from the point's own outwards (0, +1, -1, +2, ...), so that ``best`` is small
    # early; a row ``off`` away is at least ``off - 1`` cells from the point, and a cell at
    # least as far as ``best`` in x cannot be nearer: skipping those (with a 1e-6 cell
    # margin for rounding) leaves the minimum of the same distances
    for k in range(2 * r + 1):
        off = (k + 1) // 2
        if off - 1.0 > best + 1e-6:
            break
        iy = cy + off if k % 2 == 1 else cy - off
        if iy < 0 or iy >= h:
            continue
        ddy = max(abs(fy - (iy + 0.5)) - 0.5, 0.0)
        if ddy >= best:
            continue
        lo = x0
        hi = x1
        if best < r + 2.0:
            lo = max(x0, int(math.floor(fx - 1.0 - best - 1e-6)))
            hi = min(x1, int(math.floor(fx + best + 1e-6)) + 1)
        for ix in range(lo, hi):
            lethal = cells[iy, ix] <= 0.0 if zero_is_lethal else cells[iy, ix] != 0
            if lethal:
                ddx = max(abs(fx - (ix + 0.5)) - 0.5, 0.0)
                d = math.sqrt(ddx * ddx + ddy * ddy)
                if d < best:
                    best = d
    return best

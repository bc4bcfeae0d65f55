"""Path simplification: a greedy line-of-sight shortcut over the costmap (compiled).

A shortcut never enters a blocked cell nor raises the peak cost of the stretch of path it
replaces; segments are traced as a supercover (every cell a segment touches counts).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

import planner.kernels as nb
from planner.world.costmap import NO_INFORMATION


@nb.njit(cache=True, inline="always")
def _cell_peak(c: int, peak: int, blocked: int, allow_unknown: bool) -> int:
    if c == NO_INFORMATION:
        return peak if allow_unknown else 256
    if c >= blocked:
        return 256
    return c if c > peak else peak


@nb.njit(cache=True)
def _line_max_cost(
    cost: NDArray[np.uint8],
    width: int,
    x0: int,
    y0: int,
    x1: int,
    y1: int,
    blocked: int,
    allow_unknown: bool,
) -> int:
    """Peak cost of the cells a segment between two cell centres touches (256 if blocked).

    Supercover traversal: every cell the segment passes through counts; where it passes
    exactly through a cell corner, both side cells count too (conservative).
    """
    dx = abs(x1 - x0)
    dy = abs(y1 - y0)
    sx = 1 if x1 > x0 else -1
    sy = 1 if y1 > y0 else -1
    x = x0
    y = y0
    err = dx - dy
    dx2 = 2 * dx
    dy2 = 2 * dy
    peak = _cell_peak(int(cost[y * width + x]), 0, blocked, allow_unknown)
    while peak < 256 and (x != x1 or y != y1):
        if err > 0:
            x += sx
            err -= dy2
        elif err < 0:
            y += sy
            err += dx2
        else:
            peak = _cell_peak(int(cost[y * width + x + sx]), peak, blocked, allow_unknown)
            peak = _cell_peak(int(cost[(y + sy) * width + x]), peak, blocked, allow_unknown)
            x += sx
            y += sy
            err += dx2 - dy2
        peak = _cell_peak(int(cost[y * width + x]), peak, blocked, allow_unknown)
    return peak


@nb.njit(cache=True)
def _shortcut(
    cost: NDArray[np.uint8],
    width: int,
    xs: NDArray[np.int64],
    ys: NDArray[np.int64],
    blocked: int,
    allow_unknown: bool,
) -> NDArray[np.int64]:
    """Greedy line-of-sight simplification; returns the kept indices into the path."""
    n = xs.shape[0]
    keep = np.empty(n, dtype=np.int64)
    # Running peak cost of the original path between the anchor and a candidate.
    m = 0
    keep[m] = 0
    m += 1
    anchor = 0
    while anchor < n - 1:
        best = anchor + 1
        seg_peak = int(cost[ys[anchor] * width + xs[anchor]])
        if seg_peak == NO_INFORMATION:
            seg_peak = 0
        for j in range(anchor + 1, n):
            cj = int(cost[ys[j] * width + xs[j]])
            if cj != NO_INFORMATION and cj > seg_peak:
                seg_peak = cj
            if j == anchor + 1:
                continue
            peak = _line_max_cost(
                cost, width, xs[anchor], ys[anchor], xs[j], ys[j], blocked, allow_unknown
            )
            if peak <= seg_peak:
                best = j
        keep[m] = best
        m += 1
        anchor = best
    return keep[:m]

"""Progress along a path (arc length that only moves forward), points on it, what lies ahead.

The controller's lookahead point (fix 1), the blocked-path test and the trap marking all
measure along the path with :class:`PathTracker`. Paths are (N, 2) world metres.

Example::

    tr = PathTracker(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]]))
    s = tr.update((1.0, 0.1), window=1.0)   # 1.0 m along
    tr.point_at(s + 0.5)                    # array([1.5, 0. ])
    tr.remaining(2.0)                       # the path from the progress point, 2 m on
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

import planner.kernels as nb
from planner.types import as_points
from planner.world.geometry import any_point_near_polyline


@nb.njit(cache=True)
def _project_progress(
    path: NDArray[np.float64],
    s: NDArray[np.float64],
    progress: float,
    window: float,
    x: float,
    y: float,
) -> float:
    """Arc length of the nearest point to (x, y) on the path (L, 2) within [progress,
    progress + window], or ``progress`` if no segment lies there; ``s`` (L,) is the path's
    cumulative arc length (m)."""
    best_d = math.inf
    best_s = progress
    # the segments that end before the window are a prefix (``s`` does not decrease): start
    # after it (binary search) instead of skipping it one by one
    lo = progress - 1e-9
    k0 = 0
    if lo == lo:  # not NaN (a NaN progress skips nothing)
        k0 = max(int(np.searchsorted(s, lo, side="left")) - 1, 0)
    # a segment whose start is ``sqrt(q)`` from the point is at least ``sqrt(q) - seg`` away
    # (``seg`` its length, the arc length ``s`` gives): once that exceeds the best distance so
    # far by a margin far above rounding (1e-9 relative), its distance cannot be smaller, so
    # it is skipped unmeasured; the result is the one of measuring every segment
    best_r = math.inf
    for k in range(k0, path.shape[0] - 1):
        if s[k + 1] < lo:
            continue
        if s[k] > progress + window:
            break
        ax = path[k, 0]
        ay = path[k, 1]
        ex = x - ax
        ey = y - ay
        if best_d < math.inf:
            seg = s[k + 1] - s[k]
            reach = best_r + seg
            reach2 = reach * reach * (1.0 + 1e-9) + 1e-18
            if ex * ex + ey * ey > reach2:
                continue
        bx = path[k + 1, 0] - ax
        by = path[k + 1, 1] - ay
        l2 = max(bx * bx + by * by, 1e-18)
        t = min(max(((x - ax) * bx + (y - ay) * by) / l2, 0.0), 1.0)
        sp = s[k] + t * math.sqrt(l2)
        if sp < progress - 1e-9 or sp > progress + window:
            # Clamp onto the allowed interval of this segment.
            sp = min(max(sp, progress), progress + window)
            seg = s[k + 1] - s[k]
            t = 0.0 if seg <= 0 else min(max((sp - s[k]) / seg, 0.0), 1.0)
        dx = x - (ax + t * bx)
        dy = y - (ay + t * by)
        d = dx * dx + dy * dy
        if d < best_d:
            best_d = d
            best_r = math.sqrt(d)
            best_s = s[k] + t * (s[k + 1] - s[k])
    return max(progress, best_s)


@nb.njit(cache=True)
def _point_at(path: NDArray[np.float64], s: NDArray[np.float64], at: float) -> tuple[float, float]:
    n = s.shape[0]
    at = min(max(at, 0.0), s[n - 1])
    k = min(max(np.searchsorted(s, at, side="right") - 1, 0), n - 2)
    seg = s[k + 1] - s[k]
    t = 0.0 if seg <= 0 else (at - s[k]) / seg
    return (
        path[k, 0] + t * (path[k + 1, 0] - path[k, 0]),
        path[k, 1] + t * (path[k + 1, 1] - path[k, 1]),
    )


@nb.njit(cache=True)
def _slice_path(
    path: NDArray[np.float64], s: NDArray[np.float64], s0: float, s1: float
) -> NDArray[np.float64]:
    """The path between arc lengths s0 and s1 as a polyline (K, 2)."""
    n = s.shape[0]
    out = np.empty((n + 2, 2), dtype=np.float64)
    x, y = _point_at(path, s, s0)
    out[0, 0] = x
    out[0, 1] = y
    m = 1
    for k in range(n):
        if s0 < s[k] < s1:
            out[m, 0] = path[k, 0]
            out[m, 1] = path[k, 1]
            m += 1
    x, y = _point_at(path, s, s1)
    out[m, 0] = x
    out[m, 1] = y
    return out[: m + 1].copy()


@nb.njit(cache=True)
def _visible_s(
    path: NDArray[np.float64],
    s: NDArray[np.float64],
    s0: float,
    s1: float,
    x: float,
    y: float,
    pts: NDArray[np.float64],
    radius: float,
    step: float,
) -> float:
    """The largest arc length in ``[s0 + step, s1]`` (searched down in ``step`` metres)
    whose point the robot at (x, y) reaches along a straight line with no point of ``pts``
    (M, 2) within ``radius`` of that line; ``s0 + step`` when none (m)."""
    reach = (s1 - s0) + radius + 0.5
    r2 = radius * radius
    near = np.empty(pts.shape[0], dtype=np.int64)
    n = 0
    for i in range(pts.shape[0]):
        dx = pts[i, 0] - x
        dy = pts[i, 1] - y
        if dx * dx + dy * dy <= reach * reach:
            near[n] = i
            n += 1
    at = s1
    lo = s0 + step
    while at > lo:
        tx, ty = _point_at(path, s, at)
        bx = tx - x
        by = ty - y
        l2 = bx * bx + by * by
        clear = True
        for k in range(n):
            i = near[k]
            px = pts[i, 0] - x
            py = pts[i, 1] - y
            t = 0.0 if l2 <= 0.0 else (px * bx + py * by) / l2
            t = min(max(t, 0.0), 1.0)
            ex = px - t * bx
            ey = py - t * by
            if ex * ex + ey * ey < r2:
                clear = False
                break
        if clear:
            return at
        at -= step
    return lo


@nb.njit(cache=True)
def _points_near_ahead(
    path: NDArray[np.float64],
    s: NDArray[np.float64],
    s0: float,
    s1: float,
    points: NDArray[np.float64],
    radius: float,
) -> bool:
    """:func:`any_point_near_polyline` on :func:`_slice_path` in one call."""
    return any_point_near_polyline(points, _slice_path(path, s, s0, s1), radius)


class PathTracker:
    """Progress along a path and the lookahead point; the progress only moves forward."""

    def __init__(self, path: NDArray[np.float64]) -> None:
        p = as_points(path)
        if p.shape[0] == 0:
            raise ValueError("path must have at least one point")
        if p.shape[0] == 1:
            p = np.vstack([p, p])
        self.path = p
        seg = np.hypot(*np.diff(p, axis=0).T)
        self.s = np.concatenate([[0.0], np.cumsum(seg)])  # arc length at each vertex
        self.s_list = self.s.tolist()
        self.length = float(self.s[-1])
        self.progress_s = 0.0

    def update(self, xy: NDArray[np.float64] | tuple[float, float], *, window: float) -> float:
        """Project ``xy`` on the path within ``window`` metres ahead of the progress; returns
        the new progress (arc length, never decreasing)."""
        self.progress_s = float(
            _project_progress(
                self.path, self.s, self.progress_s, window, float(xy[0]), float(xy[1])
            )
        )
        return self.progress_s

    def point_at(self, s: float) -> NDArray[np.float64]:
        """Point at arc length ``s`` (clamped to the path), (2,)."""
        x, y = _point_at(self.path, self.s, float(s))
        return np.array([x, y])

    def visible_s(
        self,
        xy: tuple[float, float],
        distance: float,
        points: NDArray[np.float64],
        *,
        radius: float,
        step: float = 0.05,
    ) -> float:
        """The farthest arc length at most ``distance`` metres past the progress whose path
        point the robot at ``xy`` reaches in a straight line keeping ``radius`` (m) from every
        one of ``points`` (M, 2): the line of sight along a bending path (at least ``step``
        past the progress)."""
        s0 = self.progress_s
        s1 = min(self.length, s0 + distance)
        if s1 - s0 <= step:
            return s1
        pts = as_points(points)
        return float(
            _visible_s(self.path, self.s, s0, s1, float(xy[0]), float(xy[1]), pts, radius, step)
        )

    def points_near_ahead(self, points: NDArray[np.float64], horizon: float, radius: float) -> bool:
        """True if any of ``points`` (M, 2) lies within ``radius`` (m) of the path ahead of
        the progress, up to ``horizon`` metres along it (:meth:`remaining` and
        :func:`~planner.world.geometry.any_point_near_polyline` in one compiled call)."""
        s0 = self.progress_s
        return bool(
            _points_near_ahead(
                self.path,
                self.s,
                s0,
                min(self.length, s0 + horizon),
                np.ascontiguousarray(points, dtype=np.float64),
                float(radius),
            )
        )

    def remaining(self, horizon: float) -> NDArray[np.float64]:
        """The path from the progress point up to ``horizon`` metres ahead (K, 2)."""
        s0 = self.progress_s
        out: NDArray[np.float64] = _slice_path(
            self.path, self.s, s0, min(self.length, s0 + horizon)
        )
        return out

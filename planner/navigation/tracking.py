"""Moving obstacles seen by the laser: cluster the hits, track the clusters, estimate velocities.

The local controller sees only the laser, so moving things are found in it:

1. **clustering**: consecutive hits (beam order) closer than ``cluster_tolerance`` (grown by
   2 % of the range, for the beam spread) form a cluster; clusters wider than
   ``max_obstacle_size`` (walls, large static things) and single points are not tracked;
   with a known map, clusters lying on its lethal cells are the map and are not tracked;
2. **centre**: a disc seen from one side shows about half its rim, whose centroid lies
   ``2 r / pi`` in front of the centre, so the centre is the centroid pushed away from the
   sensor by that much (``r`` = half the cluster's width);
3. **tracking**: each track predicts ``p + v dt``; clusters are matched greedily to the
   nearest prediction within a gate (``max_obstacle_speed * dt`` plus 0.3 m), and the track
   is corrected with an alpha-beta filter (alpha 0.4, beta 0.1 per scan); unmatched clusters
   start tracks, tracks unseen for ``track_timeout`` are dropped;
4. **movers**: tracks seen on at least 3 scans whose speed is at least
   ``min_obstacle_speed`` are reported as moving discs ``(x, y, vx, vy, r)``, which the
   collision predictor moves along ``p + v t`` and the controller repels from at the
   predicted closest approach.

Limits (a light tracker, on purpose): constant-velocity prediction only (no turning or
stopping model); greedy nearest-neighbour association, so two obstacles crossing each other
closely can swap tracks; an obstacle partly hidden behind another, or merging with a wall
into one cluster, is lost or mis-sized until it separates again; the apparent centre of an
irregular static object shifts as the robot's viewpoint changes, which can show as a small
false velocity (filtered by the 3-scan age and the ``min_obstacle_speed`` floor).

Example::

    tr = ObstacleTracker(TrackerOptions())
    for k in range(5):
        pts = disc_points(1.0 + 0.05 * k, 2.0, 0.2)   # a disc moving at 1 m/s (dt 0.05)
        movers = tr.update(pts, sensor_xy=(0.0, 0.0), t=0.05 * k)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.control.pymath import py_hypot
from planner.kernels import njit
from planner.types import as_points

_ALPHA = 0.4
_BETA = 0.1
_MIN_HITS = 3


@dataclass(frozen=True)
class TrackerOptions:
    """Tracker parameters (``apf_local``; m, m/s, s)."""

    enabled: bool = True
    cluster_tolerance: float = 0.15
    max_obstacle_size: float = 1.0
    min_obstacle_speed: float = 0.15
    max_obstacle_speed: float = 1.5
    track_timeout: float = 0.5


@dataclass
class Track:
    """One tracked cluster: position, velocity (m, m/s), radius (m), scans seen, last time."""

    x: float
    y: float
    vx: float
    vy: float
    r: float
    hits: int
    t: float
    id: int = 0


@dataclass(frozen=True)
class Clusters:
    """Clusters of one scan: centres (C, 2) m, radii (C,) m, the point label of each hit
    (M,) (-1: not a tracked cluster)."""

    centres: NDArray[np.float64]
    radii: NDArray[np.float64]
    labels: NDArray[np.int64]


#: relative margin of the squared-distance pre-tests: outside it the exact ``math.hypot``
#: comparison cannot come out differently (both are within a few ulp of the true value)
_SQ_MARGIN = 1e-9


@njit(cache=True, inline="always")
def _rot(first, k, m):
    """``(first + k) % m`` for ``0 <= first, k < m`` without an integer division."""
    i = first + k
    return i - m if i >= m else i


@njit(cache=True)
def _clusters(pts, sx, sy, tol, max_size, dist, ox, oy, res):
    """Compiled clustering (see :func:`cluster_points`): labels (M,), centres (C, 2), radii.

    Distances are compared as squares first; ``math.hypot`` is evaluated only where a
    comparison is within :data:`_SQ_MARGIN` of its threshold, or where the value is used,
    so the result is the one the all-``hypot`` computation gives."""
    m = pts.shape[0]
    labels = np.full(m, -1, dtype=np.int64)
    centres = np.empty((m, 2))
    radii = np.empty(m)
    n_c = 0
    if m < 2:
        return labels, centres[:0], radii[:0]
    # each hit's range from the sensor, approximately (sqrt) once; exactly where it matters
    rng = np.empty(m)
    for i in range(m):
        dx = pts[i, 0] - sx
        dy = pts[i, 1] - sy
        rng[i] = math.sqrt(dx * dx + dy * dy)
    lo_m = 1.0 - _SQ_MARGIN
    hi_m = 1.0 + _SQ_MARGIN

    def brk(i, j):
        gx = pts[j, 0] - pts[i, 0]
        gy = pts[j, 1] - pts[i, 1]
        q = gx * gx + gy * gy
        th = tol + 0.02 * max(rng[i], rng[j])
        th2 = th * th
        if q > th2 * hi_m:
            return True
        if q < th2 * lo_m:
            return False
        ri = math.hypot(pts[i, 0] - sx, pts[i, 1] - sy)
        rj = math.hypot(pts[j, 0] - sx, pts[j, 1] - sy)
        return math.hypot(gx, gy) > tol + 0.02 * max(ri, rj)

    # start right after a break, so a cluster across the scan's end is contiguous
    first = -1
    for i in range(m):
        j = i + 1 if i + 1 < m else 0
        if brk(i, j):
            first = j
            break
    if first < 0:
        return labels, centres[:0], radii[:0]
    max2 = max_size * max_size * hi_m
    k = 0
    while k < m:
        a = k
        while k + 1 < m and not brk(_rot(first, k, m), _rot(first, k + 1, m)):
            k += 1
        b = k  # the cluster is rotated indices a..b
        k += 1
        n = b - a + 1
        if n < 2:
            continue
        i0 = _rot(first, a, m)
        i1 = _rot(first, b, m)
        q_max = 0.0
        for q in range(a, b + 1):
            i = _rot(first, q, m)
            ax = pts[i, 0] - pts[i0, 0]
            ay = pts[i, 1] - pts[i0, 1]
            bx = pts[i, 0] - pts[i1, 0]
            by = pts[i, 1] - pts[i1, 1]
            q_max = max(q_max, ax * ax + ay * ay, bx * bx + by * by)
            if q_max > max2:
                break  # wider than max_size for sure (a wall, often at the first hit)
        if q_max > max2:
            continue  # the map test and the rest are not needed
        cx = 0.0
        cy = 0.0
        for q in range(a, b + 1):
            i = _rot(first, q, m)
            cx += pts[i, 0]
            cy += pts[i, 1]
        on_map = 0
        if dist.shape[0] > 0:
            for q in range(a, b + 1):
                i = _rot(first, q, m)
                ix = int(math.floor((pts[i, 0] - ox) / res))
                iy = int(math.floor((pts[i, 1] - oy) / res))
                if 0 <= ix < dist.shape[1] and 0 <= iy < dist.shape[0]:
                    if dist[iy, ix] < 0.1:
                        on_map += 1
                else:
                    on_map += 1
        if 2 * on_map > n:
            continue  # the map
        # the exact span: the largest hypot, among the candidates for the largest distance
        span = 0.0
        cut = q_max * lo_m
        for q in range(a, b + 1):
            i = _rot(first, q, m)
            ax = pts[i, 0] - pts[i0, 0]
            ay = pts[i, 1] - pts[i0, 1]
            if ax * ax + ay * ay >= cut:
                span = max(span, math.hypot(ax, ay))
            bx = pts[i, 0] - pts[i1, 0]
            by = pts[i, 1] - pts[i1, 1]
            if bx * bx + by * by >= cut:
                span = max(span, math.hypot(bx, by))
        if span > max_size:
            continue
        r = max(0.5 * span, 0.05)
        cx /= n
        cy /= n
        dx = cx - sx
        dy = cy - sy
        dn = math.hypot(dx, dy)
        if dn > 1e-9:
            push = 2.0 * r / math.pi
            cx += push * dx / dn
            cy += push * dy / dn
        for q in range(a, b + 1):
            labels[_rot(first, q, m)] = n_c
        centres[n_c, 0] = cx
        centres[n_c, 1] = cy
        radii[n_c] = r
        n_c += 1
    return labels, centres[:n_c].copy(), radii[:n_c].copy()


_NO_MAP = np.zeros((0, 0))


def cluster_points(
    points: NDArray[np.float64],
    sensor_xy: tuple[float, float],
    *,
    tolerance: float,
    max_size: float,
    static_distance: NDArray[np.float64] | None = None,
    origin: tuple[float, float] = (0.0, 0.0),
    resolution: float = 1.0,
) -> Clusters:
    """Split the hits (M, 2), in beam order, into small clusters (see the module doc).

    ``static_distance`` (H, W) optionally is the known map's distance field (m from each
    cell to its nearest lethal cell; grid ``origin`` and ``resolution`` in m): clusters with
    most of their hits within 0.1 m of a lethal cell are the map and are left out."""
    pts = as_points(points)
    dist = _NO_MAP if static_distance is None else static_distance
    labels, centres, radii = _clusters(
        pts,
        sensor_xy[0],
        sensor_xy[1],
        tolerance,
        max_size,
        dist,
        origin[0],
        origin[1],
        resolution,
    )
    return Clusters(centres, radii, labels)


#: columns of the track table (one row per track)
_X, _Y, _VX, _VY, _R, _HITS, _T, _ID = range(8)


@njit(cache=True)
def _predict(state, n, t, timeout, centres):
    """Drop the tracks unseen for more than ``timeout`` (compacting ``state`` (cap, 8) in
    place, order kept) and predict the others to ``t``: returns the kept count, the
    predictions (n, 2) and the cluster-to-prediction distances (C, n)."""
    k = 0
    for i in range(n):
        if t - state[i, _T] <= timeout:
            if k != i:
                state[k, :] = state[i, :]
            k += 1
    preds = np.empty((k, 2))
    for i in range(k):
        preds[i, 0] = state[i, _X] + state[i, _VX] * (t - state[i, _T])
        preds[i, 1] = state[i, _Y] + state[i, _VY] * (t - state[i, _T])
    n_c = centres.shape[0]
    d = np.empty((n_c, k))
    for c in range(n_c):
        for i in range(k):
            d[c, i] = math.hypot(centres[c, 0] - preds[i, 0], centres[c, 1] - preds[i, 1])
    return k, preds, d


@njit(cache=True)
def _correct(
    state, n, preds, d, order, centres, radii, labels, t, gate, max_speed, min_speed, next_id
):
    """Greedy nearest-prediction association in ``order`` (the flat argsort of ``d``) within
    ``gate``, the alpha-beta correction of the matched tracks, new tracks for the others
    (appended to ``state`` after the ``n`` kept ones; ``state`` has room for them). Returns
    the track count, the next id, the movers (K, 5) and the mask of the hits (M,) that
    belong to a moving track."""
    n_c = centres.shape[0]
    track_of = np.full(n_c, -1, dtype=np.int64)
    used = np.zeros(n, dtype=np.bool_)
    if n > 0 and n_c > 0:
        for q in range(order.shape[0]):
            flat = order[q]
            ci = flat // n
            ti = flat - ci * n
            if d[ci, ti] > gate:
                break
            if track_of[ci] >= 0 or used[ti]:
                continue
            track_of[ci] = ti
            used[ti] = True
    m = n
    for ci in range(n_c):
        cx = centres[ci, 0]
        cy = centres[ci, 1]
        r = radii[ci]
        ti = track_of[ci]
        if ti < 0:
            state[m, _X] = cx
            state[m, _Y] = cy
            state[m, _VX] = 0.0
            state[m, _VY] = 0.0
            state[m, _R] = r
            state[m, _HITS] = 1.0
            state[m, _T] = t
            state[m, _ID] = next_id
            next_id += 1
            m += 1
            continue
        h = t - state[ti, _T]
        px = preds[ti, 0]
        py = preds[ti, 1]
        ex = cx - px
        ey = cy - py
        state[ti, _X] = px + _ALPHA * ex
        state[ti, _Y] = py + _ALPHA * ey
        if h > 1e-9:
            state[ti, _VX] += _BETA * ex / h
            state[ti, _VY] += _BETA * ey / h
        sp = py_hypot(state[ti, _VX], state[ti, _VY])
        if sp > max_speed:
            state[ti, _VX] *= max_speed / sp
            state[ti, _VY] *= max_speed / sp
        state[ti, _R] = 0.7 * state[ti, _R] + 0.3 * r
        state[ti, _HITS] += 1.0
        state[ti, _T] = t
    moving = np.zeros(m, dtype=np.bool_)
    k = 0
    for i in range(m):
        if state[i, _HITS] >= _MIN_HITS and py_hypot(state[i, _VX], state[i, _VY]) >= min_speed:
            moving[i] = True
            k += 1
    movers = np.empty((k, 5))
    j = 0
    for i in range(m):
        if moving[i]:
            for c in range(5):
                movers[j, c] = state[i, c]
            j += 1
    mask = np.zeros(labels.shape[0], dtype=np.bool_)
    for i in range(labels.shape[0]):
        ci = labels[i]
        if ci >= 0:
            ti = track_of[ci]
            if ti >= 0 and moving[ti] and state[ti, _T] == t:
                mask[i] = True
    return m, next_id, movers, mask


_NO_ORDER = np.zeros(0, dtype=np.int64)
#: the movers when nothing is tracked (one array, so the compiled callers' argument checks
#: see the same object)
_NO_MOVERS = np.zeros((0, 5))
#: read-only all-False masks by length (the moving mask when nothing is tracked)
_NO_MOVING: dict[int, NDArray[np.bool_]] = {}


def _no_moving(n: int) -> NDArray[np.bool_]:
    """A read-only (n,) all-False mask, the same object for the same ``n``."""
    mask = _NO_MOVING.get(n)
    if mask is None:
        if len(_NO_MOVING) >= 64:
            _NO_MOVING.clear()
        mask = _NO_MOVING[n] = np.zeros(n, dtype=bool)
        mask.setflags(write=False)
    return mask


class ObstacleTracker:
    """Tracks clusters between scans (see the module doc for the method and its limits).

    The tracks live in one table (compiled update: prediction, association, correction,
    movers and the moving hits' mask in two calls per scan); :attr:`tracks` gives them as
    :class:`Track` records."""

    def __init__(self, options: TrackerOptions) -> None:
        self.options = options
        #: (cap, 8) track table, rows [0, n): x, y, vx, vy, r, hits, t, id
        self._state = np.zeros((16, 8))
        self._n = 0
        self._next_id = 0
        self._last_t: float | None = None
        #: the last scan's clusters (for drawing)
        self.clusters: Clusters | None = None
        #: (M,) bool: hits of the last scan that belong to a moving track
        self.moving_mask: NDArray[np.bool_] = np.zeros(0, dtype=bool)

    @property
    def tracks(self) -> list[Track]:
        """The current tracks (copies), oldest first."""
        return [
            Track(
                float(r[_X]),
                float(r[_Y]),
                float(r[_VX]),
                float(r[_VY]),
                float(r[_R]),
                int(r[_HITS]),
                float(r[_T]),
                int(r[_ID]),
            )
            for r in self._state[: self._n]
        ]

    def reset(self) -> None:
        self._n = 0
        self._last_t = None
        self.clusters = None

    def update(
        self,
        points: NDArray[np.float64],
        *,
        sensor_xy: tuple[float, float],
        t: float,
        static_distance: NDArray[np.float64] | None = None,
        origin: tuple[float, float] = (0.0, 0.0),
        resolution: float = 1.0,
    ) -> NDArray[np.float64]:
        """Take one scan's hits (M, 2) at time ``t`` (s); return the moving discs (K, 5)
        ``x, y, vx, vy, r`` (m, m/s). ``static_distance`` etc.: the known map's distance
        field (see :func:`cluster_points`)."""
        o = self.options
        cl = cluster_points(
            points,
            sensor_xy,
            tolerance=o.cluster_tolerance,
            max_size=o.max_obstacle_size,
            static_distance=static_distance,
            origin=origin,
            resolution=resolution,
        )
        self.clusters = cl
        t = float(t)
        dt = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        self._last_t = t
        n_c = cl.centres.shape[0]
        if n_c == 0 and self._n == 0:  # nothing tracked and nothing to track (the usual case)
            self.moving_mask = _no_moving(cl.labels.shape[0])
            return _NO_MOVERS
        n, preds, d = _predict(self._state, self._n, t, float(o.track_timeout), cl.centres)
        if n + n_c > self._state.shape[0]:
            grown = np.zeros((max(2 * self._state.shape[0], n + n_c), 8))
            grown[:n] = self._state[:n]
            self._state = grown
        # numpy's own sort order (ties included) for the greedy association
        order = np.argsort(d, axis=None) if n and n_c else _NO_ORDER
        gate = o.max_obstacle_speed * max(dt, 0.05) + 0.3
        self._n, self._next_id, movers, self.moving_mask = _correct(
            self._state,
            n,
            preds,
            d,
            order,
            cl.centres,
            cl.radii,
            cl.labels,
            t,
            gate,
            float(o.max_obstacle_speed),
            float(o.min_obstacle_speed),
            self._next_id,
        )
        return movers

    def movers(self) -> NDArray[np.float64]:
        """(K, 5) the moving tracks ``x, y, vx, vy, r`` (m, m/s)."""
        o = self.options
        rows = [
            (tr.x, tr.y, tr.vx, tr.vy, tr.r)
            for tr in self.tracks
            if tr.hits >= _MIN_HITS and math.hypot(tr.vx, tr.vy) >= o.min_obstacle_speed
        ]
        return np.array(rows, dtype=np.float64).reshape(-1, 5)


def disc_points(
    x: float, y: float, r: float, *, sensor_xy: tuple[float, float] = (0.0, 0.0), n: int = 9
) -> NDArray[np.float64]:
    """(n, 2) points on the half of a disc's rim that faces the sensor (a test helper)."""
    a0 = math.atan2(sensor_xy[1] - y, sensor_xy[0] - x)
    a = a0 + np.linspace(-0.5 * math.pi, 0.5 * math.pi, n)
    return np.stack([x + r * np.cos(a), y + r * np.sin(a)], axis=1)

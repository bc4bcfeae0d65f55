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
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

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


@njit(cache=True)
def _clusters(pts, sx, sy, tol, max_size, dist, ox, oy, res):
    """Compiled clustering (see :func:`cluster_points`): labels (M,), centres (C, 2), radii."""
    m = pts.shape[0]
    labels = np.full(m, -1, dtype=np.int64)
    centres = np.empty((m, 2))
    radii = np.empty(m)
    n_c = 0
    if m < 2:
        return labels, centres[:0], radii[:0]

    def brk(i, j):
        ri = math.hypot(pts[i, 0] - sx, pts[i, 1] - sy)
        rj = math.hypot(pts[j, 0] - sx, pts[j, 1] - sy)
        g = math.hypot(pts[j, 0] - pts[i, 0], pts[j, 1] - pts[i, 1])
        return g > tol + 0.02 * max(ri, rj)

    # start right after a break, so a cluster across the scan's end is contiguous
    first = -1
    for i in range(m):
        if brk(i, (i + 1) % m):
            first = (i + 1) % m
            break
    if first < 0:
        return labels, centres[:0], radii[:0]
    k = 0
    while k < m:
        a = k
        while k + 1 < m and not brk((first + k) % m, (first + k + 1) % m):
            k += 1
        b = k  # the cluster is rotated indices a..b
        k += 1
        n = b - a + 1
        if n < 2:
            continue
        i0 = (first + a) % m
        i1 = (first + b) % m
        span = 0.0
        cx = 0.0
        cy = 0.0
        on_map = 0
        for q in range(a, b + 1):
            i = (first + q) % m
            d0 = math.hypot(pts[i, 0] - pts[i0, 0], pts[i, 1] - pts[i0, 1])
            d1 = math.hypot(pts[i, 0] - pts[i1, 0], pts[i, 1] - pts[i1, 1])
            span = max(span, d0, d1)
            cx += pts[i, 0]
            cy += pts[i, 1]
            if dist.shape[0] > 0:
                ix = int(math.floor((pts[i, 0] - ox) / res))
                iy = int(math.floor((pts[i, 1] - oy) / res))
                if 0 <= ix < dist.shape[1] and 0 <= iy < dist.shape[0]:
                    if dist[iy, ix] < 0.1:
                        on_map += 1
                else:
                    on_map += 1
        if span > max_size or 2 * on_map > n:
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
            labels[(first + q) % m] = n_c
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
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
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


@dataclass
class ObstacleTracker:
    """Tracks clusters between scans (see the module doc for the method and its limits)."""

    options: TrackerOptions
    tracks: list[Track] = field(default_factory=list)
    _next_id: int = 0
    _last_t: float | None = None
    #: the last scan's clusters (for drawing)
    clusters: Clusters | None = None
    #: (M,) bool: hits of the last scan that belong to a moving track
    moving_mask: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def reset(self) -> None:
        self.tracks.clear()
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
        dt = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        self._last_t = t
        self.tracks = [tr for tr in self.tracks if t - tr.t <= o.track_timeout]
        preds = [(tr.x + tr.vx * (t - tr.t), tr.y + tr.vy * (t - tr.t)) for tr in self.tracks]
        gate = o.max_obstacle_speed * max(dt, 0.05) + 0.3
        n_c = cl.centres.shape[0]
        track_of = [-1] * n_c
        if preds and n_c:
            pr = np.array(preds)
            d = np.hypot(
                cl.centres[:, None, 0] - pr[None, :, 0], cl.centres[:, None, 1] - pr[None, :, 1]
            )
            used_t: set[int] = set()
            for flat in np.argsort(d, axis=None):
                ci, ti = divmod(int(flat), len(preds))
                if d[ci, ti] > gate:
                    break
                if track_of[ci] >= 0 or ti in used_t:
                    continue
                track_of[ci] = ti
                used_t.add(ti)
        fresh: list[Track] = []
        for ci in range(n_c):
            cx, cy = float(cl.centres[ci, 0]), float(cl.centres[ci, 1])
            r = float(cl.radii[ci])
            ti = track_of[ci]
            if ti < 0:
                fresh.append(Track(cx, cy, 0.0, 0.0, r, 1, t, self._next_id))
                self._next_id += 1
                continue
            tr = self.tracks[ti]
            h = t - tr.t
            px, py = preds[ti]
            ex, ey = cx - px, cy - py
            tr.x, tr.y = px + _ALPHA * ex, py + _ALPHA * ey
            if h > 1e-9:
                tr.vx += _BETA * ex / h
                tr.vy += _BETA * ey / h
            sp = math.hypot(tr.vx, tr.vy)
            if sp > o.max_obstacle_speed:
                tr.vx *= o.max_obstacle_speed / sp
                tr.vy *= o.max_obstacle_speed / sp
            tr.r = 0.7 * tr.r + 0.3 * r
            tr.hits += 1
            tr.t = t
        self.tracks.extend(fresh)
        movers = self.movers()
        moving_ids = {i for i, tr in enumerate(self.tracks) if self._is_moving(tr) and tr.t == t}
        mask = np.zeros(points.shape[0], dtype=bool)
        for ci in range(n_c):
            if track_of[ci] in moving_ids:
                mask[cl.labels == ci] = True
        self.moving_mask = mask
        return movers

    def _is_moving(self, tr: Track) -> bool:
        return tr.hits >= _MIN_HITS and math.hypot(tr.vx, tr.vy) >= self.options.min_obstacle_speed

    def movers(self) -> NDArray[np.float64]:
        """(K, 5) the moving tracks ``x, y, vx, vy, r`` (m, m/s)."""
        rows = [(tr.x, tr.y, tr.vx, tr.vy, tr.r) for tr in self.tracks if self._is_moving(tr)]
        return np.array(rows, dtype=np.float64).reshape(-1, 5)


def disc_points(
    x: float, y: float, r: float, *, sensor_xy: tuple[float, float] = (0.0, 0.0), n: int = 9
) -> NDArray[np.float64]:
    """(n, 2) points on the half of a disc's rim that faces the sensor (a test helper)."""
    a0 = math.atan2(sensor_xy[1] - y, sensor_xy[0] - x)
    a = a0 + np.linspace(-0.5 * math.pi, 0.5 * math.pi, n)
    return np.stack([x + r * np.cos(a), y + r * np.sin(a)], axis=1)

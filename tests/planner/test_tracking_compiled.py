"""The compiled tracker update equals the Python update it replaced, bit for bit."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from numba import njit

from planner.navigation.local_navigator import _RIM, predicted_rims
from planner.navigation.tracking import (
    ObstacleTracker,
    Track,
    TrackerOptions,
    _clusters,
    cluster_points,
    disc_points,
)


@dataclass
class _Reference:
    """The Python tracker update as it was before it was compiled (the reference)."""

    options: TrackerOptions

    def __post_init__(self) -> None:
        self.tracks: list[Track] = []
        self._next_id = 0
        self._last_t: float | None = None
        self.moving_mask = np.zeros(0, dtype=bool)

    def _is_moving(self, tr: Track) -> bool:
        return tr.hits >= 3 and math.hypot(tr.vx, tr.vy) >= self.options.min_obstacle_speed

    def update(
        self, points, *, sensor_xy, t, static_distance=None, origin=(0.0, 0.0), resolution=1.0
    ):  # noqa: ANN001, ANN201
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
            tr.x, tr.y = px + 0.4 * ex, py + 0.4 * ey
            if h > 1e-9:
                tr.vx += 0.1 * ex / h
                tr.vy += 0.1 * ey / h
            sp = math.hypot(tr.vx, tr.vy)
            if sp > o.max_obstacle_speed:
                tr.vx *= o.max_obstacle_speed / sp
                tr.vy *= o.max_obstacle_speed / sp
            tr.r = 0.7 * tr.r + 0.3 * r
            tr.hits += 1
            tr.t = t
        self.tracks.extend(fresh)
        rows = [(tr.x, tr.y, tr.vx, tr.vy, tr.r) for tr in self.tracks if self._is_moving(tr)]
        movers = np.array(rows, dtype=np.float64).reshape(-1, 5)
        moving_ids = {i for i, tr in enumerate(self.tracks) if self._is_moving(tr) and tr.t == t}
        mask = np.zeros(points.shape[0], dtype=bool)
        for ci in range(n_c):
            if track_of[ci] in moving_ids:
                mask[cl.labels == ci] = True
        self.moving_mask = mask
        return movers


def _scene(rng: np.random.Generator, k: int, discs: list[list[float]]) -> np.ndarray:
    """Hits of a few moving discs (fast ones too, for the speed clip) and a noisy wall."""
    parts = []
    for d in discs:
        x, y, vx, vy, r = d
        parts.append(
            disc_points(x + vx * 0.05 * k, y + vy * 0.05 * k, r, n=int(rng.integers(3, 12)))
        )
    wall = np.stack([np.full(40, 3.0), np.linspace(-2, 2, 40)], axis=1)
    parts.append(wall)
    if rng.random() < 0.3:  # clutter that comes and goes
        parts.append(rng.uniform(-3, 3, size=(int(rng.integers(2, 8)), 2)))
    pts = np.concatenate(parts)
    pts = pts + rng.normal(scale=0.01, size=pts.shape)
    ang = np.arctan2(pts[:, 1], pts[:, 0])
    return pts[np.argsort(ang, kind="stable")]


@pytest.mark.parametrize("seed", range(12))
def test_compiled_tracker_equals_the_python_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    opts = TrackerOptions(
        track_timeout=float(rng.uniform(0.1, 0.6)), max_obstacle_speed=float(rng.uniform(0.5, 2.0))
    )
    new, ref = ObstacleTracker(opts), _Reference(opts)
    discs = [
        [
            rng.uniform(-2, 2),
            rng.uniform(-2, 2),
            rng.uniform(-3, 3),
            rng.uniform(-3, 3),
            rng.uniform(0.1, 0.3),
        ]
        for _ in range(int(rng.integers(1, 5)))
    ]
    dist = np.full((80, 80), 1.0)
    dist[:, 70:] = 0.0  # the wall at x = 3 is on the map
    t = 0.0
    for k in range(60):
        pts = _scene(rng, k, discs)
        t += float(rng.choice([0.05, 0.05, 0.1, 0.0, 0.7]))
        kw = {"sensor_xy": (0.0, 0.0), "t": t}
        if seed % 2:
            kw.update(static_distance=dist, origin=(-0.5, -2.0), resolution=0.05)
        a = new.update(pts, **kw)
        b = ref.update(pts, **kw)
        assert a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))
        assert np.array_equal(new.moving_mask, ref.moving_mask)
        assert new.tracks == ref.tracks


@njit(cache=False)
def _reference_clusters(pts, sx, sy, tol, max_size, dist, ox, oy, res):
    """The clustering kernel as it was, every distance a ``math.hypot`` (the reference)."""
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


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.int64 if a.dtype == np.float64 else a.dtype)


@pytest.mark.parametrize("seed", range(40))
def test_clustering_with_squared_pretests_equals_the_hypot_kernel(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    k = int(rng.integers(0, 5))
    parts = [
        _scene(
            rng,
            int(rng.integers(0, 50)),
            [[*rng.uniform(-2, 2, 2), 0.0, 0.0, rng.uniform(0.05, 0.6)]],
        )
    ]
    if k:  # points exactly at break distances and spans, duplicates
        base = rng.uniform(-2, 2, size=2)
        step = rng.choice([0.15, 0.1, 0.5, 0.0])
        parts.append(base + np.arange(k * 4)[:, None] * np.array([step, 0.0]))
    pts = np.concatenate(parts)
    tol = float(rng.choice([0.15, 0.1, rng.uniform(0.0, 0.4)]))
    size = float(rng.choice([1.0, 0.45, rng.uniform(0.0, 2.0)]))
    dist = np.full((80, 80), 1.0)
    dist[:, 70:] = 0.0
    if seed % 2:
        dist = np.zeros((0, 0))
    args = (pts, float(rng.uniform(-0.5, 0.5)), 0.0, tol, size, dist, -0.5, -2.0, 0.05)
    got = _clusters(*args)
    exp = _reference_clusters(*args)
    for g, e in zip(got, exp, strict=True):
        assert g.shape == e.shape and np.array_equal(_bits(g), _bits(e))


def test_compiled_rims_equal_the_vectorised_form() -> None:
    rng = np.random.default_rng(5)
    for _ in range(300):
        k = int(rng.integers(0, 5))
        movers = rng.normal(size=(k, 5))
        movers[:, 4] = np.abs(movers[:, 4])
        if k and rng.random() < 0.3:
            movers[0, 2:4] = 0.0  # no relative motion (uu below 1e-9 with vel 0)
        xy = tuple(rng.normal(size=2))
        vel = (0.0, 0.0) if rng.random() < 0.3 else tuple(rng.normal(size=2))
        horizon = float(rng.uniform(0.5, 2.0))
        px = movers[:, 0] - xy[0]
        py = movers[:, 1] - xy[1]
        ux = movers[:, 2] - vel[0]
        uy = movers[:, 3] - vel[1]
        uu = ux * ux + uy * uy
        t = np.where(uu > 1e-9, -(px * ux + py * uy) / np.maximum(uu, 1e-9), 0.0)
        t = np.clip(t, 0.0, horizon)
        cx = movers[:, 0] + movers[:, 2] * t
        cy = movers[:, 1] + movers[:, 3] * t
        r = movers[:, 4]
        exp = np.stack(
            [
                cx[:, None] + r[:, None] * _RIM[None, :, 0],
                cy[:, None] + r[:, None] * _RIM[None, :, 1],
            ],
            axis=2,
        ).reshape(-1, 2)
        got = predicted_rims(movers, xy, vel, horizon)  # type: ignore[arg-type]
        assert got.shape == exp.shape and np.array_equal(_bits(got), _bits(exp))

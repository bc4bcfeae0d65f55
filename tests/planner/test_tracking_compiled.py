"""The compiled tracker update equals the Python update it replaced, bit for bit."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from planner.navigation.tracking import (
    ObstacleTracker,
    Track,
    TrackerOptions,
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

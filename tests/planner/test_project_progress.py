"""The path tracker's progress projection skips segments that cannot hold the nearest point
(a lower bound from their start): it returns what measuring every segment returns, bit for
bit, on random paths (loops, repeated vertices, long and short segments)."""

from __future__ import annotations

import math

import numpy as np

from planner.control.path_tracker import _project_progress


def _every_segment(path, s, progress, window, x, y):  # type: ignore[no-untyped-def]
    """The projection before the skip (the binary-search start kept: it skips nothing)."""
    best_d = math.inf
    best_s = progress
    lo = progress - 1e-9
    k0 = 0
    if lo == lo:
        k0 = max(int(np.searchsorted(s, lo, side="left")) - 1, 0)
    for k in range(k0, path.shape[0] - 1):
        if s[k + 1] < lo:
            continue
        if s[k] > progress + window:
            break
        ax, ay = path[k, 0], path[k, 1]
        bx, by = path[k + 1, 0] - ax, path[k + 1, 1] - ay
        l2 = max(bx * bx + by * by, 1e-18)
        t = min(max(((x - ax) * bx + (y - ay) * by) / l2, 0.0), 1.0)
        sp = s[k] + t * math.sqrt(l2)
        if sp < progress - 1e-9 or sp > progress + window:
            sp = min(max(sp, progress), progress + window)
            seg = s[k + 1] - s[k]
            t = 0.0 if seg <= 0 else min(max((sp - s[k]) / seg, 0.0), 1.0)
        dx, dy = x - (ax + t * bx), y - (ay + t * by)
        d = dx * dx + dy * dy
        if d < best_d:
            best_d = d
            best_s = s[k] + t * (s[k + 1] - s[k])
    return max(progress, best_s)


def _arc(path: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])


def test_the_projection_is_the_one_of_every_segment() -> None:
    rng = np.random.default_rng(17)
    for case in range(400):
        n = int(rng.integers(2, 60))
        kind = case % 4
        if kind == 0:  # a grid path: short steps
            path = np.cumsum(rng.choice([-0.05, 0.0, 0.05], size=(n, 2)), axis=0)
        elif kind == 1:  # a loop that comes back near its start
            a = np.linspace(0.0, float(rng.uniform(1.5, 2.5)) * math.pi, n)
            path = np.stack([np.cos(a), np.sin(a)], axis=1) * float(rng.uniform(0.3, 3.0))
        elif kind == 2:  # long, uneven segments far from the origin
            path = 100.0 + np.cumsum(rng.normal(scale=2.0, size=(n, 2)), axis=0)
        else:  # repeated vertices
            path = np.repeat(rng.normal(size=(max(n // 2, 2), 2)), 2, axis=0)
        s = _arc(path)
        for _ in range(12):
            i = int(rng.integers(0, len(path)))
            x, y = path[i] + rng.normal(scale=float(rng.choice([1e-9, 0.02, 0.5, 3.0])), size=2)
            progress = float(rng.uniform(-0.5, s[-1] + 0.5))
            window = float(rng.choice([0.0, 0.3, 1.5, 50.0]))
            got = _project_progress(path, s, progress, window, float(x), float(y))
            want = _every_segment(path, s, progress, window, float(x), float(y))
            assert got == want, (case, progress, window, x, y)
    path = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    s = _arc(path)
    assert _project_progress(path, s, 0.0, 5.0, math.nan, 0.0) == 0.0  # NaN: the progress
    assert _project_progress(path, s, 0.2, 5.0, 1.5, 0.3) == 1.5

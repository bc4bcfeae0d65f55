"""Cluttered benchmark worlds in the style of BARN (Perille et al. 2020, "Benchmarking Metric
Ground Navigation", IEEE SSRR): our own generator following the published method.

Each world is a walled corridor 4.5 m wide. Its middle 4.5 m is an obstacle field on a
0.15 m lattice (30 x 30 cells) filled by a cellular automaton:

1. every lattice cell is an obstacle with probability ``fill`` (drawn per world from
   ``fill_range``);
2. ``smooth`` rounds (drawn from 0-4) of the automaton: a free cell with at least 5 of its
   8 neighbours occupied becomes an obstacle, an obstacle with fewer than 2 occupied
   neighbours becomes free (specks vanish, clusters grow into blobs with channels between);
3. the world is kept only when the robot's footprint (a disc of ``robot_radius`` plus
   ``margin``, 0.1 m: the planner's inscribed zone is 0.05 m, and 5 cm more on each side
   leave room to steer) fits along a path from the start to the goal:
   a flood fill of the free space eroded by that disc; otherwise the automaton runs again
   with the next draw of the same seeded RNG.

The start is 1.0 m before the field, the goal 1.5 m beyond it (on the corridor's centre
line). Difficulty measures (BARN's): the distance to the closest obstacle along the
reference path (mean and minimum), dispersion (mean number of free/occupied alternations
along 16 rays of 2 m from the path's points), the fill fraction, tortuosity (path length /
straight distance). The reference path is the shortest 8-connected path through the eroded
free space (Dijkstra on the grid, exact), its length ``ref_length`` gives BARN's optimal time
``OT = ref_length / 2 m/s``.

One seed gives one suite: world ``i`` of suite seed ``s`` uses the RNG
``default_rng([s, i])``.

Example::

    w = generate_world(0, 0)
    assert w.grid.resolution == 0.05 and w.ref_length > 7.0
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from planner.kernels import njit
from planner.types import Pose2D
from planner.world.grid import OccupancyGrid

RES = 0.05
LATTICE = 0.15
CELLS = 30  # lattice cells across and along the field
WIDTH = LATTICE * CELLS  # 4.5 m
BEFORE = 1.5  # m of corridor before the field (start at 1.0 m before it)
AFTER = 2.5  # m of corridor after the field (goal at 1.5 m after it)
WALL = 0.1


@dataclass(frozen=True, eq=False)
class BarnWorld:
    """One generated world.

    Attributes:
        name: ``barn_<suite seed>_<index>``.
        grid: the occupancy grid (walls and the obstacle field), 0.05 m cells.
        start, goal: the start pose and goal (m, rad).
        ref_length: length of the reference path, m.
        metrics: difficulty measures (see the module doc).
        lattice: (30, 30) bool, the obstacle field ``[row along x, col along y]``.
    """

    name: str
    grid: OccupancyGrid
    start: Pose2D
    goal: tuple[float, float]
    ref_length: float
    metrics: dict[str, float]
    lattice: NDArray[np.bool_]


def _automaton(rng: np.random.Generator, fill: float, smooth: int) -> NDArray[np.bool_]:
    cells = rng.random((CELLS, CELLS)) < fill
    kernel = np.ones((3, 3))
    kernel[1, 1] = 0.0
    for _ in range(smooth):
        n = ndimage.convolve(cells.astype(np.float64), kernel, mode="constant")
        cells = (n >= 5) | (cells & (n >= 2))
    return cells


def _raster(cells: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """(H, W) occupancy (row = y) of the corridor with the field ``cells[ix, iy]``."""
    k = int(round(LATTICE / RES))
    w = int(round((BEFORE + WIDTH + AFTER) / RES))
    wall = int(round(WALL / RES))
    h = int(round(WIDTH / RES)) + 2 * wall
    occ = np.zeros((h, w), dtype=bool)
    occ[:wall, :] = occ[-wall:, :] = True
    occ[:, :wall] = occ[:, -wall:] = True
    x0 = int(round(BEFORE / RES))
    field = np.kron(cells.T, np.ones((k, k), dtype=bool))  # rows = y
    occ[wall : wall + field.shape[0], x0 : x0 + field.shape[1]] |= field
    return occ


@njit(cache=True)
def _dijkstra(free, sy, sx, gy, gx, res):
    """Shortest 8-connected path on ``free`` (no corner cutting): its length (m; inf if
    none) and its cells (K, 2) ``iy, ix``."""
    h, w = free.shape
    dist = np.full((h, w), np.inf)
    parent = np.full((h, w), -1, dtype=np.int64)
    dist[sy, sx] = 0.0
    heap = [(0.0, sy, sx)]
    d2 = math.sqrt(2.0)
    while heap:
        d, y, x = heapq.heappop(heap)
        if d > dist[y, x]:
            continue
        if y == gy and x == gx:
            n = 1
            c = gy * w + gx
            while c != sy * w + sx:
                c = parent[c // w, c % w]
                n += 1
            cells = np.empty((n, 2), dtype=np.int64)
            c = gy * w + gx
            for k in range(n - 1, -1, -1):
                cells[k, 0] = c // w
                cells[k, 1] = c % w
                if k > 0:
                    c = parent[c // w, c % w]
            return d * res, cells
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy == 0 and dx == 0:
                    continue
                ny, nx = y + dy, x + dx
                if ny < 0 or nx < 0 or ny >= h or nx >= w or not free[ny, nx]:
                    continue
                if dy != 0 and dx != 0 and not (free[y, nx] and free[ny, x]):
                    continue
                nd = d + (d2 if dy != 0 and dx != 0 else 1.0)
                if nd < dist[ny, nx]:
                    dist[ny, nx] = nd
                    parent[ny, nx] = y * w + x
                    heapq.heappush(heap, (nd, ny, nx))
    return np.inf, np.zeros((0, 2), dtype=np.int64)


def _dispersion(occ: NDArray[np.bool_], cells: NDArray[np.int64]) -> float:
    angles = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    steps = np.arange(1, int(2.0 / RES) + 1)
    sample = cells[:: max(1, len(cells) // 40)]
    ys = sample[:, 0, None, None] + np.sin(angles)[None, :, None] * steps[None, None, :]
    xs = sample[:, 1, None, None] + np.cos(angles)[None, :, None] * steps[None, None, :]
    ys = np.clip(ys.astype(np.int64), 0, occ.shape[0] - 1)
    xs = np.clip(xs.astype(np.int64), 0, occ.shape[1] - 1)
    ray = occ[ys, xs]
    return float(np.sum(ray[..., 1:] != ray[..., :-1])) / max(len(sample), 1)


def generate_world(
    suite_seed: int,
    index: int,
    *,
    robot_radius: float = 0.105,
    margin: float = 0.1,
    fill_range: tuple[float, float] = (0.15, 0.35),
) -> BarnWorld:
    """World ``index`` of the suite ``suite_seed`` (see the module doc)."""
    rng = np.random.default_rng([int(suite_seed), int(index)])
    wall = int(round(WALL / RES))
    y_mid = wall * RES + WIDTH / 2
    start = (BEFORE - 1.0, y_mid)
    goal = (BEFORE + WIDTH + 1.5, y_mid)
    s = (int(start[1] / RES), int(start[0] / RES))
    g = (int(goal[1] / RES), int(goal[0] / RES))
    for _ in range(1000):
        fill = float(rng.uniform(*fill_range))
        smooth = int(rng.integers(0, 5))
        cells = _automaton(rng, fill, smooth)
        occ = _raster(cells)
        # the planner's inscribed zone: a cell is usable when the disc fits around it
        d = ndimage.distance_transform_edt(~occ) * RES
        free = d > robot_radius + margin
        if not (free[s] and free[g]):
            continue
        length, path = _dijkstra(free, s[0], s[1], g[0], g[1], RES)
        if math.isfinite(length):
            break
    else:  # pragma: no cover - a fill range this dense never lets a robot through
        raise ValueError(f"no passable world in 1000 draws (fill {fill_range})")
    along = d[path[:, 0], path[:, 1]] - robot_radius
    metrics = {
        "fill": float(cells.mean()),
        "smooth": float(smooth),
        "mean_clearance": float(along.mean()),
        "min_clearance": float(along.min()),
        "dispersion": _dispersion(occ, path),
        "tortuosity": float(length) / (goal[0] - start[0]),
    }
    grid = OccupancyGrid.from_bool(occ, resolution=RES, source=f"barn_{suite_seed}_{index}")
    return BarnWorld(
        f"barn_{suite_seed}_{index}",
        grid,
        Pose2D(start[0], start[1], 0.0),
        goal,
        float(length),
        metrics,
        cells,
    )


def stale_map(world: BarnWorld, *, seed: int, drop: float = 0.3) -> OccupancyGrid:
    """The world's map gone out of date: a fraction ``drop`` of the obstacle field's blobs
    (8-connected components of the lattice) is missing from it (they were put there after
    the map was made; the laser still sees them)."""
    rng = np.random.default_rng([int(seed), 7])
    labels, n = ndimage.label(world.lattice, structure=np.ones((3, 3)))
    gone = np.flatnonzero(rng.random(n) < drop) + 1
    cells = world.lattice & ~np.isin(labels, gone)
    return OccupancyGrid.from_bool(_raster(cells), resolution=RES, source=f"{world.name}_stale")

"""Cluttered test worlds: a walled field of random discs and boxes (fixed seed), with a free
start and goal the robot can reach.

Our own generator for mapless and stale-map runs (not the BARN worlds): obstacles are drawn
one by one at uniform positions, discs of radius ``size/2`` or boxes of side ``size`` (both
uniform in ``[min_size, max_size]``), until they cover ``density`` of the field; none comes
within ``clear_radius`` of the start or the goal. A world is kept only if the start and the
goal are joined through cells a disc of ``passage_radius`` fits through (8-connected free
space of the inflated grid); otherwise the next draw of the same generator is tried, so a seed
always gives the same world.

Example::

    world = cluttered_field(12.0, 6.0, density=0.12, seed=3)
    world.grid.data.shape            # (120, 240)
    world.start, world.goal          # (x, y) m, free and joined
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from planner.world.edt import distance_to_features
from planner.world.grid import OCC_FREE, OCC_OCCUPIED, OCC_UNKNOWN, OccupancyGrid

RESOLUTION = 0.05
#: unknown band + wall around the field, m
_BORDER = 0.25
_WALL = 0.15


@dataclass(frozen=True, eq=False)
class ClutteredWorld:
    """A generated world: the grid, and a start and goal (x, y) in metres."""

    grid: OccupancyGrid
    start: tuple[float, float]
    goal: tuple[float, float]
    seed: int
    density: float


def _draw(
    rng: np.random.Generator,
    width: float,
    height: float,
    density: float,
    min_size: float,
    max_size: float,
    keep: list[tuple[float, float]],
    clear_radius: float,
) -> np.ndarray:
    h, w = round(height / RESOLUTION), round(width / RESOLUTION)
    data = np.full((h, w), OCC_UNKNOWN, dtype=np.int8)
    b = round(_BORDER / RESOLUTION)
    i = round((_BORDER + _WALL) / RESOLUTION)
    data[b : h - b, b : w - b] = OCC_OCCUPIED
    data[i : h - i, i : w - i] = OCC_FREE
    ys, xs = np.mgrid[0:h, 0:w]
    cx = (xs + 0.5) * RESOLUTION
    cy = (ys + 0.5) * RESOLUTION
    inner = (data == OCC_FREE).sum()
    covered = np.zeros((h, w), dtype=bool)
    lo = _BORDER + _WALL
    for _ in range(10_000):
        if covered.sum() >= density * inner:
            break
        size = rng.uniform(min_size, max_size)
        x = rng.uniform(lo, width - lo)
        y = rng.uniform(lo, height - lo)
        if any(math.hypot(x - kx, y - ky) < clear_radius + size for kx, ky in keep):
            continue
        if rng.random() < 0.5:
            shape = (cx - x) ** 2 + (cy - y) ** 2 <= (0.5 * size) ** 2
        else:
            a = rng.uniform(0.0, math.pi)
            u = (cx - x) * math.cos(a) + (cy - y) * math.sin(a)
            v = -(cx - x) * math.sin(a) + (cy - y) * math.cos(a)
            shape = (np.abs(u) <= 0.5 * size) & (np.abs(v) <= 0.35 * size)
        covered |= shape & (data == OCC_FREE)
    data[covered] = OCC_OCCUPIED
    return data


def _joined(
    data: np.ndarray, start: tuple[float, float], goal: tuple[float, float], r: float
) -> bool:
    lethal = data != OCC_FREE
    room = distance_to_features(lethal, resolution=RESOLUTION) > r
    labels, _ = ndimage.label(room, structure=np.ones((3, 3)))
    (sx, sy), (gx, gy) = ((int(p[0] / RESOLUTION), int(p[1] / RESOLUTION)) for p in (start, goal))
    a, b = labels[sy, sx], labels[gy, gx]
    return bool(a != 0 and a == b)


def cluttered_field(
    width: float,
    height: float,
    *,
    density: float,
    seed: int,
    min_size: float = 0.2,
    max_size: float = 0.7,
    clear_radius: float = 0.6,
    passage_radius: float = 0.2,
    attempts: int = 50,
) -> ClutteredWorld:
    """A ``width`` x ``height`` m field (0.05 m cells, origin (0, 0)) with ``density`` of its
    free interior covered by obstacles; start near the west wall, goal near the east wall
    (see the module doc). Raises ValueError if no joined world is found in ``attempts``."""
    if not 0.0 <= density < 0.6:
        raise ValueError(f"density must be in [0, 0.6), got {density!r}")
    rng = np.random.default_rng(seed)
    start = (_BORDER + _WALL + 0.6, 0.5 * height)
    goal = (width - _BORDER - _WALL - 0.6, 0.5 * height)
    for _ in range(attempts):
        data = _draw(rng, width, height, density, min_size, max_size, [start, goal], clear_radius)
        if _joined(data, start, goal, passage_radius):
            grid = OccupancyGrid(
                data, resolution=RESOLUTION, source=f"clutter:seed={seed},density={density:g}"
            )
            return ClutteredWorld(grid, start, goal, seed, density)
    raise ValueError(f"no joined cluttered world in {attempts} attempts (seed {seed})")

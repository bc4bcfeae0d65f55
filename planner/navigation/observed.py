"""The map as the robot sees it now: the static map plus laser points and marked traps.

A costmap_2d obstacle layer in its simplest form, for replanning: every laser point marks its
cell, every virtual obstacle (a disc marked where the robot got stuck) marks the cells whose
centres it covers, and the robot's own cell is never marked (noise next to the robot must not
trap the start).

Example::

    seen = observed_grid(grid, hits, discs=[(1.0, 2.0, 0.25)], keep_xy=(pose.x, pose.y))
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from planner.world.grid import OccupancyGrid

#: Occupancy written for an observed or virtual obstacle.
OBSERVED = 100

Disc = tuple[float, float, float]


def observed_grid(
    grid: OccupancyGrid,
    points: NDArray[np.float64] | None,
    *,
    discs: Sequence[Disc] = (),
    keep_xy: tuple[float, float] | None = None,
) -> OccupancyGrid:
    """``grid`` with the cells under ``points`` (M, 2) and inside ``discs`` (x, y, radius; m)
    marked occupied, except the cell at ``keep_xy`` (the robot's). Returns ``grid`` itself
    when there is nothing to mark."""
    has_points = points is not None and points.shape[0] > 0
    if not has_points and not discs:
        return grid
    data = grid.data.copy()
    geo = grid.geometry
    if points is not None and has_points:
        ix, iy = geo.world_to_grid(points)
        ok = geo.in_bounds(ix, iy)
        data[iy[ok], ix[ok]] = OBSERVED
    for vx, vy, vr in discs:
        r = int(np.ceil(vr / geo.resolution))
        cx, cy = (int(v) for v in geo.world_to_grid(np.array([vx, vy])))
        ys, xs = np.mgrid[cy - r : cy + r + 1, cx - r : cx + r + 1]
        centres = geo.grid_to_world(xs, ys)
        inside = (np.hypot(centres[..., 0] - vx, centres[..., 1] - vy) <= vr) & geo.in_bounds(
            xs, ys
        )
        data[ys[inside], xs[inside]] = OBSERVED
    if keep_xy is not None:
        rx, ry = (int(v) for v in geo.world_to_grid(np.asarray(keep_xy, dtype=np.float64)))
        if bool(geo.in_bounds(rx, ry)):
            data[ry, rx] = grid.data[ry, rx]
    return OccupancyGrid(data, resolution=grid.resolution, origin=grid.origin, source=grid.source)

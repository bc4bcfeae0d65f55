"""Map-edit strokes without a browser: a stroke changes exactly the cells within the brush
radius of its polyline and reports that count; the tiles a window touches."""

from __future__ import annotations

import numpy as np

from planner.world.grid import OccupancyGrid
from studio.edit_overlay import TILE, tiles_of
from studio.map_edit import paint_stroke


def test_paint_stroke_counts_exactly_the_cells_it_changed() -> None:
    grid = OccupancyGrid(np.zeros((600, 700), np.int8), 0.05, (-1.0, -2.0, 0.0))
    data = grid.data.copy()
    pts = [(1.0, 1.0), (3.0, 1.0)]
    n = paint_stroke(data, grid, pts, 0.2, 100)
    # brute force: cell centres within 0.2 m of the segment
    iy, ix = np.mgrid[0:600, 0:700]
    cx, cy = -1.0 + (ix + 0.5) * 0.05, -2.0 + (iy + 0.5) * 0.05
    px = np.clip(cx, 1.0, 3.0)
    near = np.hypot(cx - px, cy - 1.0) <= 0.2 + 1e-9
    assert n == int(near.sum()) == int(np.count_nonzero(data == 100))
    assert not np.any(data[~near])
    assert paint_stroke(data, grid, pts, 0.2, 100) == 0  # painted already: nothing changes
    assert paint_stroke(data, grid, [(-50.0, -50.0)], 0.2, 100) == 0  # off the map


def test_tiles_of_a_window() -> None:
    assert tiles_of((0, 1, 0, 1), 2000, 2000) == [(0, 0)]
    assert tiles_of((TILE - 1, TILE + 1, 0, 1), 2000, 2000) == [(0, 0), (1, 0)]
    assert tiles_of((1990, 2100, 1990, 2100), 2000, 2000) == [(7, 7)]

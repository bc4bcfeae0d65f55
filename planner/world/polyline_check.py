"""Does a polyline cross a wall? For moving obstacles the user draws: their centre line must
stay on free cells of the world (a path through a wall is refused, not driven).

Example::

    import numpy as np
    from planner.world.grid import OccupancyGrid

    data = np.zeros((20, 40), np.int8)
    data[:, 20] = 100                          # a wall at x = 1.0 m
    g = OccupancyGrid(data, resolution=0.05, origin=(0.0, 0.0, 0.0))
    occ = g.data >= 65
    assert first_blocked(occ, g.geometry, [(0.2, 0.5), (0.8, 0.5)]) is None
    hit = first_blocked(occ, g.geometry, [(0.2, 0.5), (1.8, 0.5)])
    assert hit is not None and abs(hit[0] - 1.0) < 0.05
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from planner.world.grid import GridGeometry


def first_blocked(
    occupied: NDArray[np.bool_],
    geometry: GridGeometry,
    points: Sequence[tuple[float, float]] | NDArray[np.float64],
) -> tuple[float, float] | None:
    """The first point (world m) along the polyline ``points`` (N, 2) that lies on an
    occupied cell of ``occupied`` (H, W) or outside the grid, sampled every half cell; None
    when the whole line is on free cells."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if p.shape[0] == 0:
        return None
    step = 0.5 * geometry.resolution
    samples = [p[:1]]
    for a, b in zip(p[:-1], p[1:], strict=True):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / step)))
        t = np.arange(1, n + 1, dtype=np.float64)[:, None] / n
        samples.append(a + t * (b - a))
    pts = np.concatenate(samples)
    ix, iy = geometry.world_to_grid(pts)
    inside = geometry.in_bounds(ix, iy)
    bad = ~inside
    bad[inside] = occupied[iy[inside], ix[inside]]
    if not bad.any():
        return None
    k = int(np.argmax(bad))
    return float(pts[k, 0]), float(pts[k, 1])

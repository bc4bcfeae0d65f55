"""Static clearance: how far the robot is from the map's walls, and how much room a path has.

:class:`StaticClearance` holds, for one map, the lethal cells and their exact distance field
(Felzenszwalb EDT of the cell centres). It answers two questions with one definition:

* :meth:`StaticClearance.at`: distance (m) from a point to the nearest lethal cell taken as a
  square, exact within a window and a lower bound beyond it (the simulator's and the
  simulated robot node's collision test, after subtracting the robot radius);
* :meth:`StaticClearance.of_footprint`: the same for the robot's body (a disc or a polygon,
  :class:`~planner.world.footprint.Footprint`) at a pose: distance from its surface to the
  nearest lethal cell, negative on overlap (the collision test with any footprint);
* :meth:`StaticClearance.along`: the clearance a path has at each vertex, as a laser on the
  path would measure it (cell boundaries sit half a cell nearer than their centres): what
  ``adaptive_rho0`` shrinks the repulsion range to.

Example::

    sc = StaticClearance(grid, lethal_threshold=65)
    sc.at((1.0, 2.0), window=0.6)      # metres to the nearest wall (0 outside the map)
    sc.along(plan.path)                # (N,) metres
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.kernels import njit
from planner.types import Pose2D
from planner.world.costmap import Costmap
from planner.world.edt import distance_to_features
from planner.world.footprint import Footprint, polygon_pose_clearance
from planner.world.geometry import distance_to_cells
from planner.world.grid import OccupancyGrid


@njit(cache=True)
def _clearance_at_point(
    occupied: NDArray[np.bool_],
    distance: NDArray[np.float64],
    ox: float,
    oy: float,
    res: float,
    x: float,
    y: float,
    window: float,
) -> float:
    """:meth:`StaticClearance.at` of the point ``(x, y)`` (m) on the lethal cells
    ``occupied`` (H, W) and their centre-distance field ``distance`` (H, W), m, of a grid at
    ``(ox, oy)`` with cells of ``res`` m: the exact distance to the nearest lethal square
    within ``window`` m, else a lower bound; 0 outside the map or for a non-finite point."""
    fx = (x - ox) / res
    fy = (y - oy) / res
    h, w = occupied.shape
    if not (0.0 <= fx < w and 0.0 <= fy < h):  # also False for NaN
        return 0.0
    cx = int(math.floor(fx))
    cy = int(math.floor(fy))
    r = int(math.ceil(window / res)) + 1
    d = distance_to_cells(occupied, fx, fy, r) * res
    if d <= window:
        return d
    e = distance[cy, cx] - res
    return e if e > window else window  # max(window, e), as Python's max picks


class StaticClearance:
    """Distances to the lethal cells (occupancy >= ``lethal_threshold``) of ``grid``.

    Attributes:
        grid: the map.
        occupied: (H, W) bool, the lethal cells.
        distance: (H, W) float64, m, from each cell centre to the nearest lethal centre.
    """

    def __init__(self, grid: OccupancyGrid, *, lethal_threshold: int) -> None:
        self.grid = grid
        self.lethal_threshold = int(lethal_threshold)
        self.occupied: NDArray[np.bool_] = grid.data >= self.lethal_threshold
        self.distance: NDArray[np.float64] = distance_to_features(
            self.occupied, resolution=grid.resolution
        )

    def at(self, xy: ArrayLike, window: float) -> float:
        """Distance (m) from the point ``xy`` (2,) to the nearest lethal cell (a square):
        exact within ``window`` metres, else a lower bound from the centre-distance field;
        0 outside the map (outside counts as touching a wall)."""
        p = np.asarray(xy, dtype=np.float64).reshape(2)
        return self._at_xy(float(p[0]), float(p[1]), window)

    def _at_xy(self, x: float, y: float, window: float) -> float:
        """:meth:`at` of the point ``(x, y)``, m (0 for a non-finite point)."""
        geo = self.grid.geometry
        return _clearance_at_point(
            self.occupied, self.distance, geo.origin_x, geo.origin_y, geo.resolution,
            float(x), float(y), float(window),
        )  # fmt: skip

    def of_footprint(self, footprint: Footprint, pose: Pose2D, window: float = 0.5) -> float:
        """Clearance (m) of the unpadded body ``footprint`` at ``pose`` to the lethal cells:
        exact within ``window`` m of the body, else a lower bound; negative on overlap (a
        disc: minus the overlap depth; a polygon: minus a lower bound of it). A robot whose
        centre leaves the map overlaps it by its radius."""
        if not footprint.is_polygon:
            r = footprint.radius
            return self._at_xy(float(pose.x), float(pose.y), r + window) - r
        geo = self.grid.geometry
        c = polygon_pose_clearance(
            self.occupied,
            self.distance,
            geo.origin_x,
            geo.origin_y,
            geo.resolution,
            footprint.polygon,
            float(pose.x),
            float(pose.y),
            float(pose.theta),
            float(window),
            footprint.body_circumscribed_radius,
        )
        return float(c)

    def along(self, path: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N,) static clearance (m) at the vertices of ``path`` (N, 2), as a laser on the
        path would measure it: the cell's centre distance less half a cell."""
        g = self.grid
        ix, iy = g.world_to_grid(path)
        ix = np.clip(ix, 0, g.width - 1)
        iy = np.clip(iy, 0, g.height - 1)
        out: NDArray[np.float64] = self.distance[iy, ix] - 0.5 * g.resolution
        return out


class CostmapClearance:
    """:meth:`StaticClearance.along` on a costmap's distance field: the clearance a plan has
    on what the robot knew when it planned (the combined static and obstacle layers; exact up
    to the inflation radius, at least that radius beyond)."""

    def __init__(
        self, costmap: Costmap, grid: OccupancyGrid, *, static: StaticClearance | None = None
    ) -> None:
        self.costmap = costmap
        #: the known map (same placement as the costmap)
        self.grid = grid
        #: (H, W) m, the costmap's distance to its nearest lethal cell
        self.distance = costmap.distance
        #: the known map's own clearance (None: not given): what the collision prediction
        #: checks besides the laser points. The obstacle layer's cells are laser hits, and a
        #: hit's cell reaches up to a cell nearer than the surface it hit (a 0.41 m gap reads
        #: 0.31 m); the prediction checks the hits themselves exactly instead.
        self.static = static

    def along(self, path: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N,) clearance (m) at the vertices of ``path`` (N, 2), less half a cell."""
        geo = self.costmap.geometry
        ix, iy = geo.world_to_grid(path)
        ix = np.clip(ix, 0, geo.width - 1)
        iy = np.clip(iy, 0, geo.height - 1)
        out: NDArray[np.float64] = self.costmap.distance[iy, ix] - 0.5 * geo.resolution
        return out

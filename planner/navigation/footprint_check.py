"""The planner's footprint check: does the robot's polygon, heading along the plan, fit?

A* plans for a point on the costmap, keeping the inscribed radius (plus ``safety_margin``)
from every lethal cell: enough for a disc, not always for a polygon whose corners reach out to
the circumscribed radius. costmap_2d's answer (``InflationLayer``'s circumscribed cost, the
footprint checks of its planners and controllers): a pose farther than the circumscribed
radius from every lethal cell is free at any heading, so only the poses nearer than that
need the polygon test. :func:`plan_footprint_conflict` does exactly that along a plan: each
vertex, heading along the path (the last one along its final segment), is skipped when its
cell is farther than the padded footprint's circumscribed radius from a lethal cell (plus
half a cell's diagonal, the cell-centre distance being approximate), else the padded polygon
is placed there and tested against the lethal cells (compiled,
:func:`~planner.world.footprint.polygon_cell_clearance`).

:class:`~planner.navigation.global_navigator.GlobalNavigator` runs it on every plan it adopts
and reports a conflict as a ``footprint`` event (the studio and the ROS log show it): the
path is kept (the robot may turn to fit where the tangent heading does not), but the user
knows where the plan asks more than the inscribed radius guarantees.

Example (not run)::

    hit = plan_footprint_conflict(costmap, fp, plan.path)
    if hit is not None:
        print("the footprint touches a wall at", plan.path[hit])
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.world.costmap import LETHAL_OBSTACLE, Costmap
from planner.world.footprint import Footprint, polygon_cell_clearance, transform_points


def path_headings(path: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N,) heading (rad) along ``path`` (N, 2) at each vertex: towards the next vertex (the
    last one keeps its incoming heading; a single point heads 0)."""
    n = path.shape[0]
    if n < 2:
        return np.zeros(n)
    d = np.diff(path, axis=0)
    h = np.arctan2(d[:, 1], d[:, 0])
    return np.append(h, h[-1])


def plan_footprint_conflict(
    costmap: Costmap, footprint: Footprint, path: NDArray[np.float64]
) -> int | None:
    """The index of the first vertex of ``path`` (N, 2) where the padded footprint, heading
    along the path, overlaps a lethal cell of ``costmap``; None if it fits everywhere (and
    always None for a disc footprint, which the costmap already accounts for)."""
    if not footprint.is_polygon or path.shape[0] == 0:
        return None
    geo = costmap.geometry
    res = geo.resolution
    lethal = costmap.cost >= LETHAL_OBSTACLE
    poly = footprint.padded_polygon
    reach = footprint.circumscribed_radius + res * math.sqrt(0.5)
    ix, iy = geo.world_to_grid(path)
    ix = np.clip(ix, 0, geo.width - 1)
    iy = np.clip(iy, 0, geo.height - 1)
    near = costmap.distance[iy, ix] <= reach
    if not near.any():
        return None
    heading = path_headings(path)
    for k in np.flatnonzero(near):
        world = transform_points(poly, float(path[k, 0]), float(path[k, 1]), float(heading[k]))
        c = polygon_cell_clearance(lethal, geo.origin_x, geo.origin_y, res, world, res)
        if c < 0.0:
            return int(k)
    return None

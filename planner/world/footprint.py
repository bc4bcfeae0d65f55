"""The robot's footprint: a disc or a simple polygon, its radii, and compiled collision tests.

A :class:`Footprint` is the robot's body in its own frame (``base_link``: metres, x forward,
y left): the polygon of the ``footprint`` parameter, or the disc of ``robot_radius`` when
``footprint`` is ``[]``, plus ``footprint_padding``. Its radii follow costmap_2d
(``footprint.cpp``, ``calculateMinAndMaxDistances`` on the padded footprint):

* inscribed radius = the smallest distance from the origin to an edge: a disc of it always
  fits inside the robot, so a cell nearer a wall than it is in collision for every heading
  (the costmap's INSCRIBED_INFLATED_OBSTACLE, 253, zone);
* circumscribed radius = the largest distance from the origin to a vertex: a cell farther
  from every wall than it is free for every heading (costmap_2d's "circumscribed cost":
  between the two, the answer depends on the heading, and only a footprint check tells).

Padding (``padFootprint``) moves every vertex ``padding`` metres away from the robot's axes
in x and in y; a disc grows by ``padding`` (costmap_2d pads the 16-gon it approximates a
disc with; the disc itself is kept exact here). Padding is for planning: collision checks
and clearances use the unpadded body (:attr:`Footprint.polygon`), the robot's real shape.

Collision kernels (numba, ``cache=True``) take the polygon placed at a pose
(:meth:`Footprint.at`): signed clearance to occupied grid cells (each a square), to discs,
and to points; point-in-polygon. Clearance is the distance from the robot's surface to the
nearest obstacle (0 touching); a negative value is an overlap, its magnitude a lower bound of
the penetration depth.

Example::

    import numpy as np
    from planner.types import Pose2D

    fp = Footprint.from_points([[0.3, 0.15], [-0.3, 0.15], [-0.3, -0.15], [0.3, -0.15]])
    fp.inscribed_radius, round(fp.circumscribed_radius, 4)     # (0.15, 0.3354)
    world = fp.at(Pose2D(1.0, 2.0, np.pi / 2))                  # (4, 2) vertices, m
    points_in_polygon(np.array([[1.0, 2.25], [1.2, 2.0]]), world)  # [True, False]
    Footprint.disc(0.105).circumscribed_radius                  # 0.105
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

import planner.kernels as nb
from planner.config.polygon import (
    check_simple_polygon,
    footprint_points,
    min_max_distances,
    pad_points,
    signed_area,
)
from planner.config.sections import RobotParams
from planner.errors import ParameterError
from planner.types import Pose2D, as_points
from planner.world.geometry import distance_to_cells
from planner.world.grid import GridGeometry

#: Vertices of the outline drawn for a disc footprint.
DISC_OUTLINE_POINTS = 32


@dataclass(frozen=True, eq=False)
class Footprint:
    """The robot's body in its own frame.

    Attributes:
        polygon: (N, 2) float64 vertices, m, counter-clockwise, the unpadded body; (0, 2)
            for a disc.
        radius: the disc's radius, m (0 for a polygon).
        padding: ``footprint_padding``, m (planning only).
    """

    polygon: NDArray[np.float64]
    radius: float = 0.0
    padding: float = 0.0

    # ---------------------------------------------------------------- construction

    @classmethod
    def disc(cls, radius: float, *, padding: float = 0.0) -> Footprint:
        """A circular robot of ``radius`` m."""
        r = float(radius)
        if not (math.isfinite(r) and r > 0.0):
            raise ParameterError(
                f"robot_radius must be a positive number of metres, got {radius!r}"
            )
        return cls(_frozen(np.zeros((0, 2))), r, _check_padding(padding))

    @classmethod
    def from_points(
        cls,
        points: Sequence[Sequence[float]] | ArrayLike,
        *,
        padding: float = 0.0,
        key: str = "footprint",
    ) -> Footprint:
        """A polygon robot; raises :class:`ParameterError` naming ``key`` unless ``points``
        is a simple polygon around the origin (see :mod:`planner.config.polygon`)."""
        arr = np.asarray(points, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ParameterError(f"{key} must be a list of [x, y] points")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{key} has a non-finite coordinate")
        pts = [(float(x), float(y)) for x, y in arr]
        check_simple_polygon(pts, key)
        pad = _check_padding(padding)
        check_simple_polygon(pad_points(pts, pad), f"{key} padded by footprint_padding")
        if signed_area(pts) < 0.0:
            pts.reverse()
        return cls(_frozen(np.array(pts, dtype=np.float64)), 0.0, pad)

    @classmethod
    def from_params(cls, robot: RobotParams) -> Footprint:
        """The footprint of the ``apf_local`` robot parameters: ``footprint`` if not ``[]``,
        else the disc of ``robot_radius``; padded by ``footprint_padding``."""
        pts = footprint_points(robot.footprint)
        if pts:
            return cls.from_points(pts, padding=robot.footprint_padding)
        return cls.disc(robot.robot_radius, padding=robot.footprint_padding)

    # ---------------------------------------------------------------- geometry

    @property
    def is_polygon(self) -> bool:
        return self.polygon.shape[0] > 0

    @cached_property
    def padded_polygon(self) -> NDArray[np.float64]:
        """(N, 2) the padded polygon (costmap_2d ``padFootprint``); (0, 2) for a disc."""
        if not self.is_polygon:
            return self.polygon
        pts = pad_points([(float(x), float(y)) for x, y in self.polygon], self.padding)
        return _frozen(np.array(pts, dtype=np.float64))

    @property
    def inscribed_radius(self) -> float:
        """The padded footprint's inscribed radius, m (costmap_2d's, see the module doc)."""
        return self._radii(padded=True)[0]

    @property
    def circumscribed_radius(self) -> float:
        """The padded footprint's circumscribed radius, m."""
        return self._radii(padded=True)[1]

    @property
    def body_inscribed_radius(self) -> float:
        """The unpadded body's inscribed radius, m."""
        return self._radii(padded=False)[0]

    @property
    def body_circumscribed_radius(self) -> float:
        """The unpadded body's circumscribed radius, m (how far the body reaches)."""
        return self._radii(padded=False)[1]

    def _radii(self, *, padded: bool) -> tuple[float, float]:
        return self._all_radii[1 if padded else 0]

    @cached_property
    def _all_radii(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """((body inscribed, body circumscribed), (padded ...)), computed once."""
        if not self.is_polygon:
            r, p = self.radius, self.radius + self.padding
            return (r, r), (p, p)
        body = min_max_distances([(float(x), float(y)) for x, y in self.polygon])
        pad = min_max_distances([(float(x), float(y)) for x, y in self.padded_polygon])
        return body, pad

    def outline(self, *, padded: bool = False) -> NDArray[np.float64]:
        """(N, 2) outline in the robot frame, m: the polygon, or the disc as a
        :data:`DISC_OUTLINE_POINTS`-gon (for drawing and for ROS footprint messages)."""
        if self.is_polygon:
            return self.padded_polygon if padded else self.polygon
        return self._disc_outlines[1 if padded else 0]

    @cached_property
    def _disc_outlines(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        a = np.linspace(0.0, 2.0 * math.pi, DISC_OUTLINE_POINTS, endpoint=False)
        unit = np.stack([np.cos(a), np.sin(a)], axis=1)
        return _frozen(self.radius * unit), _frozen((self.radius + self.padding) * unit)

    def at(self, pose: Pose2D, *, padded: bool = False) -> NDArray[np.float64]:
        """(N, 2) the polygon placed at ``pose`` in the world (costmap_2d
        ``transformFootprint``); for a disc, its outline polygon."""
        return transform_points(
            self.outline(padded=padded), float(pose.x), float(pose.y), float(pose.theta)
        )

    # ---------------------------------------------------------------- collision queries

    def clearance_to_cells(
        self, occupied: NDArray[np.bool_], geometry: GridGeometry, pose: Pose2D, window: float
    ) -> float:
        """Signed clearance (m) of the unpadded body at ``pose`` to the ``occupied`` cells
        (H, W) of ``geometry``, each a square: exact for cells within ``window`` m of the
        body, ``inf`` when there is none (the caller bounds it from a distance field)."""
        if not self.is_polygon:
            res = geometry.resolution
            fx = (float(pose.x) - geometry.origin_x) / res
            fy = (float(pose.y) - geometry.origin_y) / res
            r_cells = int(math.ceil((self.radius + window) / res)) + 1
            return float(distance_to_cells(occupied, fx, fy, r_cells)) * res - self.radius
        world = self.at(pose)
        return float(
            polygon_cell_clearance(
                occupied,
                geometry.origin_x,
                geometry.origin_y,
                geometry.resolution,
                world,
                float(window),
            )
        )

    def clearance_to_discs(
        self, pose: Pose2D, centres: NDArray[np.float64], radii: NDArray[np.float64]
    ) -> float:
        """Signed clearance (m) of the unpadded body at ``pose`` to discs ``centres`` (K, 2)
        of ``radii`` (K,); ``inf`` for none."""
        c = as_points(centres)
        r = np.ascontiguousarray(radii, dtype=np.float64).reshape(-1)
        if c.shape[0] == 0:
            return math.inf
        if not self.is_polygon:
            d = np.hypot(c[:, 0] - pose.x, c[:, 1] - pose.y) - r - self.radius
            return float(np.min(d))
        return float(polygon_discs_clearance(self.at(pose), c, r))

    def clearance_to_points(self, pose: Pose2D, points: NDArray[np.float64]) -> float:
        """Signed clearance (m) of the unpadded body at ``pose`` to ``points`` (M, 2) (laser
        hits): negative if a point lies inside; ``inf`` for none."""
        p = as_points(points)
        if p.shape[0] == 0:
            return math.inf
        return self.clearance_to_discs(pose, p, np.zeros(p.shape[0]))

    def to_dict(self) -> dict[str, Any]:
        """A plain description (for logs and JSON)."""
        return {
            "kind": "polygon" if self.is_polygon else "disc",
            "polygon": self.polygon.tolist(),
            "radius": self.radius,
            "padding": self.padding,
            "inscribed_radius": self.inscribed_radius,
            "circumscribed_radius": self.circumscribed_radius,
        }


def _frozen(a: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.ascontiguousarray(a, dtype=np.float64)
    out.setflags(write=False)
    return out


def _check_padding(padding: float) -> float:
    p = float(padding)
    if not (math.isfinite(p) and p >= 0.0):
        raise ParameterError(f"footprint_padding must be a finite number >= 0, got {padding!r}")
    return p


@nb.njit(cache=True)
def transform_points(
    local: NDArray[np.float64], x: float, y: float, theta: float
) -> NDArray[np.float64]:
    """(N, 2) robot-frame points placed at pose ``(x, y, theta)`` in the world."""
    c = math.cos(theta)
    s = math.sin(theta)
    out = np.empty((local.shape[0], 2), dtype=np.float64)
    for i in range(local.shape[0]):
        out[i, 0] = x + local[i, 0] * c - local[i, 1] * s
        out[i, 1] = y + local[i, 0] * s + local[i, 1] * c
    return out


# -------------------------------------------------------------------- compiled kernels


@nb.njit(cache=True)
def _inside(px: float, py: float, poly: NDArray[np.float64]) -> bool:
    """Even-odd point-in-polygon (boundary points may go either way)."""
    n = poly.shape[0]
    inside = False
    j = n - 1
    for i in range(n):
        xi, yi = poly[i, 0], poly[i, 1]
        xj, yj = poly[j, 0], poly[j, 1]
        if (yi > py) != (yj > py):
            xc = xi + (py - yi) * (xj - xi) / (yj - yi)
            if px < xc:
                inside = not inside
        j = i
    return inside


@nb.njit(cache=True)
def points_in_polygon(points: NDArray[np.float64], poly: NDArray[np.float64]) -> NDArray[np.bool_]:
    """(M,) bool: which of ``points`` (M, 2) lie inside ``poly`` (N, 2) (even-odd rule)."""
    out = np.zeros(points.shape[0], dtype=np.bool_)
    for k in range(points.shape[0]):
        out[k] = _inside(points[k, 0], points[k, 1], poly)
    return out


@nb.njit(cache=True)
def _seg_dist(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    dx = bx - ax
    dy = by - ay
    l2 = dx * dx + dy * dy
    t = 0.0
    if l2 > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / l2
        t = min(max(t, 0.0), 1.0)
    ex = px - (ax + t * dx)
    ey = py - (ay + t * dy)
    return math.sqrt(ex * ex + ey * ey)


@nb.njit(cache=True)
def _boundary_dist(px: float, py: float, poly: NDArray[np.float64]) -> float:
    n = poly.shape[0]
    best = math.inf
    j = n - 1
    for i in range(n):
        d = _seg_dist(px, py, poly[j, 0], poly[j, 1], poly[i, 0], poly[i, 1])
        if d < best:
            best = d
        j = i
    return best


@nb.njit(cache=True)
def polygon_discs_clearance(
    poly: NDArray[np.float64], centres: NDArray[np.float64], radii: NDArray[np.float64]
) -> float:
    """Signed clearance (m) of the polygon ``poly`` (N, 2) to discs (K, 2) of ``radii``
    (K,): distance from the polygon to the nearest disc surface, negative on overlap."""
    best = math.inf
    for k in range(centres.shape[0]):
        px, py = centres[k, 0], centres[k, 1]
        d = _boundary_dist(px, py, poly)
        if _inside(px, py, poly):
            d = -d
        d -= radii[k]
        if d < best:
            best = d
    return best


@nb.njit(cache=True)
def _seg_hits_box(
    ax: float, ay: float, bx: float, by: float, x0: float, y0: float, x1: float, y1: float
) -> bool:
    """Liang-Barsky: does the segment ab meet the closed box [x0, x1] x [y0, y1]?"""
    t0 = 0.0
    t1 = 1.0
    dx = bx - ax
    dy = by - ay
    for k in range(4):
        if k == 0:
            p, q = -dx, ax - x0
        elif k == 1:
            p, q = dx, x1 - ax
        elif k == 2:
            p, q = -dy, ay - y0
        else:
            p, q = dy, y1 - ay
        if p == 0.0:
            if q < 0.0:
                return False
        else:
            r = q / p
            if p < 0.0:
                if r > t1:
                    return False
                if r > t0:
                    t0 = r
            else:
                if r < t0:
                    return False
                if r < t1:
                    t1 = r
    return True


@nb.njit(cache=True)
def _box_dist(px: float, py: float, x0: float, y0: float, x1: float, y1: float) -> float:
    dx = max(x0 - px, 0.0, px - x1)
    dy = max(y0 - py, 0.0, py - y1)
    return math.sqrt(dx * dx + dy * dy)


@nb.njit(cache=True)
def _box_polygon_clearance(
    poly: NDArray[np.float64], x0: float, y0: float, x1: float, y1: float
) -> float:
    """Signed clearance of the polygon to one box: the exact distance when apart; when they
    overlap, minus the deepest box corner inside the polygon or polygon vertex inside the
    box (at least 1e-9)."""
    n = poly.shape[0]
    overlap = _inside(0.5 * (x0 + x1), 0.5 * (y0 + y1), poly)
    j = n - 1
    for i in range(n):
        if _seg_hits_box(poly[j, 0], poly[j, 1], poly[i, 0], poly[i, 1], x0, y0, x1, y1):
            overlap = True
            break
        j = i
    if overlap:
        depth = 1e-9
        for c in range(4):
            cx = x0 if c % 2 == 0 else x1
            cy = y0 if c < 2 else y1
            if _inside(cx, cy, poly):
                depth = max(depth, _boundary_dist(cx, cy, poly))
        for i in range(n):
            px, py = poly[i, 0], poly[i, 1]
            if x0 <= px <= x1 and y0 <= py <= y1:
                depth = max(depth, min(px - x0, x1 - px, py - y0, y1 - py))
        return -depth
    best = math.inf
    for i in range(n):
        d = _box_dist(poly[i, 0], poly[i, 1], x0, y0, x1, y1)
        if d < best:
            best = d
    for c in range(4):
        cx = x0 if c % 2 == 0 else x1
        cy = y0 if c < 2 else y1
        d = _boundary_dist(cx, cy, poly)
        if d < best:
            best = d
    return best


@nb.njit(cache=True)
def polygon_cell_clearance(
    occupied: NDArray[np.bool_],
    origin_x: float,
    origin_y: float,
    res: float,
    poly: NDArray[np.float64],
    window: float,
) -> float:
    """Signed clearance (m) of the world polygon ``poly`` (N, 2) to the ``occupied`` cells
    (H, W; cell ``[iy, ix]`` is the square from ``origin + (ix, iy) * res``) within
    ``window`` m of the polygon's bounding box; ``inf`` when there is none (cells outside
    the grid are not obstacles: the caller decides what leaving the map means)."""
    h, w = occupied.shape
    bx0 = poly[0, 0]
    bx1 = bx0
    by0 = poly[0, 1]
    by1 = by0
    for i in range(1, poly.shape[0]):
        bx0 = min(bx0, poly[i, 0])
        bx1 = max(bx1, poly[i, 0])
        by0 = min(by0, poly[i, 1])
        by1 = max(by1, poly[i, 1])
    ix0 = int(math.floor((bx0 - window - origin_x) / res))
    ix1 = int(math.floor((bx1 + window - origin_x) / res))
    iy0 = int(math.floor((by0 - window - origin_y) / res))
    iy1 = int(math.floor((by1 + window - origin_y) / res))
    best = math.inf
    for iy in range(max(iy0, 0), min(iy1 + 1, h)):
        for ix in range(max(ix0, 0), min(ix1 + 1, w)):
            if not occupied[iy, ix]:
                continue
            x0 = origin_x + ix * res
            y0 = origin_y + iy * res
            d = _box_polygon_clearance(poly, x0, y0, x0 + res, y0 + res)
            if d < best:
                best = d
    return best


@nb.njit(cache=True)
def polygon_pose_clearance(
    occupied: NDArray[np.bool_],
    distance: NDArray[np.float64],
    origin_x: float,
    origin_y: float,
    res: float,
    local: NDArray[np.float64],
    x: float,
    y: float,
    theta: float,
    window: float,
    reach: float,
) -> float:
    """The robot-frame polygon ``local`` (N, 2) placed at pose ``(x, y, theta)``: its signed
    clearance (m) to the ``occupied`` cells, exact within ``window`` m, else the lower bound
    ``max(window, distance[centre] - res - reach)`` from the cell-centre distance field
    ``distance`` (H, W) and the polygon's ``reach`` (circumscribed radius); ``-reach`` when
    the pose is off the grid (one compiled call: the simulator's collision check)."""
    h, w = occupied.shape
    cx = int(math.floor((x - origin_x) / res))
    cy = int(math.floor((y - origin_y) / res))
    if not (0 <= cx < w and 0 <= cy < h):
        return -reach
    world = transform_points(local, x, y, theta)
    c = polygon_cell_clearance(occupied, origin_x, origin_y, res, world, window)
    if c < math.inf:
        return c
    return max(window, distance[cy, cx] - res - reach)

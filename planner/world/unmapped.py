"""The world the robot drives in versus the map it knows: unmapped static obstacles and the
mapless map.

An :class:`UnmappedObstacle` is a static shape in metres (a disc, a box with a yaw, or a
simple polygon) that exists in the world but not on the robot's map: only the laser sees it.
:func:`rasterise_world` burns the shapes into a copy of the world grid (occupancy 100 on the
cells whose centres lie inside a shape, and always the cell under a disc's centre or a
polygon's vertices, so a shape thinner than a cell still blocks), which is what the
simulator's laser casts on and what its collision check uses.

:func:`mapless_grid` is the map of a robot with no prior map (scenario ``map: none``): a grid
with the world's placement, all free (``simulation.mapless_fill: free``) or all unknown
(``unknown``, -1, what costmap_2d's ``track_unknown_space`` keeps as NO_INFORMATION).

Example::

    box = UnmappedObstacle.box((1.0, 2.0), (0.4, 0.6), yaw=0.3)
    disc = UnmappedObstacle.disc((2.0, 0.5), 0.25)
    grid = OccupancyGrid(np.zeros((80, 100), np.int8), resolution=0.05)
    world = rasterise_world(grid, [box, disc])
    int(world.data[40, 20])          # 100: the box covers (1.0, 2.0)
    known = mapless_grid(grid, fill="unknown")
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.world.grid import OCC_FREE, OCC_OCCUPIED, OCC_UNKNOWN, GridGeometry, OccupancyGrid

SHAPES = ("disc", "box", "polygon")
MAPLESS_FILLS = ("free", "unknown")


@dataclass(frozen=True, eq=False)
class UnmappedObstacle:
    """One static obstacle missing from the map.

    Attributes:
        shape: ``"disc"``, ``"box"`` or ``"polygon"``.
        center: (x, y) m of a disc or box (a polygon's vertex mean).
        radius: a disc's radius, m (0 for the others).
        size: a box's (length along yaw, width), m.
        yaw: a box's rotation, rad.
        vertices: (N, 2) m, the outline (a box's 4 corners, counter-clockwise; empty for a
            disc).
    """

    shape: str
    center: tuple[float, float]
    radius: float = 0.0
    size: tuple[float, float] = (0.0, 0.0)
    yaw: float = 0.0
    vertices: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))

    @staticmethod
    def disc(center: Sequence[float], radius: float) -> UnmappedObstacle:
        if not (math.isfinite(radius) and radius > 0.0):
            raise ValueError(f"a disc's radius must be a finite number > 0, got {radius!r}")
        return UnmappedObstacle("disc", (float(center[0]), float(center[1])), radius=radius)

    @staticmethod
    def box(
        center: Sequence[float], size: Sequence[float], *, yaw: float = 0.0
    ) -> UnmappedObstacle:
        sx, sy = float(size[0]), float(size[1])
        if not (sx > 0.0 and sy > 0.0 and math.isfinite(sx) and math.isfinite(sy)):
            raise ValueError(f"a box's size must be two finite numbers > 0, got {list(size)!r}")
        cx, cy = float(center[0]), float(center[1])
        c, s = math.cos(yaw), math.sin(yaw)
        local = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy]]) * 0.5
        verts = np.stack(
            [cx + c * local[:, 0] - s * local[:, 1], cy + s * local[:, 0] + c * local[:, 1]],
            axis=1,
        )
        verts.setflags(write=False)
        return UnmappedObstacle("box", (cx, cy), size=(sx, sy), yaw=float(yaw), vertices=verts)

    @staticmethod
    def polygon(points: Sequence[Sequence[float]]) -> UnmappedObstacle:
        verts = np.array(points, dtype=np.float64).reshape(-1, 2)
        if verts.shape[0] < 3:
            raise ValueError(f"a polygon needs at least 3 points, got {verts.shape[0]}")
        if not np.all(np.isfinite(verts)):
            raise ValueError("a polygon's points must be finite")
        if not _is_simple(verts):
            raise ValueError("the polygon's edges cross (not a simple polygon)")
        if abs(_area(verts)) <= 1e-12:
            raise ValueError("the polygon has no area")
        verts.setflags(write=False)
        m = verts.mean(axis=0)
        return UnmappedObstacle("polygon", (float(m[0]), float(m[1])), vertices=verts)

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) m."""
        if self.shape == "disc":
            x, y = self.center
            return x - self.radius, y - self.radius, x + self.radius, y + self.radius
        lo = self.vertices.min(axis=0)
        hi = self.vertices.max(axis=0)
        return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])

    def contains(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        """True for the points (..., 2) inside the shape (boundary included for discs)."""
        p = np.asarray(xy, dtype=np.float64)
        if self.shape == "disc":
            d2 = (p[..., 0] - self.center[0]) ** 2 + (p[..., 1] - self.center[1]) ** 2
            out: NDArray[np.bool_] = d2 <= self.radius**2
            return out
        return _inside_polygon(p, self.vertices)

    def to_dict(self) -> dict[str, Any]:
        """The YAML form (see :mod:`planner.sim.scenario`)."""
        if self.shape == "disc":
            return {"shape": "disc", "center": list(self.center), "radius": self.radius}
        if self.shape == "box":
            out: dict[str, Any] = {"shape": "box", "center": list(self.center)}
            out["size"] = list(self.size)
            if self.yaw:
                out["yaw"] = self.yaw
            return out
        return {"shape": "polygon", "points": [[float(x), float(y)] for x, y in self.vertices]}


def _area(v: NDArray[np.float64]) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _is_simple(v: NDArray[np.float64]) -> bool:
    """No two non-adjacent edges intersect (O(N^2); polygons here have few vertices)."""
    n = v.shape[0]
    if n > 1000:
        return False

    def orient(a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64]) -> float:
        return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    for i in range(n):
        a, b = v[i], v[(i + 1) % n]
        for j in range(i + 1, n):
            if j == i or (j + 1) % n == i or j == (i + 1) % n:
                continue
            c, d = v[j], v[(j + 1) % n]
            o1, o2 = orient(a, b, c), orient(a, b, d)
            o3, o4 = orient(c, d, a), orient(c, d, b)
            if o1 * o2 < 0 and o3 * o4 < 0:
                return False
            if o1 == 0 and o2 == 0 and o3 == 0 and o4 == 0:  # collinear overlap
                if max(min(a[0], b[0]), min(c[0], d[0])) <= min(max(a[0], b[0]), max(c[0], d[0])):
                    if max(min(a[1], b[1]), min(c[1], d[1])) <= min(
                        max(a[1], b[1]), max(c[1], d[1])
                    ):
                        return False
    return True


def _inside_polygon(p: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Even-odd rule for points (..., 2) against the polygon (N, 2)."""
    x, y = p[..., 0], p[..., 1]
    inside = np.zeros(np.shape(x), dtype=bool)
    n = v.shape[0]
    for i in range(n):
        x1, y1 = v[i]
        x2, y2 = v[(i + 1) % n]
        if y1 == y2:
            continue
        crosses = (y1 > y) != (y2 > y)
        xint = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (x < xint)
    return inside


def obstacle_mask(
    geometry: GridGeometry, obstacles: Sequence[UnmappedObstacle]
) -> NDArray[np.bool_]:
    """(H, W) bool, the cells the obstacles cover (centre inside, or under a disc's centre /
    a polygon's vertex)."""
    g = geometry
    mask = np.zeros((g.height, g.width), dtype=bool)
    res = g.resolution
    for ob in obstacles:
        x0, y0, x1, y1 = ob.bounds()
        ix0 = max(0, int(math.floor((x0 - g.origin_x) / res)))
        iy0 = max(0, int(math.floor((y0 - g.origin_y) / res)))
        ix1 = min(g.width - 1, int(math.floor((x1 - g.origin_x) / res)))
        iy1 = min(g.height - 1, int(math.floor((y1 - g.origin_y) / res)))
        if ix1 < ix0 or iy1 < iy0:
            continue
        ys, xs = np.mgrid[iy0 : iy1 + 1, ix0 : ix1 + 1]
        centres = g.grid_to_world(xs, ys)
        mask[iy0 : iy1 + 1, ix0 : ix1 + 1] |= ob.contains(centres)
        anchors = np.array([ob.center]) if ob.shape == "disc" else ob.vertices
        ax, ay = g.world_to_grid(np.minimum(anchors, np.array([x1, y1]) - 1e-9))
        ok = g.in_bounds(ax, ay)
        mask[ay[ok], ax[ok]] = True
    return mask


def rasterise_world(grid: OccupancyGrid, obstacles: Sequence[UnmappedObstacle]) -> OccupancyGrid:
    """``grid`` with the obstacles burnt in (occupancy 100); ``grid`` itself if there are
    none."""
    if not obstacles:
        return grid
    data = grid.data.copy()
    data[obstacle_mask(grid.geometry, obstacles)] = OCC_OCCUPIED
    return OccupancyGrid(data, resolution=grid.resolution, origin=grid.origin, source=grid.source)


def mapless_grid(world: OccupancyGrid, *, fill: str = "free") -> OccupancyGrid:
    """The map of a robot with no prior map: the world's placement, every cell free (0) or
    unknown (-1)."""
    if fill not in MAPLESS_FILLS:
        raise ValueError(f"fill must be one of {', '.join(MAPLESS_FILLS)}, got {fill!r}")
    value = OCC_FREE if fill == "free" else OCC_UNKNOWN
    data = np.full(world.data.shape, value, dtype=world.data.dtype)
    return OccupancyGrid(data, resolution=world.resolution, origin=world.origin, source="mapless")


def unmapped_cells(
    known: OccupancyGrid, world: OccupancyGrid, *, threshold: int
) -> NDArray[np.bool_]:
    """(H, W) bool on the world's cells: occupied in the world (>= ``threshold``) but not
    on the known map (free, unknown, or outside it): what only the laser can tell."""
    occ = world.data >= threshold
    gw, gk = world.geometry, known.geometry
    centres = gw.grid_to_world(*np.meshgrid(np.arange(gw.width), np.arange(gw.height)))
    kx, ky = gk.world_to_grid(centres)
    inside = gk.in_bounds(kx, ky)
    known_occ = np.zeros_like(occ)
    known_occ[inside] = known.data[ky[inside], kx[inside]] >= threshold
    out: NDArray[np.bool_] = occ & ~known_occ
    return out

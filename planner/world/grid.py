"""The occupancy grid and the one world <-> grid conversion helper.

Conventions (used everywhere in the project):

* ``data[iy, ix]``; row 0 is at the map origin (the bottom of the map image), ``ix`` grows
  with +x and ``iy`` with +y.
* Cell ``(ix, iy)`` covers ``[origin_x + ix*res, origin_x + (ix+1)*res)``; its centre is at
  ``origin + (i + 0.5) * res``.
* Occupancy values follow nav_msgs/OccupancyGrid: 0 free, 100 occupied, -1 unknown
  (values in between come from ``mode: scale``).

Example::

    grid = OccupancyGrid(np.zeros((80, 100), np.int8), resolution=0.05)
    ix, iy = grid.world_to_grid(np.array([1.0, 2.0]))
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

OCC_FREE = 0
OCC_OCCUPIED = 100
OCC_UNKNOWN = -1


@dataclass(frozen=True, eq=False)
class GridGeometry:
    """Placement of a grid in the world: size in cells, metres per cell, origin (x, y) in m."""

    width: int
    height: int
    resolution: float
    origin_x: float = 0.0
    origin_y: float = 0.0

    @property
    def size_m(self) -> tuple[float, float]:
        """Map extent (width, height) in metres."""
        return self.width * self.resolution, self.height * self.resolution

    def world_to_grid(self, xy: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """World metres (..., 2) -> integer cells ``(ix, iy)`` (floor; may be out of bounds)."""
        p = np.asarray(xy, dtype=np.float64)
        ix = np.floor((p[..., 0] - self.origin_x) / self.resolution).astype(np.int64)
        iy = np.floor((p[..., 1] - self.origin_y) / self.resolution).astype(np.int64)
        return ix, iy

    def world_to_grid_float(self, xy: ArrayLike) -> NDArray[np.float64]:
        """World metres (..., 2) -> continuous cell coordinates (..., 2); centres at i + 0.5."""
        p = np.asarray(xy, dtype=np.float64)
        out = np.empty(p.shape, dtype=np.float64)
        out[..., 0] = (p[..., 0] - self.origin_x) / self.resolution
        out[..., 1] = (p[..., 1] - self.origin_y) / self.resolution
        return out

    def grid_to_world(self, ix: ArrayLike, iy: ArrayLike) -> NDArray[np.float64]:
        """Cell indices -> world metres (..., 2) of the cell centres."""
        gx = np.asarray(ix, dtype=np.float64)
        gy = np.asarray(iy, dtype=np.float64)
        return np.stack(
            [
                self.origin_x + (gx + 0.5) * self.resolution,
                self.origin_y + (gy + 0.5) * self.resolution,
            ],
            axis=-1,
        )

    def in_bounds(self, ix: ArrayLike, iy: ArrayLike) -> NDArray[np.bool_]:
        """True where ``(ix, iy)`` is a cell of the grid."""
        gx = np.asarray(ix)
        gy = np.asarray(iy)
        return (gx >= 0) & (gx < self.width) & (gy >= 0) & (gy < self.height)

    def contains_world(self, xy: ArrayLike) -> NDArray[np.bool_]:
        """True where world points (..., 2) fall inside the map."""
        ix, iy = self.world_to_grid(xy)
        return self.in_bounds(ix, iy)


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A 2-D occupancy grid (nav_msgs/OccupancyGrid semantics).

    Args:
        data: (H, W) int8, 0 free .. 100 occupied, -1 unknown; ``data[iy, ix]``, row 0 at origin.
        resolution: metres per cell.
        origin: (x, y, yaw) of the lower-left corner of cell (0, 0), metres and radians.
        source: where the grid came from (a path or a description), for messages.
    """

    data: NDArray[np.int8]
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    source: str = "<memory>"
    geometry: GridGeometry = field(init=False, repr=False)

    def __post_init__(self) -> None:
        arr = np.ascontiguousarray(self.data, dtype=np.int8)
        if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] == 0:
            raise ValueError(f"occupancy data must be a non-empty 2-D array, got {arr.shape}")
        res = float(self.resolution)
        if not np.isfinite(res) or res <= 0:
            raise ValueError(f"resolution must be a positive number, got {self.resolution!r}")
        arr.setflags(write=False)
        object.__setattr__(self, "data", arr)
        object.__setattr__(self, "resolution", res)
        ox, oy, oyaw = (float(v) for v in self.origin)
        object.__setattr__(self, "origin", (ox, oy, oyaw))
        object.__setattr__(self, "geometry", GridGeometry(arr.shape[1], arr.shape[0], res, ox, oy))

    @property
    def width(self) -> int:
        return self.geometry.width

    @property
    def height(self) -> int:
        return self.geometry.height

    def world_to_grid(self, xy: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """See :meth:`GridGeometry.world_to_grid`."""
        return self.geometry.world_to_grid(xy)

    def grid_to_world(self, ix: ArrayLike, iy: ArrayLike) -> NDArray[np.float64]:
        """See :meth:`GridGeometry.grid_to_world`."""
        return self.geometry.grid_to_world(ix, iy)

    def occupied_mask(self, threshold: int = 65) -> NDArray[np.bool_]:
        """(H, W) bool: cells whose occupancy is >= ``threshold`` (unknown excluded)."""
        return self.data >= threshold

    def unknown_mask(self) -> NDArray[np.bool_]:
        """(H, W) bool: cells with unknown occupancy (-1)."""
        return self.data < 0

    @classmethod
    def from_bool(
        cls,
        occupied: ArrayLike,
        *,
        resolution: float,
        origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
        source: str = "<memory>",
    ) -> OccupancyGrid:
        """Build a grid from a (H, W) bool array (True = occupied), row 0 at the origin."""
        occ = np.asarray(occupied, dtype=bool)
        data = np.where(occ, OCC_OCCUPIED, OCC_FREE).astype(np.int8)
        return cls(data, resolution=resolution, origin=origin, source=source)

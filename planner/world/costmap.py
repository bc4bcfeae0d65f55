"""The inflated costmap: costmap_2d / Nav2 cost values and the InflationLayer curve.

Values (``costmap_2d/cost_values.h``)::

    NO_INFORMATION 255, LETHAL_OBSTACLE 254, INSCRIBED_INFLATED_OBSTACLE 253, FREE_SPACE 0

Inflation (``InflationLayer::computeCost``), with ``d`` the Euclidean distance in metres from
a cell centre to the nearest lethal cell centre::

    d == 0                    -> 254
    d <= inscribed_radius     -> 253
    d <= inflation_radius     -> int(252 * exp(-cost_scaling_factor * (d - inscribed_radius)))
    otherwise                 -> 0

Unknown cells keep 255 unless the inflated cost is inscribed or lethal (``inflate_unknown``
false, the costmap_2d default), or are mapped to lethal / free with ``unknown_mode``.

Example::

    costmap = inflate(grid, inscribed_radius=0.105, inflation_radius=0.55,
                      cost_scaling_factor=10.0)
    ix, iy = grid.world_to_grid(np.array([1.0, 2.0]))
    costmap.cost[iy, ix]   # uint8
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

import planner.kernels as nb
from planner.world.edt import distance_to_features
from planner.world.grid import GridGeometry, OccupancyGrid

FREE_SPACE = 0
INSCRIBED_INFLATED_OBSTACLE = 253
LETHAL_OBSTACLE = 254
NO_INFORMATION = 255
MAX_NON_OBSTACLE = 252

UnknownMode = Literal["unknown", "lethal", "free"]


@dataclass(frozen=True, eq=False)
class Costmap:
    """An inflated 2-D costmap.

    Attributes:
        cost: (H, W) uint8 cost values, ``cost[iy, ix]``, row 0 at the map origin.
        distance: (H, W) float64 metres from each cell centre to the nearest lethal cell
            (``inf`` when the map has none).
        geometry: the grid placement shared with the source occupancy grid.
        inscribed_radius, inflation_radius, cost_scaling_factor: the inflation parameters.
        circumscribed_radius: the robot's circumscribed radius, m (costmap_2d's
            ``getCircumscribedRadius``): farther than it from every lethal cell, the robot is
            free whatever its heading; nearer, only a footprint check tells (0: unknown).
    """

    cost: NDArray[np.uint8]
    distance: NDArray[np.float64]
    geometry: GridGeometry
    inscribed_radius: float
    inflation_radius: float
    cost_scaling_factor: float
    circumscribed_radius: float = 0.0

    @property
    def circumscribed_cost(self) -> int:
        """The cost at the circumscribed radius (costmap_2d's ``circumscribed_cost``): cells
        costing at least this may put the footprint on an obstacle at some headings."""
        r = max(self.circumscribed_radius, self.inscribed_radius)
        return int(
            cost_from_distance(
                max(r, 1e-12),
                inscribed_radius=self.inscribed_radius,
                inflation_radius=self.inflation_radius,
                cost_scaling_factor=self.cost_scaling_factor,
            )
        )

    @property
    def resolution(self) -> float:
        return self.geometry.resolution

    @property
    def shape(self) -> tuple[int, int]:
        return (self.geometry.height, self.geometry.width)

    def cost_at(self, xy: NDArray[np.float64]) -> NDArray[np.int64]:
        """Cost at world points (..., 2); points outside the map read as lethal (254)."""
        ix, iy = self.geometry.world_to_grid(xy)
        inside = self.geometry.in_bounds(ix, iy)
        out = np.full(np.shape(ix), LETHAL_OBSTACLE, dtype=np.int64)
        out[inside] = self.cost[iy[inside], ix[inside]]
        return out


def cost_from_distance(
    d: NDArray[np.float64] | float,
    *,
    inscribed_radius: float,
    inflation_radius: float,
    cost_scaling_factor: float,
) -> NDArray[np.uint8]:
    """The costmap_2d inflation curve, vectorised: distance in metres -> cost (uint8)."""
    dist = np.asarray(d, dtype=np.float64)
    factor = np.exp(-cost_scaling_factor * (dist - inscribed_radius))
    decay = np.floor(MAX_NON_OBSTACLE * factor)
    out = np.where(dist <= inflation_radius, decay, 0.0)
    out = np.where(dist <= inscribed_radius, INSCRIBED_INFLATED_OBSTACLE, out)
    out = np.where(dist == 0.0, LETHAL_OBSTACLE, out)
    return np.asarray(out, dtype=np.uint8)


def _inflate_kernel_py(
    dist: NDArray[np.float64],
    unknown: NDArray[np.bool_],
    keep_unknown: bool,
    inscribed: float,
    inflation: float,
    k: float,
) -> NDArray[np.uint8]:
    h, w = dist.shape
    out = np.empty((h, w), dtype=np.uint8)
    for y in nb.prange(h):
        for x in range(w):
            d = dist[y, x]
            if d == 0.0:
                c = LETHAL_OBSTACLE
            elif d <= inscribed:
                c = INSCRIBED_INFLATED_OBSTACLE
            elif d <= inflation:
                c = int(MAX_NON_OBSTACLE * np.exp(-k * (d - inscribed)))
            else:
                c = FREE_SPACE
            if keep_unknown and unknown[y, x] and c < INSCRIBED_INFLATED_OBSTACLE:
                c = NO_INFORMATION
            out[y, x] = c
    return out


_inflate_serial = nb.njit(cache=True)(_inflate_kernel_py)
_inflate_parallel = nb.njit(cache=True, parallel=True)(_inflate_kernel_py)


def _inflate_kernel(
    dist: NDArray[np.float64],
    unknown: NDArray[np.bool_],
    keep_unknown: bool,
    inscribed: float,
    inflation: float,
    k: float,
) -> NDArray[np.uint8]:
    from planner.world.edt import PARALLEL_MIN_CELLS

    kernel = _inflate_parallel if dist.size >= PARALLEL_MIN_CELLS else _inflate_serial
    out: NDArray[np.uint8] = kernel(dist, unknown, keep_unknown, inscribed, inflation, k)
    return out


def inflate(
    grid: OccupancyGrid,
    *,
    inscribed_radius: float,
    inflation_radius: float,
    cost_scaling_factor: float,
    lethal_threshold: int = 100,
    unknown_mode: UnknownMode = "unknown",
    circumscribed_radius: float = 0.0,
) -> Costmap:
    """Build the inflated costmap of an occupancy grid.

    Args:
        grid: the static map (occupancy 0..100, -1 unknown).
        inscribed_radius: robot's inscribed radius in metres (cells within it cost 253).
        inflation_radius: metres beyond which cost drops to 0.
        cost_scaling_factor: exponential decay rate of the cost, 1/m.
        lethal_threshold: occupancy at or above which a cell is lethal (costmap_2d's
            ``lethal_cost_threshold``, 100 by default).
        unknown_mode: ``"unknown"`` keeps 255 (NO_INFORMATION), ``"lethal"`` treats unknown
            cells as obstacles (and inflates around them), ``"free"`` as free space.
        circumscribed_radius: the robot's circumscribed radius, m (kept on the costmap for
            footprint checks; it does not change the costs).

    Returns:
        The :class:`Costmap`.
    """
    for name, value in (
        ("inscribed_radius", inscribed_radius),
        ("inflation_radius", inflation_radius),
        ("cost_scaling_factor", cost_scaling_factor),
        ("circumscribed_radius", circumscribed_radius),
    ):
        if not np.isfinite(value) or value < 0:
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    if unknown_mode not in ("unknown", "lethal", "free"):
        raise ValueError(
            f"unknown_mode must be 'unknown', 'lethal' or 'free', got {unknown_mode!r}"
        )
    data = grid.data
    unknown = data < 0
    lethal = data >= lethal_threshold
    if unknown_mode == "lethal":
        lethal = lethal | unknown
    dist = distance_to_features(lethal, resolution=grid.resolution)
    cost = _inflate_kernel(
        dist,
        unknown,
        unknown_mode == "unknown",
        float(inscribed_radius),
        float(inflation_radius),
        float(cost_scaling_factor),
    )
    cost.setflags(write=False)
    dist.setflags(write=False)
    return Costmap(
        cost=cost,
        distance=dist,
        geometry=grid.geometry,
        inscribed_radius=float(inscribed_radius),
        inflation_radius=float(inflation_radius),
        cost_scaling_factor=float(cost_scaling_factor),
        circumscribed_radius=float(circumscribed_radius),
    )

"""The layered costmap: static layer + laser obstacle layer, inflated together, updated locally.

costmap_2d's ``LayeredCostmap`` in the order Nav2 configures it (static_layer,
obstacle_layer, inflation_layer):

* the *static layer* turns the map into costs once: occupancy >= ``lethal_threshold`` ->
  LETHAL_OBSTACLE (254), unknown (-1) -> NO_INFORMATION (255) or lethal / free per
  ``unknown_mode``, the rest FREE_SPACE;
* the *obstacle layer* (:mod:`planner.world.obstacle_layer`) writes each scan's changes into
  the master grid with its ``combination_method``;
* the *inflation layer* inflates the master's lethal cells with the costmap_2d curve of
  :mod:`planner.world.costmap` (unknown cells keep 255 unless inscribed or lethal).

The inflation is incremental, so a scan costs time in proportion to what it changed, not to
the map: the layered costmap keeps each cell's squared distance in cells to its nearest
lethal cell (exact up to the inflation radius, "far" beyond it). A cell that became lethal
lowers the distances of the cells within the inflation radius around it (a stamp of
precomputed offsets); a lethal cell that went away makes the cells whose nearest lethal cell
it was search again outwards, offsets in order of distance, for the nearest one left. The
result equals a full inflation of the master grid (a test checks it on random scans).

Example::

    grid = OccupancyGrid(np.zeros((80, 100), np.int8), resolution=0.05)
    lc = LayeredCostmap(grid, inscribed_radius=0.15, inflation_radius=0.5,
                        cost_scaling_factor=10.0, layer=ObstacleLayerOptions())
    ranges = np.full(360, np.inf)
    ranges[0] = 1.0
    lc.update_scan(ranges, angle_min=0.0, angle_increment=np.pi / 180, range_min=0.12,
                   range_max=3.5, sensor=(1.0, 2.0, 0.0), robot=(1.0, 2.0))
    costmap = lc.costmap()            # a Costmap to plan on (read-only copy)
    int(costmap.cost[40, 40])         # 254: the hit at (2.0, 2.0)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

import planner.kernels as nb
from planner.world.costmap import (
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    MAX_NON_OBSTACLE,
    NO_INFORMATION,
    Costmap,
    UnknownMode,
)
from planner.world.edt import distance_to_features
from planner.world.grid import OccupancyGrid
from planner.world.obstacle_layer import FREE_SPACE, ObstacleLayer, ObstacleLayerOptions

#: Squared distance (cells^2) standing for "farther than the inflation radius".
FAR = 2**30


def static_costs(
    grid: OccupancyGrid, *, lethal_threshold: int, unknown_mode: str
) -> NDArray[np.uint8]:
    """The static layer: (H, W) uint8 of 0 / 254 / 255 from the occupancy grid."""
    data = grid.data
    out = np.full(data.shape, FREE_SPACE, dtype=np.uint8)
    unknown = data < 0
    out[(data >= lethal_threshold) & ~unknown] = LETHAL_OBSTACLE
    if unknown_mode == "unknown":
        out[unknown] = NO_INFORMATION
    elif unknown_mode == "lethal":
        out[unknown] = LETHAL_OBSTACLE
    elif unknown_mode != "free":
        raise ValueError(
            f"unknown_mode must be 'unknown', 'lethal' or 'free', got {unknown_mode!r}"
        )
    return out


def _offsets(radius_cells: float) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int32]]:
    """Offsets (dx, dy) with dx^2 + dy^2 <= radius^2, sorted by that squared distance."""
    k = int(math.floor(radius_cells))
    dy, dx = np.mgrid[-k : k + 1, -k : k + 1]
    d2 = dx * dx + dy * dy
    keep = d2 <= radius_cells * radius_cells
    dx, dy, d2 = dx[keep], dy[keep], d2[keep]
    order = np.argsort(d2, kind="stable")
    return (
        np.ascontiguousarray(dx[order], dtype=np.int64),
        np.ascontiguousarray(dy[order], dtype=np.int64),
        np.ascontiguousarray(d2[order], dtype=np.int32),
    )


def _row_spans(ox: NDArray[np.int64], oy: NDArray[np.int64]) -> NDArray[np.int64]:
    """The offset disc row by row: (2r + 1,) ``span`` with the row ``dy`` (in [-r, r]) holding
    ``dx`` in [-span[dy + r], span[dy + r]] (the disc is convex in every row)."""
    r = int(np.abs(oy).max())
    span = np.zeros(2 * r + 1, dtype=np.int64)
    np.maximum.at(span, oy + r, np.abs(ox))
    return span


def cost_table(
    max_d2: int, *, resolution: float, inscribed: float, inflation: float, k: float
) -> NDArray[np.uint8]:
    """Cost by squared cell distance 0..max_d2 (the InflationLayer curve of
    :func:`planner.world.costmap.cost_from_distance`)."""
    d = np.sqrt(np.arange(max_d2 + 1, dtype=np.float64)) * resolution
    out = np.zeros(max_d2 + 1, dtype=np.uint8)
    for i, di in enumerate(d):
        if di == 0.0:
            c = LETHAL_OBSTACLE
        elif di <= inscribed:
            c = INSCRIBED_INFLATED_OBSTACLE
        elif di <= inflation:
            c = int(MAX_NON_OBSTACLE * math.exp(-k * (di - inscribed)))
        else:
            c = 0
        out[i] = c
    return out


@nb.njit(cache=True, inline="always")
def _cell_cost(d2: int, m: int, table: NDArray[np.uint8]) -> int:
    c = int(table[d2]) if d2 < table.shape[0] else 0
    if m == NO_INFORMATION and c < INSCRIBED_INFLATED_OBSTACLE:
        return NO_INFORMATION
    return c


@nb.njit(cache=True)
def _full_costs(
    master: NDArray[np.uint8],
    dist2: NDArray[np.int32],
    table: NDArray[np.uint8],
    cost: NDArray[np.uint8],
) -> None:
    h, w = master.shape
    for y in range(h):
        for x in range(w):
            cost[y, x] = _cell_cost(dist2[y, x], master[y, x], table)


@nb.njit(cache=True)
def _incremental(
    master: NDArray[np.uint8],
    dist2: NDArray[np.int32],
    cost: NDArray[np.uint8],
    distance: NDArray[np.float64],
    flag: NDArray[np.bool_],
    idx: NDArray[np.int64],
    old: NDArray[np.int64],
    ox: NDArray[np.int64],
    oy: NDArray[np.int64],
    od2: NDArray[np.int32],
    first: NDArray[np.int64],
    span: NDArray[np.int64],
    table: NDArray[np.uint8],
    res: float,
    far_m: float,
) -> int:
    """Apply the master changes ``idx``/``old`` to the distances and costs; returns the
    number of cells whose cost was recomputed.

    The disc of offsets (``ox``, ``oy``, ``od2``: every cell within the reach, sorted by
    squared distance; ``span``: the same disc row by row, :func:`_row_spans`) is walked row by
    row as spans of ``x`` for stamping and for finding the
    cells a removed lethal cell was nearest to (contiguous, no per-offset bounds checks:
    1.6x faster than walking the sorted offsets, and the same result, since each cell keeps
    the minimum whatever the order); the re-search of those cells walks the sorted offsets
    outwards from their old distance to the first lethal cell."""
    h, w = master.shape
    n = idx.shape[0]
    m_off = ox.shape[0]
    touched = 0
    r = (span.shape[0] - 1) // 2
    # additions: stamp the distances around each new lethal cell
    for k in range(n):
        y = idx[k] // w
        x = idx[k] - y * w
        if master[y, x] == LETHAL_OBSTACLE and old[k] != LETHAL_OBSTACLE:
            for dy in range(-r, r + 1):
                qy = y + dy
                if qy < 0 or qy >= h:
                    continue
                s = span[dy + r]
                x0 = max(0, x - s)
                x1 = min(w - 1, x + s)
                dy2 = dy * dy
                for qx in range(x0, x1 + 1):
                    d2 = (qx - x) * (qx - x) + dy2
                    if d2 < dist2[qy, qx]:
                        dist2[qy, qx] = d2
                        distance[qy, qx] = math.sqrt(d2) * res
                        cost[qy, qx] = _cell_cost(d2, master[qy, qx], table)
                        touched += 1
    # removals: the cells whose nearest lethal cell went away search again
    cap = 0
    for k in range(n):
        y = idx[k] // w
        x = idx[k] - y * w
        if old[k] == LETHAL_OBSTACLE and master[y, x] != LETHAL_OBSTACLE:
            cap += m_off
    if cap > 0:
        todo = np.empty(min(cap, h * w), dtype=np.int64)
        nt = 0
        for k in range(n):
            y = idx[k] // w
            x = idx[k] - y * w
            if not (old[k] == LETHAL_OBSTACLE and master[y, x] != LETHAL_OBSTACLE):
                continue
            for dy in range(-r, r + 1):
                qy = y + dy
                if qy < 0 or qy >= h:
                    continue
                s = span[dy + r]
                x0 = max(0, x - s)
                x1 = min(w - 1, x + s)
                dy2 = dy * dy
                for qx in range(x0, x1 + 1):
                    if dist2[qy, qx] == (qx - x) * (qx - x) + dy2 and not flag[qy, qx]:
                        flag[qy, qx] = True
                        todo[nt] = qy * w + qx
                        nt += 1
        for t in range(nt):
            qy = todo[t] // w
            qx = todo[t] - qy * w
            flag[qy, qx] = False
            best = FAR
            # nothing lethal is nearer than the distance the cell had (it was the minimum)
            d_old = dist2[qy, qx]
            j0 = first[d_old] if d_old < first.shape[0] else m_off
            for j in range(j0, m_off):
                sx = qx + ox[j]
                sy = qy + oy[j]
                if sx < 0 or sy < 0 or sx >= w or sy >= h:
                    continue
                if master[sy, sx] == LETHAL_OBSTACLE:
                    best = od2[j]
                    break
            dist2[qy, qx] = best
            if best < FAR:
                distance[qy, qx] = math.sqrt(best) * res
            elif distance[qy, qx] < far_m:
                distance[qy, qx] = far_m
            cost[qy, qx] = _cell_cost(best, master[qy, qx], table)
            touched += 1
    # the changed cells themselves (unknown <-> free changes the cost too)
    for k in range(n):
        y = idx[k] // w
        x = idx[k] - y * w
        cost[y, x] = _cell_cost(dist2[y, x], master[y, x], table)
    return touched


@nb.njit(cache=True)
def _lethal_near_polyline(
    master: NDArray[np.uint8],
    distance: NDArray[np.float64],
    path: NDArray[np.float64],
    ox: float,
    oy: float,
    res: float,
    radius: float,
    exact_within: float,
) -> bool:
    """True if a lethal master cell's centre lies within ``radius`` (m) of the polyline
    ``path`` (K, 2), m. ``distance`` (H, W) m, each cell centre's distance to the nearest
    lethal centre, exact up to ``exact_within`` m (beyond it only known to be farther), skips
    the samples with nothing that near (a sample lies within half a cell diagonal of its
    cell's centre) when that reach is inside the exact zone."""
    h, w = master.shape
    k = int(math.ceil(radius / res)) + 1
    slack = radius + 0.5 * math.sqrt(2.0) * res
    prune = slack < exact_within
    r2 = radius * radius
    n = path.shape[0]
    for i in range(max(n - 1, 1)):
        ax = path[i, 0]
        ay = path[i, 1]
        bx = path[min(i + 1, n - 1), 0]
        by = path[min(i + 1, n - 1), 1]
        seg = math.hypot(bx - ax, by - ay)
        steps = max(1, int(math.ceil(seg / (0.5 * res))))
        for s in range(steps + 1):
            t = s / steps
            px = ax + (bx - ax) * t
            py = ay + (by - ay) * t
            cx = int(math.floor((px - ox) / res))
            cy = int(math.floor((py - oy) / res))
            if prune and 0 <= cx < w and 0 <= cy < h and distance[cy, cx] > slack:
                continue
            for y in range(max(cy - k, 0), min(cy + k, h - 1) + 1):
                for x in range(max(cx - k, 0), min(cx + k, w - 1) + 1):
                    if master[y, x] != LETHAL_OBSTACLE:
                        continue
                    dx = ox + (x + 0.5) * res - px
                    dy = oy + (y + 0.5) * res - py
                    if dx * dx + dy * dy <= r2:
                        return True
    return False


class LayeredCostmap:
    """Static + obstacle layers and their inflation (see the module doc).

    Args:
        grid: the map the robot knows (occupancy 0..100, -1 unknown).
        inscribed_radius, inflation_radius, cost_scaling_factor: the inflation (m, m, 1/m).
        lethal_threshold, unknown_mode: the static layer (see :func:`static_costs`).
        layer: the obstacle layer's options.

    Attributes:
        static: (H, W) uint8 static layer; master: (H, W) uint8 combined layers;
        cost: (H, W) uint8 inflated costs; distance: (H, W) float64 m to the nearest lethal
        master cell (exact up to the inflation radius; beyond it at least that radius);
        layer: the :class:`ObstacleLayer`; version: bumped when the costs changed.
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        *,
        inscribed_radius: float,
        inflation_radius: float,
        cost_scaling_factor: float,
        circumscribed_radius: float = 0.0,
        lethal_threshold: int = 100,
        unknown_mode: UnknownMode = "unknown",
        layer: ObstacleLayerOptions | None = None,
    ) -> None:
        self.grid = grid
        self.geometry = grid.geometry
        self.inscribed_radius = float(inscribed_radius)
        self.inflation_radius = float(inflation_radius)
        self.cost_scaling_factor = float(cost_scaling_factor)
        self.circumscribed_radius = float(circumscribed_radius)
        res = grid.resolution
        self.static = static_costs(
            grid, lethal_threshold=lethal_threshold, unknown_mode=unknown_mode
        )
        self.master = self.static.copy()
        self.layer = ObstacleLayer(grid.geometry, layer or ObstacleLayerOptions())
        reach = max(self.inflation_radius, self.inscribed_radius) / res
        self._ox, self._oy, self._od2 = _offsets(reach)
        self._span = _row_spans(self._ox, self._oy)
        #: the first offset at each squared distance (where a search from it starts)
        self._first = np.searchsorted(
            self._od2, np.arange(int(math.floor(reach * reach)) + 1), side="left"
        ).astype(np.int64)
        self._table = cost_table(
            int(math.floor(reach * reach)),
            resolution=res,
            inscribed=self.inscribed_radius,
            inflation=self.inflation_radius,
            k=self.cost_scaling_factor,
        )
        self._far_m = reach * res
        shape = grid.data.shape
        self.dist2 = np.empty(shape, dtype=np.int32)
        self.distance = np.empty(shape, dtype=np.float64)
        self.cost = np.empty(shape, dtype=np.uint8)
        self._flag = np.zeros(shape, dtype=bool)
        self.version = 0
        self._snapshot: Costmap | None = None
        self.layer.recombine(self.static, self.master)
        self.refresh_all()

    # ------------------------------------------------------------ updates

    def refresh_all(self) -> None:
        """Inflate the whole master grid again (start, reset, options)."""
        lethal = self.master == LETHAL_OBSTACLE
        d = distance_to_features(lethal, resolution=self.geometry.resolution)
        self.distance[...] = d
        cells2 = np.square(d / self.geometry.resolution)
        limit = self._table.shape[0] - 1
        self.dist2[...] = np.where(cells2 <= limit + 0.5, np.rint(cells2), FAR).astype(np.int32)
        _full_costs(self.master, self.dist2, self._table, self.cost)
        self._changed()

    def _changed(self) -> None:
        self.version += 1
        self._snapshot = None

    def _apply_layer_changes(self) -> int:
        got = self.layer.changed_cells()
        if got is None:
            self.refresh_all()
            return self.master.size
        idx, old = got
        if idx.shape[0] == 0:
            return 0
        touched = _incremental(
            self.master,
            self.dist2,
            self.cost,
            self.distance,
            self._flag,
            np.ascontiguousarray(idx),
            np.ascontiguousarray(old),
            self._ox,
            self._oy,
            self._od2,
            self._first,
            self._span,
            self._table,
            float(self.geometry.resolution),
            float(self._far_m),
        )
        self._changed()
        return int(touched) + int(idx.shape[0])

    def update_scan(
        self,
        ranges: NDArray[np.float64],
        *,
        angle_min: float,
        angle_increment: float,
        range_min: float,
        range_max: float,
        sensor: tuple[float, float, float],
        robot: tuple[float, float] | tuple[float, float, float],
    ) -> int:
        """One scan into the obstacle layer, then the local re-inflation (arguments as
        :meth:`ObstacleLayer.update`). Returns the number of master cells that changed."""
        n = self.layer.update(
            self.static,
            self.master,
            ranges,
            angle_min=angle_min,
            angle_increment=angle_increment,
            range_min=range_min,
            range_max=range_max,
            sensor=sensor,
            robot=robot,
        )
        if n:
            self._apply_layer_changes()
        return n

    def set_layer_options(self, options: ObstacleLayerOptions) -> None:
        """New obstacle-layer options (a new ``track_unknown_space`` forgets the layer)."""
        if options == self.layer.options:
            return
        self.layer.set_options(options, self.static, self.master)
        if self.layer.changed_cells() is None:
            self.refresh_all()

    def reset_layer(self) -> None:
        """Forget every observation."""
        self.layer.reset(self.static, self.master)
        self.refresh_all()

    # ------------------------------------------------------------ reading

    def costmap(self) -> Costmap:
        """The costs as a :class:`Costmap` (read-only copies, cached until the next change)."""
        if self._snapshot is None:
            cost = self.cost.copy()
            dist = self.distance.copy()
            cost.setflags(write=False)
            dist.setflags(write=False)
            self._snapshot = Costmap(
                cost=cost,
                distance=dist,
                geometry=self.geometry,
                inscribed_radius=self.inscribed_radius,
                inflation_radius=self.inflation_radius,
                cost_scaling_factor=self.cost_scaling_factor,
                circumscribed_radius=self.circumscribed_radius,
            )
        return self._snapshot

    def adopt_layer(self, other: LayeredCostmap) -> None:
        """Take over ``other``'s observations (same grid shape): new inflation or static
        parameters keep what the laser has seen."""
        if other.layer.data.shape != self.layer.data.shape:
            return
        if other.layer.options.default_value == self.layer.options.default_value:
            self.layer.data[...] = other.layer.data
            self.layer.recombine(self.static, self.master)
            self.refresh_all()

    def lethal_near(self, path: NDArray[np.float64], radius: float) -> bool:
        """True if a lethal cell of the combined layers lies within ``radius`` (m) of the
        polyline ``path`` (K, 2), m: the blocked-path test on what the robot knows."""
        if path.shape[0] == 0:
            return False
        g = self.geometry
        return bool(
            _lethal_near_polyline(
                self.master,
                self.distance,
                np.ascontiguousarray(path, dtype=np.float64),
                float(g.origin_x),
                float(g.origin_y),
                float(g.resolution),
                float(radius),
                float(self._far_m),
            )
        )

    def master_grid(self) -> OccupancyGrid:
        """The combined layers as an occupancy grid (254 -> 100, 255 -> -1, else 0)."""
        data = np.zeros(self.master.shape, dtype=np.int8)
        data[self.master == LETHAL_OBSTACLE] = 100
        data[self.master == NO_INFORMATION] = -1
        g = self.grid
        return OccupancyGrid(data, resolution=g.resolution, origin=g.origin, source=g.source)

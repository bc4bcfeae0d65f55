"""The laser obstacle layer of the costmap, with costmap_2d / Nav2 ``ObstacleLayer`` semantics.

One uint8 grid on the map's cells holding FREE_SPACE (0), LETHAL_OBSTACLE (254) or
NO_INFORMATION (255). Each scan (``ObstacleLayer::updateBounds``, then ``updateCosts``):

1. *clearing* (``raytraceFreespace``): every beam with a reading is traced from the sensor's
   cell with Bresenham's line (costmap_2d ``raytraceLine``: the cells from
   ``raytrace_min_range`` up to the end cell, the end cell included, the line cut at
   ``raytrace_max_range``); the cells it crosses become FREE_SPACE, so an obstacle that moved
   away is forgotten once a beam passes through where it was;
2. *marking*: every hit nearer than ``obstacle_max_range`` (and at least
   ``obstacle_min_range``) from the sensor marks its cell LETHAL_OBSTACLE (after the
   clearing, so a hit is never cleared by its own beam);
3. *footprint clearing* (``footprint_clearing_enabled``): the cells under the robot's padded
   footprint polygon placed at the robot's pose become FREE_SPACE, filled as costmap_2d's
   ``setConvexPolygonCost`` does (``polygonOutlineCells``: Bresenham lines between the
   vertices' cells, closing edge included; ``convexFillCells``: every cell of each column
   between the outline's lowest and highest cell in it). A disc footprint (``robot_radius``)
   is the 16-gon of ``makeFootprintFromRadius``. Unlike costmap_2d (which then skips the
   clearing), a footprint partly off the map is clipped to the map.

Readings follow REP 117 and the LaserScan projector: NaN and -inf (too near) are dropped;
+inf (nothing within range) is dropped, unless ``inf_is_valid``, then it clears its beam to
``range_max`` (``laserScanValidInfCallback``). Cells start NO_INFORMATION with
``track_unknown_space`` and FREE_SPACE without (``default_value_``). With ``rolling_window``
the layer keeps only a ``width`` x ``height`` window centred on the robot: cells that leave the
window return to the default. This is not Nav2's rolling ``local_costmap`` (a robot-centred
grid of its own that moves with the robot): the layer stays on the global grid's cells, the
static layer and the costmap's size and origin do not move, only the layer forgets.

The layer writes into the master grid (:func:`combine_cell`, ``combination_method``:
0 Overwrite, 1 Max, 2 MaxWithoutUnknownOverwrite of ``CostmapLayer``) as it changes, and
lists the master cells that changed (with their old values), so the inflation above it is
redone only around them (:mod:`planner.world.layered_costmap`).

Example::

    geo = GridGeometry(100, 80, 0.05)
    layer = ObstacleLayer(geo, ObstacleLayerOptions(obstacle_max_range=2.5))
    static = np.zeros((80, 100), np.uint8)
    master = static.copy()
    ranges = np.full(360, np.inf)
    ranges[0] = 1.0                                      # one hit 1 m ahead
    changed = layer.update(static, master, ranges, angle_min=0.0, angle_increment=np.pi / 180,
                           range_min=0.12, range_max=3.5, sensor=(1.0, 2.0, 0.0),
                           robot=(1.0, 2.0))
    int(layer.data[40, 40])                              # 254: the hit at (2.0, 2.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

import planner.kernels as nb
from planner.world.grid import GridGeometry

FREE_SPACE = 0
LETHAL_OBSTACLE = 254
NO_INFORMATION = 255
#: Room for this many master changes per update (more: the caller recomputes everything).
MAX_CHANGES = 1 << 18
OVERWRITE, MAX, MAX_WITHOUT_UNKNOWN_OVERWRITE = 0, 1, 2
#: costmap_2d ``makeFootprintFromRadius``: a disc footprint as a 16-gon.
FOOTPRINT_RADIUS_POINTS = 16


@dataclass(frozen=True)
class ObstacleLayerOptions:
    """The layer's settings (Nav2 ``obstacle_layer`` names; metres).

    ``footprint``: the padded footprint polygon in the robot frame ((x, y) m, at least 3
    points) that footprint clearing empties; empty: the 16-gon of radius
    ``footprint_radius`` (m), as costmap_2d's ``makeFootprintFromRadius``.
    """

    combination_method: int = MAX
    footprint_clearing_enabled: bool = True
    marking: bool = True
    clearing: bool = True
    obstacle_max_range: float = 2.5
    obstacle_min_range: float = 0.0
    raytrace_max_range: float = 3.0
    raytrace_min_range: float = 0.0
    inf_is_valid: bool = False
    track_unknown_space: bool = False
    rolling_window: bool = False
    width: float = 5.0
    height: float = 5.0
    footprint_radius: float = 0.105
    footprint: tuple[tuple[float, float], ...] = ()
    #: updates per second of scan time (0: every scan); the owner applies it
    update_frequency: float = 0.0

    def __post_init__(self) -> None:
        if self.combination_method not in (OVERWRITE, MAX, MAX_WITHOUT_UNKNOWN_OVERWRITE):
            raise ValueError(
                f"combination_method must be 0, 1 or 2, got {self.combination_method!r}"
            )

        if self.footprint and len(self.footprint) < 3:
            raise ValueError(f"footprint needs at least 3 points, got {len(self.footprint)}")

    @property
    def default_value(self) -> int:
        return NO_INFORMATION if self.track_unknown_space else FREE_SPACE

    def clearing_polygon(self) -> NDArray[np.float64]:
        """(N, 2) m, robot frame: the polygon footprint clearing empties ((0, 2) when off)."""
        if not self.footprint_clearing_enabled:
            return np.zeros((0, 2))
        if self.footprint:
            return np.array(self.footprint, dtype=np.float64)
        if self.footprint_radius <= 0.0:
            return np.zeros((0, 2))
        a = np.arange(FOOTPRINT_RADIUS_POINTS) * (2.0 * math.pi / FOOTPRINT_RADIUS_POINTS)
        return self.footprint_radius * np.stack([np.cos(a), np.sin(a)], axis=1)


@nb.njit(cache=True, inline="always")
def combine_cell(static: int, layer: int, method: int) -> int:
    """The master value of one cell from the static layer's and this layer's values
    (``CostmapLayer::updateWithOverwrite / updateWithMax /
    updateWithMaxWithoutUnknownOverwrite``)."""
    if layer == NO_INFORMATION:
        return static
    if method == OVERWRITE:
        return layer
    if method == MAX:
        if static == NO_INFORMATION or static < layer:
            return layer
        return static
    if static != NO_INFORMATION and static < layer:
        return layer
    return static


@nb.njit(cache=True, inline="always")
def _set(
    layer: NDArray[np.uint8],
    static: NDArray[np.uint8],
    master: NDArray[np.uint8],
    changes: NDArray[np.int64],
    x: int,
    y: int,
    value: int,
    method: int,
) -> None:
    if layer[y, x] == value:
        return
    layer[y, x] = value
    m = combine_cell(static[y, x], value, method)
    old = master[y, x]
    if old != m:
        master[y, x] = m
        n = changes[0]
        if 2 * n + 2 < changes.shape[0]:
            changes[2 * n + 1] = y * layer.shape[1] + x
            changes[2 * n + 2] = old
        changes[0] = n + 1


@nb.njit(cache=True)
def _update_kernel(
    layer: NDArray[np.uint8],
    static: NDArray[np.uint8],
    master: NDArray[np.uint8],
    changes: NDArray[np.int64],
    ranges: NDArray[np.float64],
    angle0: float,
    dangle: float,
    range_min: float,
    range_max: float,
    ox: float,
    oy: float,
    rx: float,
    ry: float,
    mark_min: float,
    mark_max: float,
    ray_min: float,
    ray_max: float,
    inf_is_valid: bool,
    marking: bool,
    clearing: bool,
    method: int,
    poly: NDArray[np.float64],
    win: NDArray[np.int64],
    new_win: NDArray[np.int64],
    default: int,
    stamp: NDArray[np.int32],
    scan_id: int,
) -> None:
    """One scan; coordinates in cells (continuous, the cell (i, j) spans [i, i+1)).
    ``win``/``new_win``: the rolling window's old and new (x0, y0, x1, y1) cells, inclusive
    (x1 < x0: none). ``changes``: [count, idx0, old0, idx1, old1, ...] of the master.
    ``stamp`` (H, W): cells this scan marks get ``scan_id`` first, and the clearing skips
    them: the end state is costmap_2d's (clear, then mark) without a hit cell going FREE and
    back to LETHAL at every scan (which would make the inflation above redo it)."""
    h, w = layer.shape
    n = ranges.shape[0]
    # each beam's direction once, and the cell this scan will mark (-1: none)
    cs = np.empty(n)
    sn = np.empty(n)
    mark_cell = np.full(n, -1, np.int64)
    for i in range(n):
        a = angle0 + i * dangle
        cs[i] = math.cos(a)
        sn[i] = math.sin(a)
        r = ranges[i]
        if not marking or not (r >= range_min and r < range_max):
            continue
        if r >= mark_max or r < mark_min:
            continue
        px = int(math.floor(ox + r * cs[i]))
        py = int(math.floor(oy + r * sn[i]))
        if 0 <= px < w and 0 <= py < h:
            stamp[py, px] = scan_id
            mark_cell[i] = py * w + px
    # rolling window: cells of the old window outside the new one go back to the default
    if win[2] >= win[0]:
        for y in range(max(win[1], 0), min(win[3], h - 1) + 1):
            for x in range(max(win[0], 0), min(win[2], w - 1) + 1):
                outside = x < new_win[0] or x > new_win[2] or y < new_win[1] or y > new_win[3]
                if outside and layer[y, x] != default:
                    _set(layer, static, master, changes, x, y, default, method)
    x0 = int(math.floor(ox))
    y0 = int(math.floor(oy))
    inside0 = 0 <= x0 < w and 0 <= y0 < h
    for i in range(n):
        r = ranges[i]
        if r != r:  # NaN: dropped
            continue
        valid_hit = r >= range_min and r < range_max
        if not valid_hit:
            if inf_is_valid and math.isinf(r) and r > 0.0:  # +inf: clear to range_max
                r = range_max - 1e-4
            else:
                continue
        ca = cs[i]
        sa = sn[i]
        # ---- clearing (raytraceLine from the sensor's cell to the end cell)
        if clearing and inside0:
            ex = ox + r * ca
            ey = oy + r * sa
            # stay on the map (raytraceFreespace clips the end point to the map's edge)
            t = 1.0
            if ex < 0.0:
                t = min(t, (0.0 - ox) / (ex - ox))
            if ey < 0.0:
                t = min(t, (0.0 - oy) / (ey - oy))
            if ex > w - 1e-3:
                t = min(t, (w - 1e-3 - ox) / (ex - ox))
            if ey > h - 1e-3:
                t = min(t, (h - 1e-3 - oy) / (ey - oy))
            ex = ox + (ex - ox) * t
            ey = oy + (ey - oy) * t
            x1 = int(math.floor(ex))
            y1 = int(math.floor(ey))
            dx = x1 - x0
            dy = y1 - y0
            adx = abs(dx)
            ady = abs(dy)
            dist = math.sqrt(dx * dx + dy * dy)
            if dist >= ray_min:
                sx = 1 if dx > 0 else -1
                sy = 1 if dy > 0 else -1
                cx = x0
                cy = y0
                # start at raytrace_min_range along the line
                if ray_min > 0.0 and dist > 0.0:
                    f = ray_min / dist
                    cx = x0 + int(dx * f)
                    cy = y0 + int(dy * f)
                    dx = x1 - cx
                    dy = y1 - cy
                    adx = abs(dx)
                    ady = abs(dy)
                scale = 1.0 if dist <= 0.0 else min(1.0, ray_max / dist)
                if adx >= ady:
                    err = adx // 2
                    steps = int(scale * adx)
                    for _ in range(steps):
                        if layer[cy, cx] != FREE_SPACE and stamp[cy, cx] != scan_id:
                            _set(layer, static, master, changes, cx, cy, FREE_SPACE, method)
                        cx += sx
                        err += ady
                        if err >= adx:
                            cy += sy
                            err -= adx
                else:
                    err = ady // 2
                    steps = int(scale * ady)
                    for _ in range(steps):
                        if layer[cy, cx] != FREE_SPACE and stamp[cy, cx] != scan_id:
                            _set(layer, static, master, changes, cx, cy, FREE_SPACE, method)
                        cy += sy
                        err += adx
                        if err >= ady:
                            cx += sx
                            err -= ady
                if 0 <= cx < w and 0 <= cy < h and stamp[cy, cx] != scan_id:
                    _set(layer, static, master, changes, cx, cy, FREE_SPACE, method)
    # ---- marking (after every beam's clearing)
    for i in range(n):
        c = mark_cell[i]
        if c >= 0:
            py = c // w
            _set(layer, static, master, changes, c - py * w, py, LETHAL_OBSTACLE, method)
    # ---- footprint clearing (setConvexPolygonCost of the footprint at the robot's pose)
    if poly.shape[0] >= 3:
        _clear_polygon(layer, static, master, changes, poly, method)


@nb.njit(cache=True)
def _clear_polygon(
    layer: NDArray[np.uint8],
    static: NDArray[np.uint8],
    master: NDArray[np.uint8],
    changes: NDArray[np.int64],
    poly: NDArray[np.float64],
    method: int,
) -> None:
    """FREE_SPACE on costmap_2d's ``convexFillCells`` of ``poly`` ((N, 2) in continuous cell
    coordinates): per column, the cells between the Bresenham outline's lowest and highest
    cell in it; clipped to the grid."""
    h, w = layer.shape
    m = poly.shape[0]
    cx = np.empty(m, np.int64)
    cy = np.empty(m, np.int64)
    for k in range(m):
        cx[k] = int(math.floor(poly[k, 0]))
        cy[k] = int(math.floor(poly[k, 1]))
    xmin = cx.min()
    ncol = cx.max() - xmin + 1
    lo = np.full(ncol, 1 << 40, np.int64)
    hi = np.full(ncol, -(1 << 40), np.int64)
    for k in range(m):
        x = cx[k]
        y = cy[k]
        x1 = cx[(k + 1) % m]
        y1 = cy[(k + 1) % m]
        dx = x1 - x
        dy = y1 - y
        adx = abs(dx)
        ady = abs(dy)
        sx = 1 if dx > 0 else -1
        sy = 1 if dy > 0 else -1
        major = max(adx, ady)
        err = major // 2
        for _ in range(major + 1):  # bresenham2D: the start cell, then one per step, the end
            c = x - xmin
            lo[c] = min(lo[c], y)
            hi[c] = max(hi[c], y)
            if adx >= ady:
                x += sx
                err += ady
                if err >= adx:
                    y += sy
                    err -= adx
            else:
                y += sy
                err += adx
                if err >= ady:
                    x += sx
                    err -= ady
    for c in range(ncol):
        x = xmin + c
        if x < 0 or x >= w or lo[c] > hi[c]:
            continue
        for y in range(max(lo[c], 0), min(hi[c], h - 1) + 1):
            if layer[y, x] != FREE_SPACE:  # (a call per free cell costs more than the walk)
                _set(layer, static, master, changes, x, y, FREE_SPACE, method)


@nb.njit(cache=True)
def _recombine(
    layer: NDArray[np.uint8], static: NDArray[np.uint8], master: NDArray[np.uint8], method: int
) -> None:
    h, w = layer.shape
    for y in range(h):
        for x in range(w):
            master[y, x] = combine_cell(static[y, x], layer[y, x], method)


class ObstacleLayer:
    """The layer's grid and its update (see the module doc).

    Attributes:
        data: (H, W) uint8, FREE_SPACE / LETHAL_OBSTACLE / NO_INFORMATION.
        changes: the last update's master changes: ``changes[0]`` = count K, then K pairs
            (flat index ``iy * W + ix``, old master value); K above the room means "too
            many, recompute all" (see :meth:`changed_cells`).
        version: bumped whenever a master cell changed.
    """

    def __init__(self, geometry: GridGeometry, options: ObstacleLayerOptions) -> None:
        self.geometry = geometry
        self.options = options
        shape = (geometry.height, geometry.width)
        self.data: NDArray[np.uint8] = np.full(shape, options.default_value, dtype=np.uint8)
        self.changes: NDArray[np.int64] = np.zeros(2 * MAX_CHANGES + 1, dtype=np.int64)
        self.version = 0
        self._win = np.array([0, 0, -1, -1], dtype=np.int64)
        self._stamp: NDArray[np.int32] = np.zeros(shape, dtype=np.int32)
        self._scan_id = 0
        self._clearing: NDArray[np.float64] | None = None
        self._clearing_options: ObstacleLayerOptions | None = None

    def reset(self, static: NDArray[np.uint8], master: NDArray[np.uint8]) -> None:
        """Forget every observation (``ObstacleLayer::reset``); ``master`` recombined."""
        self.data.fill(self.options.default_value)
        self._win[:] = (0, 0, -1, -1)
        self.recombine(static, master)

    def set_options(
        self, options: ObstacleLayerOptions, static: NDArray[np.uint8], master: NDArray[np.uint8]
    ) -> None:
        """New options; a new default value (``track_unknown_space``) resets the layer."""
        old, self.options = self.options, options
        if old.default_value != options.default_value or (
            old.rolling_window and not options.rolling_window
        ):
            self.reset(static, master)
        elif old.combination_method != options.combination_method:
            self.recombine(static, master)

    def recombine(self, static: NDArray[np.uint8], master: NDArray[np.uint8]) -> None:
        """Rewrite ``master`` from ``static`` and the layer (all cells)."""
        _recombine(self.data, static, master, self.options.combination_method)
        self.changes[0] = MAX_CHANGES + 1  # everything may have changed
        self.version += 1

    def changed_cells(self) -> tuple[NDArray[np.int64], NDArray[np.int64]] | None:
        """The last update's changed master cells: (flat indices, old values), or None when
        they were too many to list (recompute everything)."""
        n = int(self.changes[0])
        if n > MAX_CHANGES:
            return None
        pairs = self.changes[1 : 2 * n + 1].reshape(n, 2)
        return pairs[:, 0], pairs[:, 1]

    def update(
        self,
        static: NDArray[np.uint8],
        master: NDArray[np.uint8],
        ranges: NDArray[np.float64],
        *,
        angle_min: float,
        angle_increment: float,
        range_min: float,
        range_max: float,
        sensor: tuple[float, float, float],
        robot: tuple[float, float] | tuple[float, float, float],
    ) -> int:
        """Clear, mark and clear the footprint for one scan; write the changes into
        ``master`` (H, W uint8, combined over ``static``). ``ranges`` (N,) m with beam angles
        ``angle_min + i * angle_increment`` relative to the sensor's heading; ``sensor`` the
        sensor's (x, y, yaw) and ``robot`` the robot's (x, y[, yaw]), world metres and rad
        (yaw 0 when left out; it turns the footprint polygon). Returns the number of master
        cells that changed."""
        o = self.options
        g = self.geometry
        res = g.resolution
        ox = (sensor[0] - g.origin_x) / res
        oy = (sensor[1] - g.origin_y) / res
        rx = (robot[0] - g.origin_x) / res
        ry = (robot[1] - g.origin_y) / res
        new_win = np.array([0, 0, -1, -1], dtype=np.int64)
        if o.rolling_window:
            hw, hh = 0.5 * o.width / res, 0.5 * o.height / res
            new_win[:] = (
                math.floor(rx - hw),
                math.floor(ry - hh),
                math.floor(rx + hw),
                math.floor(ry + hh),
            )
        r = np.ascontiguousarray(ranges, dtype=np.float64) / res
        yaw = float(robot[2]) if len(robot) > 2 else 0.0
        fp = self._clearing
        if fp is None or self._clearing_options is not o:
            fp = self._clearing = o.clearing_polygon()
            self._clearing_options = o
        c, s_ = math.cos(yaw), math.sin(yaw)
        poly = np.empty_like(fp)
        poly[:, 0] = rx + (c * fp[:, 0] - s_ * fp[:, 1]) / res
        poly[:, 1] = ry + (s_ * fp[:, 0] + c * fp[:, 1]) / res
        self.changes[0] = 0
        _update_kernel(
            self.data,
            static,
            master,
            self.changes,
            r,
            float(angle_min + sensor[2]),
            float(angle_increment),
            float(range_min) / res,
            float(range_max) / res,
            ox,
            oy,
            rx,
            ry,
            o.obstacle_min_range / res,
            o.obstacle_max_range / res,
            o.raytrace_min_range / res,
            o.raytrace_max_range / res,
            bool(o.inf_is_valid),
            bool(o.marking),
            bool(o.clearing),
            int(o.combination_method),
            poly,
            self._win,
            new_win,
            int(o.default_value),
            self._stamp,
            self._next_scan_id(),
        )
        changed = int(self.changes[0])
        if o.rolling_window:
            self._win[:] = new_win
        if changed:
            self.version += 1
        return changed

    def _next_scan_id(self) -> int:
        self._scan_id += 1
        if self._scan_id >= 2**31 - 1:
            self._stamp.fill(0)
            self._scan_id = 1
        return self._scan_id

    def marked(self) -> NDArray[np.int64]:
        """(K,) flat indices (``iy * W + ix``) of the cells marked LETHAL_OBSTACLE."""
        out: NDArray[np.int64] = np.flatnonzero(self.data == LETHAL_OBSTACLE)
        return out

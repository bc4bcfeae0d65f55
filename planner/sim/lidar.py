"""Simulated 2-D laser scanner with sensor_msgs/LaserScan semantics.

Rays are cast through the static occupancy grid with an exact grid traversal
(Amanatides & Woo, "A Fast Voxel Traversal Algorithm for Ray Tracing", 1987; :func:`cast_rays`,
the reference) and against moving discs analytically; the nearer hit wins. The simulators use
:class:`RayCaster`: the grid's exposed cell edges merged into wall segments once per map, and
per scan one compiled call that intersects every beam with the front-facing segments in range
whose angular extent covers it, with the cell walk's own boundary formula, so the hits are the
same (tested against :func:`cast_rays` on random maps and poses) at about 3x the speed.

Range conventions follow REP 117: a beam that sees
nothing within ``range_max`` reads ``+inf``, a reading closer than ``range_min`` reads ``-inf``.

Units: metres and radians. Beam angles are counter-clockwise from the sensor's +x (forward)
axis; the sensor is mounted at ``(offset_x, offset_y, offset_yaw)`` in the robot's frame
(:meth:`LaserConfig.sensor_pose`).

Example::

    scan = simulate_scan(grid.occupied_mask(), grid.geometry, Pose2D(1.0, 2.0, 0.0),
                         LaserConfig(), rng=np.random.default_rng(0))
    hits = scan.points_world(Pose2D(1.0, 2.0, 0.0))   # (M, 2) world points
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from planner.errors import ParameterError
from planner.types import LaserScan, Pose2D
from planner.world.edt import distance_to_features
from planner.world.grid import GridGeometry

_TWO_PI = 2.0 * math.pi
#: Spans within this of 2*pi (rad) are treated as a full circle.
_FULL_CIRCLE_EPS = 1e-9
_NO_NOISE = np.zeros(0, dtype=np.float64)


@dataclass(frozen=True)
class _ScanConsts:
    """Per-model constants of a scan (see :attr:`LaserConfig._consts`)."""

    angles: NDArray[np.float64]  # (N,) beam angles from the sensor's forward axis, rad
    cos_rel: NDArray[np.float64]  # (N,)
    sin_rel: NDArray[np.float64]  # (N,)
    inc: float
    full: bool
    angle_max_beam: float  # the last beam's angle, rad
    mounted: bool  # a non-zero mounting offset


@dataclass(frozen=True)
class LaserConfig:
    """Scanner model. Defaults resemble the TurtleBot3's LDS-01 (360 beams, 0.12-3.5 m).

    Attributes:
        num_beams: number of beams N (>= 1).
        angle_min: first beam angle, rad, relative to the sensor's forward axis.
        angle_max: end of the angular span, rad. For a full circle (``angle_max - angle_min``
            equal to 2*pi) the end is exclusive and ``angle_increment = span / N``; for a
            smaller span both ends are beams and ``angle_increment = span / (N - 1)``.
        range_min: readings closer than this are reported as ``-inf``, m (>= 0).
        range_max: readings beyond this are reported as ``+inf``, m (> range_min).
        noise_std: standard deviation of the additive Gaussian range noise, m (>= 0).
        offset_x: forward offset of the sensor from the robot's origin, m.
        offset_y: leftward offset of the sensor from the robot's origin, m.
        offset_yaw: yaw of the sensor's forward axis relative to the robot's heading, rad.
        dropout: probability in [0, 1) that a beam returns nothing (reads NaN, REP 117's
            "no valid measurement"); 0 draws no random numbers for it.
    """

    num_beams: int = 360
    angle_min: float = -math.pi
    angle_max: float = math.pi
    range_min: float = 0.12
    range_max: float = 3.5
    noise_std: float = 0.01
    offset_x: float = 0.0
    offset_y: float = 0.0
    offset_yaw: float = 0.0
    dropout: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.num_beams, bool) or not isinstance(self.num_beams, int | np.integer):
            raise ParameterError(f"LaserConfig.num_beams must be an int, got {self.num_beams!r}")
        if self.num_beams < 1:
            raise ParameterError(f"LaserConfig.num_beams must be >= 1, got {self.num_beams!r}")
        for name in (
            "angle_min",
            "angle_max",
            "range_min",
            "range_max",
            "noise_std",
            "offset_x",
            "offset_y",
            "offset_yaw",
            "dropout",
        ):
            value = float(getattr(self, name))
            if name != "range_max" and not math.isfinite(value):
                raise ParameterError(f"LaserConfig.{name} must be finite, got {value!r}")
        for name in ("angle_min", "angle_max"):
            value = float(getattr(self, name))
            if abs(value) > math.pi + _FULL_CIRCLE_EPS:
                raise ParameterError(
                    f"LaserConfig.{name} must be within [-pi, pi] rad, got {value!r}"
                )
        if not 0.0 <= self.dropout < 1.0:
            raise ParameterError(f"LaserConfig.dropout must be in [0, 1), got {self.dropout!r}")
        span = self.angle_max - self.angle_min
        if not span > 0:
            raise ParameterError(
                f"LaserConfig.angle_max ({self.angle_max!r}) must exceed angle_min "
                f"({self.angle_min!r})"
            )
        if span > _TWO_PI + _FULL_CIRCLE_EPS:
            raise ParameterError(
                f"LaserConfig angle span (angle_max - angle_min = {span!r}) exceeds 2*pi"
            )
        if self.range_min < 0:
            raise ParameterError(f"LaserConfig.range_min must be >= 0, got {self.range_min!r}")
        if math.isnan(self.range_max) or not self.range_max > self.range_min:
            raise ParameterError(
                f"LaserConfig.range_max ({self.range_max!r}) must exceed range_min "
                f"({self.range_min!r})"
            )
        if self.noise_std < 0:
            raise ParameterError(f"LaserConfig.noise_std must be >= 0, got {self.noise_std!r}")

    @property
    def full_circle(self) -> bool:
        """True when the span is a full turn (the end angle is then not a beam)."""
        return abs((self.angle_max - self.angle_min) - _TWO_PI) <= _FULL_CIRCLE_EPS

    @property
    def angle_increment(self) -> float:
        """Angle between consecutive beams, rad (0 for a single beam over a partial span)."""
        span = self.angle_max - self.angle_min
        if self.full_circle:
            return span / self.num_beams
        return span / (self.num_beams - 1) if self.num_beams > 1 else 0.0

    def angles(self) -> NDArray[np.float64]:
        """(N,) beam angles, rad, relative to the sensor's forward axis."""
        return self.angle_min + np.arange(self.num_beams, dtype=np.float64) * self.angle_increment

    @functools.cached_property
    def _consts(self) -> _ScanConsts:
        """What every scan with this model needs, computed once (the config is frozen)."""
        a = self.angles()
        c = np.cos(a)
        s = np.sin(a)
        for arr in (a, c, s):
            arr.setflags(write=False)
        inc = self.angle_increment
        return _ScanConsts(
            angles=a,
            cos_rel=c,
            sin_rel=s,
            inc=inc,
            full=self.full_circle,
            angle_max_beam=self.angle_min + (self.num_beams - 1) * inc,
            mounted=not (self.offset_x == 0.0 and self.offset_y == 0.0 and self.offset_yaw == 0.0),
        )

    def sensor_pose(self, pose: Pose2D) -> Pose2D:
        """The sensor's pose in the world (m, m, rad) when the robot is at ``pose``: the
        mounting offset ``(offset_x, offset_y, offset_yaw)`` composed onto ``pose``."""
        if not self._consts.mounted:
            return pose
        c = math.cos(pose.theta)
        s = math.sin(pose.theta)
        return Pose2D(
            pose.x + c * self.offset_x - s * self.offset_y,
            pose.y + s * self.offset_x + c * self.offset_y,
            pose.theta + self.offset_yaw,
        )


#: Free radii below this (cells) are not worth a jump: the ray walks cell by cell instead.
_MIN_JUMP = 1.0
#: Safety margin (cells) taken off every free radius: covers the float32 rounding of the
#: field (< 1e-4 cells for maps up to 10^4 cells across) and the float64 error of ray points.
_FIELD_MARGIN = 1e-3


@njit(cache=True)
def _cast_one(
    occ: NDArray[np.bool_],
    dist: NDArray[np.float32],
    gx: float,
    gy: float,
    dx: float,
    dy: float,
    rmax: float,
) -> float:
    """Distance (grid units) to the first occupied cell along one ray, or inf.

    ``dist`` is either empty or (H, W) from :func:`skip_field`: each cell's free radius, a
    distance no point of the cell can travel in any direction without reaching an occupied
    cell. With it, the ray jumps through open space by the free radius of the cell it is
    in (sphere tracing), again whenever the exact walk enters a cell with a free radius of
    at least a cell, and walks the last cells exactly; a jump never passes a cell the ray
    touches and never ends inside one, and every reported distance is computed from the
    origin by the exact walk's formula, so the result is identical to the plain walk."""
    h, w = occ.shape
    if not (math.isfinite(dx) and math.isfinite(dy)):
        return math.nan
    # Clip the ray to the map rectangle [0, w] x [0, h] (slab method).
    t0 = 0.0
    t1 = math.inf
    if dx != 0.0:
        ta = (0.0 - gx) / dx
        tb = (w - gx) / dx
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    elif gx < 0.0 or gx >= w:
        return math.inf
    if dy != 0.0:
        ta = (0.0 - gy) / dy
        tb = (h - gy) / dy
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    elif gy < 0.0 or gy >= h:
        return math.inf
    if t0 > t1 or t0 > rmax:
        return math.inf
    use_field = dist.shape[0] == h and dist.shape[1] == w
    sx = 1 if dx > 0.0 else -1
    sy = 1 if dy > 0.0 else -1
    inv_dx = 1.0 / dx if dx != 0.0 else math.inf
    inv_dy = 1.0 / dy if dy != 0.0 else math.inf
    t_entry = t0
    # First cell: the origin's cell, or the cell where the ray enters the map.
    ix = min(max(int(math.floor(gx + t0 * dx)), 0), w - 1)
    iy = min(max(int(math.floor(gy + t0 * dy)), 0), h - 1)
    while True:
        if use_field:
            skip = dist[iy, ix]
            while skip >= _MIN_JUMP:
                t_entry += skip
                if t_entry > rmax or t_entry >= t1:
                    return math.inf
                ix = min(max(int(math.floor(gx + t_entry * dx)), 0), w - 1)
                iy = min(max(int(math.floor(gy + t_entry * dy)), 0), h - 1)
                skip = dist[iy, ix]
        if occ[iy, ix]:
            return t_entry
        # Ray parameter of the next vertical / horizontal cell boundary, from the origin so
        # that no error accumulates along the ray.
        if dx > 0.0:
            tmx = (ix + 1 - gx) * inv_dx
        elif dx < 0.0:
            tmx = (ix - gx) * inv_dx
        else:
            tmx = math.inf
        if dy > 0.0:
            tmy = (iy + 1 - gy) * inv_dy
        elif dy < 0.0:
            tmy = (iy - gy) * inv_dy
        else:
            tmy = math.inf
        if tmx < tmy:
            t_entry = max(t_entry, tmx)
            ix += sx
        elif tmy < tmx:
            t_entry = max(t_entry, tmy)
            iy += sy
        else:
            # The ray passes exactly through a cell corner: the two cells that share only
            # that corner count as touched, so a diagonal wall does not leak.
            t_entry = max(t_entry, tmx)
            if t_entry > rmax:
                return math.inf
            jx = ix + sx
            jy = iy + sy
            if 0 <= jx < w and occ[iy, jx]:
                return t_entry
            if 0 <= jy < h and occ[jy, ix]:
                return t_entry
            ix = jx
            iy = jy
        if t_entry > rmax:
            return math.inf
        if ix < 0 or ix >= w or iy < 0 or iy >= h:
            return math.inf


@njit(cache=True)
def _cast_rays_kernel(
    occ: NDArray[np.bool_],
    dist: NDArray[np.float32],
    gx: float,
    gy: float,
    angles: NDArray[np.float64],
    rmax_cells: float,
    resolution: float,
) -> NDArray[np.float64]:
    n = angles.shape[0]
    out = np.empty(n, dtype=np.float64)
    for i in range(n):
        t = _cast_one(occ, dist, gx, gy, math.cos(angles[i]), math.sin(angles[i]), rmax_cells)
        out[i] = t * resolution
    return out


def _as_origin(origin_xy: ArrayLike) -> tuple[float, float]:
    o = np.asarray(origin_xy, dtype=np.float64).reshape(-1)
    if o.shape != (2,):
        raise ValueError(f"origin_xy must have shape (2,), got {np.shape(origin_xy)}")
    if not np.all(np.isfinite(o)):
        raise ValueError(f"origin_xy must be finite, got {o.tolist()}")
    return float(o[0]), float(o[1])


_NO_FIELD = np.zeros((0, 0), dtype=np.float32)


def skip_field(occupied: NDArray[np.bool_]) -> NDArray[np.float32]:
    """(H, W) float32 free radius of each cell, in cells: the distance between the cell's
    square and the nearest occupied cell's square (``min |d| - 1`` per axis, clipped at 0),
    minus a small safety margin, rounded down and capped at H + W: the acceleration field
    for :func:`cast_rays` and :func:`simulate_scan`.

    Computed exactly as the centre-to-centre distance to the nearest cell of the occupied
    set dilated by its 8 neighbours: for an occupied cell offset by ``(dx, dy)``, the
    nearest dilated centre is offset by ``(max(|dx| - 1, 0), max(|dy| - 1, 0))``."""
    occ = np.asarray(occupied, dtype=bool)
    h, w = occ.shape
    dil = occ.copy()
    dil[1:, :] |= occ[:-1, :]
    dil[:-1, :] |= occ[1:, :]
    rows = dil.copy()
    dil[:, 1:] |= rows[:, :-1]
    dil[:, :-1] |= rows[:, 1:]
    d = distance_to_features(dil, resolution=1.0)
    d = np.clip(np.minimum(d, float(h + w)) - _FIELD_MARGIN, 0.0, None)
    f = d.astype(np.float32)
    over = f.astype(np.float64) > d
    f[over] = np.nextafter(f[over], np.float32(0.0))
    return f


def cast_rays(
    occupied: NDArray[np.bool_],
    geometry: GridGeometry,
    origin_xy: ArrayLike,
    angles_world: ArrayLike,
    range_max: float,
    *,
    distance_cells: NDArray[np.float32] | None = None,
) -> NDArray[np.float64]:
    """Cast rays through an occupancy grid with an exact cell traversal.

    ``distance_cells`` (optional, (H, W) float32 from :func:`skip_field`) lets rays jump
    through open space; the ranges are the same, several times faster in open maps.

    Args:
        occupied: (H, W) bool, True = blocks the beam; ``occupied[iy, ix]``, row 0 at origin.
        geometry: placement of the grid (its ``height, width`` must equal ``occupied.shape``).
        origin_xy: (2,) ray origin in world metres (may lie outside the map).
        angles_world: (N,) ray directions in world radians.
        range_max: largest distance to report, m (> 0; ``inf`` allowed).

    Returns:
        (N,) float64 distances in metres from the origin to the boundary of the first occupied
        cell along each ray (a ray through a cell corner also hits the two cells sharing only
        that corner), ``inf`` when none is hit within ``range_max``, ``0.0`` when the origin
        is in an occupied cell, ``nan`` for a non-finite angle. Cells outside the map are free.
    """
    occ = np.ascontiguousarray(occupied, dtype=np.bool_)
    if occ.shape != (geometry.height, geometry.width):
        raise ValueError(
            f"occupied has shape {occ.shape}, geometry expects "
            f"({geometry.height}, {geometry.width})"
        )
    rmax = float(range_max)
    if math.isnan(rmax) or rmax <= 0:
        raise ValueError(f"range_max must be > 0, got {range_max!r}")
    ox, oy = _as_origin(origin_xy)
    ang = np.ascontiguousarray(angles_world, dtype=np.float64).reshape(-1)
    res = float(geometry.resolution)
    gx = (ox - geometry.origin_x) / res
    gy = (oy - geometry.origin_y) / res
    dist = _NO_FIELD if distance_cells is None else distance_cells
    if dist.shape[0] and dist.shape != occ.shape:
        raise ValueError(f"distance_cells has shape {dist.shape}, expected {occ.shape}")
    out: NDArray[np.float64] = _cast_rays_kernel(occ, dist, gx, gy, ang, rmax / res, res)
    return out


def ray_disc_intersections(
    origin_xy: ArrayLike,
    angles_world: ArrayLike,
    centres: ArrayLike,
    radii: ArrayLike,
) -> NDArray[np.float64]:
    """Nearest intersection of each ray with any of a set of discs.

    Args:
        origin_xy: (2,) ray origin, m.
        angles_world: (N,) ray directions, rad.
        centres: (K, 2) disc centres, m.
        radii: (K,) disc radii, m.

    Returns:
        (N,) float64 distance (m) to the nearest disc boundary ahead of the origin (a tangent
        ray counts as a hit), ``inf`` if no disc is hit, and ``0.0`` for every ray when the
        origin lies inside or on a disc.
    """
    ox, oy = _as_origin(origin_xy)
    ang = np.asarray(angles_world, dtype=np.float64).reshape(-1)
    c = np.asarray(centres, dtype=np.float64).reshape(-1, 2)
    r = np.asarray(radii, dtype=np.float64).reshape(-1)
    if r.shape[0] != c.shape[0]:
        raise ValueError(f"got {c.shape[0]} disc centres but {r.shape[0]} radii")
    if c.shape[0] == 0:
        return np.full(ang.shape[0], np.inf)
    out: NDArray[np.float64] = _ray_disc_kernel(
        ox, oy, np.ascontiguousarray(ang), c[:, 0].copy(), c[:, 1].copy(), np.ascontiguousarray(r)
    )
    return out


@njit(cache=True)
def _ray_disc_kernel(
    ox: float,
    oy: float,
    angles: NDArray[np.float64],
    cx: NDArray[np.float64],
    cy: NDArray[np.float64],
    radii: NDArray[np.float64],
) -> NDArray[np.float64]:
    n = angles.shape[0]
    k = cx.shape[0]
    out = np.full(n, np.inf)
    fx = ox - cx  # (K,) origin relative to each centre
    fy = oy - cy
    cc = fx * fx + fy * fy - radii * radii  # (K,) > 0 when the origin is outside the disc
    for j in range(k):
        if cc[j] <= 0.0:
            out[:] = 0.0
            return out
    for i in range(n):
        ux = math.cos(angles[i])
        uy = math.sin(angles[i])
        best = math.inf
        for j in range(k):
            b = ux * fx[j] + uy * fy[j]
            if not b < 0.0:  # centre not ahead (or NaN direction)
                continue
            disc = b * b - cc[j]
            if not disc >= 0.0:  # ray misses the disc
                continue
            # smaller root of t^2 + 2 b t + cc = 0, in cancellation-free form
            t = cc[j] / (math.sqrt(disc) - b)
            if t < best:
                best = t
        out[i] = best
    return out


@njit(cache=True)
def _scan_kernel(
    occ: NDArray[np.bool_],
    dist: NDArray[np.float32],
    segs: NDArray[np.float64],
    tile_ptr: NDArray[np.int64],
    tile: int,
    gx: float,
    gy: float,
    cos_rel: NDArray[np.float64],
    sin_rel: NDArray[np.float64],
    theta: float,
    angle_min: float,
    inc: float,
    full: bool,
    rmax_cells: float,
    resolution: float,
    ox: float,
    oy: float,
    discs: NDArray[np.float64],
    rnd: NDArray[np.float64],
    noise_std: float,
    range_min: float,
    range_max: float,
    dropout: float,
) -> NDArray[np.float64]:
    """One whole scan in one compiled call: the grid distance of every beam (wall segments
    with ``tile > 0``, else the cell walk :func:`_cast_one` over ``dist``), the nearest disc
    (``discs`` (K, 3): x, y, radius in m; as :func:`_ray_disc_kernel`), then the noise
    (``rnd[:N]``, added to finite ranges), dropout (``rnd[N:2N]``: NaN below ``dropout``)
    and REP 117 (> ``range_max``: +inf, < ``range_min``: -inf). Beam
    directions are the sensor heading ``theta`` rotated by each beam's precomputed
    ``(cos_rel, sin_rel)``."""
    n = cos_rel.shape[0]
    ct = math.cos(theta)
    st = math.sin(theta)
    ux = np.empty(n)
    uy = np.empty(n)
    for i in range(n):
        ux[i] = ct * cos_rel[i] - st * sin_rel[i]
        uy[i] = st * cos_rel[i] + ct * sin_rel[i]
    out = np.empty(n, dtype=np.float64)
    if tile > 0:
        _scan_walls(
            occ, segs, tile_ptr, tile, gx, gy, ux, uy, theta, angle_min, inc, full,
            rmax_cells, out,
        )  # fmt: skip
    else:
        for i in range(n):
            out[i] = _cast_one(occ, dist, gx, gy, ux[i], uy[i], rmax_cells)
    k = discs.shape[0]
    inside = False
    for j in range(k):
        fx = ox - discs[j, 0]
        fy = oy - discs[j, 1]
        if fx * fx + fy * fy - discs[j, 2] * discs[j, 2] <= 0.0:
            inside = True
    use_noise = rnd.shape[0] >= n
    use_drop = rnd.shape[0] >= 2 * n
    for i in range(n):
        r = out[i] * resolution
        if inside:
            r = 0.0
        else:
            for j in range(k):
                fx = ox - discs[j, 0]
                fy = oy - discs[j, 1]
                b = ux[i] * fx + uy[i] * fy
                if not b < 0.0:
                    continue
                cc = fx * fx + fy * fy - discs[j, 2] * discs[j, 2]
                disc = b * b - cc
                if not disc >= 0.0:
                    continue
                t = cc / (math.sqrt(disc) - b)
                if t < r:
                    r = t
        if use_drop and rnd[n + i] < dropout:
            out[i] = math.nan
            continue
        if use_noise and math.isfinite(r):
            r += noise_std * rnd[i]
        if r > range_max:
            r = math.inf
        elif r < range_min:
            r = -math.inf
        out[i] = r
    return out


_NO_DISCS = np.zeros((0, 3), dtype=np.float64)
_NO_SEGS = np.zeros((0, 5), dtype=np.float64)
_NO_PTR = np.zeros(1, dtype=np.int64)


def simulate_scan(
    occupied: NDArray[np.bool_],
    geometry: GridGeometry,
    pose: Pose2D,
    config: LaserConfig,
    *,
    obstacles_xy: ArrayLike | None = None,
    obstacles_r: ArrayLike | None = None,
    rng: np.random.Generator | None = None,
    stamp: float = 0.0,
    distance_cells: NDArray[np.float32] | None = None,
    caster: RayCaster | None = None,
) -> LaserScan:
    """Simulate one scan of the static grid plus moving discs.

    The sensor sits at ``config.sensor_pose(pose)`` (the mounting offset on the robot); beam
    angles are relative to its forward axis. The true range of
    a beam is the nearer of the grid hit (:func:`cast_rays`) and the disc hit
    (:func:`ray_disc_intersections`). With an ``rng``, exactly N standard normal samples are
    drawn per call (whatever is hit, and even when ``noise_std`` is 0, so random streams stay
    aligned), scaled by ``noise_std`` and added to the finite ranges. The reading is then
    ``+inf`` if it exceeds ``range_max`` (or nothing was hit) and ``-inf`` if it is below
    ``range_min`` (REP 117). With ``config.dropout > 0`` another N uniform samples follow and
    a dropped beam reads NaN (no valid return). Without an ``rng`` the scan is noise-free.

    Args:
        occupied: (H, W) bool static obstacles, ``occupied[iy, ix]``.
        geometry: placement of the grid.
        pose: robot pose (m, m, rad).
        config: scanner model.
        obstacles_xy: (K, 2) disc centres, m, or None.
        obstacles_r: (K,) disc radii, m; required with ``obstacles_xy``.
        rng: source of the range noise, or None for none.
        stamp: simulated time stored in the scan, s.
        distance_cells: the free-radius field of ``occupied`` (:func:`skip_field`) for the
            cell walk, or None.
        caster: ``occupied`` prepared once (:class:`RayCaster`): beams are intersected
            with its wall segments instead of walking cells, several times faster; the
            ranges are the same within float rounding. Its occupancy is used.
    """
    sensor = config.sensor_pose(pose)
    ox = sensor.x
    oy = sensor.y
    if not (math.isfinite(ox) and math.isfinite(oy) and math.isfinite(sensor.theta)):
        raise ValueError(f"pose must be finite, got {pose}")
    occ = occupied
    if caster is not None:
        occ = caster.occupied
    elif occ.dtype != np.bool_ or not occ.flags.c_contiguous:
        occ = np.ascontiguousarray(occ, dtype=np.bool_)
    if occ.shape != (geometry.height, geometry.width):
        raise ValueError(
            f"occupied has shape {occ.shape}, geometry expects "
            f"({geometry.height}, {geometry.width})"
        )
    dist = _NO_FIELD if distance_cells is None else distance_cells
    if dist.shape[0] and dist.shape != occ.shape:
        raise ValueError(f"distance_cells has shape {dist.shape}, expected {occ.shape}")
    discs = _NO_DISCS
    if obstacles_xy is not None:
        if obstacles_r is None:
            raise ValueError("obstacles_r is required when obstacles_xy is given")
        cr = np.asarray(obstacles_r, dtype=np.float64).reshape(-1)
        if cr.shape[0]:
            cxy = np.asarray(obstacles_xy, dtype=np.float64).reshape(-1, 2)
            if cr.shape[0] != cxy.shape[0]:
                raise ValueError(f"got {cxy.shape[0]} disc centres but {cr.shape[0]} radii")
            discs = np.empty((cr.shape[0], 3))
            discs[:, :2] = cxy
            discs[:, 2] = cr
    elif obstacles_r is not None:
        raise ValueError("obstacles_xy is required when obstacles_r is given")
    k = config._consts
    n = config.num_beams
    if rng is None:
        rnd = _NO_NOISE
    elif config.dropout > 0.0:
        rnd = np.concatenate([rng.standard_normal(n), rng.random(n)])
    else:
        rnd = rng.standard_normal(n)
    res = float(geometry.resolution)
    if caster is not None and k.inc > 0.0:
        segs, ptr, tile = caster.segments, caster.tile_ptr, caster.TILE
    else:
        segs, ptr, tile = _NO_SEGS, _NO_PTR, 0
    ranges = _scan_kernel(
        occ,
        dist,
        segs,
        ptr,
        tile,
        (ox - geometry.origin_x) / res,
        (oy - geometry.origin_y) / res,
        k.cos_rel,
        k.sin_rel,
        sensor.theta,
        config.angle_min,
        k.inc,
        k.full,
        float(config.range_max) / res,
        res,
        ox,
        oy,
        discs,
        rnd,
        float(config.noise_std),
        float(config.range_min),
        float(config.range_max),
        float(config.dropout),
    )
    return LaserScan(
        angle_min=config.angle_min,
        angle_max=k.angle_max_beam,
        angle_increment=k.inc,
        range_min=config.range_min,
        range_max=config.range_max,
        ranges=ranges,
        stamp=float(stamp),
    )


# ---------------------------------------------------------------- wall-segment ray caster


@njit(cache=True)
def _wall_segments(occ: NDArray[np.bool_]) -> NDArray[np.float64]:
    """(S, 5) exposed cell edges of ``occ`` merged into maximal runs, in cells:
    ``axis`` (0: a vertical edge at x = c, 1: a horizontal edge at y = c), ``c``, ``lo``,
    ``hi`` (the run's extent along the other axis) and ``facing`` (+1: the occupied side is
    the positive side, so only rays moving in +axis direction enter through it; -1: the
    negative side). Cells outside the map are free, so occupied border cells have edges on
    the map border."""
    h, w = occ.shape
    cap = 64
    out = np.empty((cap, 5), dtype=np.float64)
    n = 0
    for axis in range(2):
        lines = w + 1 if axis == 0 else h + 1
        along = h if axis == 0 else w
        for c in range(lines):
            run_start = -1
            run_face = 0
            for k in range(along + 1):
                face = 0
                if k < along:
                    if axis == 0:
                        neg = occ[k, c - 1] if c >= 1 else False
                        pos = occ[k, c] if c < w else False
                    else:
                        neg = occ[c - 1, k] if c >= 1 else False
                        pos = occ[c, k] if c < h else False
                    if pos and not neg:
                        face = 1
                    elif neg and not pos:
                        face = -1
                if face != run_face:
                    if run_face != 0:
                        if n == cap:
                            bigger = np.empty((cap * 2, 5), dtype=np.float64)
                            bigger[:n] = out[:n]
                            out = bigger
                            cap *= 2
                        out[n, 0] = axis
                        out[n, 1] = c
                        out[n, 2] = run_start
                        out[n, 3] = k
                        out[n, 4] = run_face
                        n += 1
                    run_start = k
                    run_face = face
    return out[:n].copy()


@njit(cache=True)
def _bucket_segments(
    segs: NDArray[np.float64], h: int, w: int, tile: int
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The segments cut at every multiple of ``tile`` along their length and sorted by the
    ``tile`` x ``tile`` block that holds them (block ``(c // tile, lo // tile)`` in the
    segment's own axes): ``(pieces, ptr)``, block ``b = by * tw + bx``'s pieces
    ``pieces[ptr[b]:ptr[b + 1]]`` with ``tw = ceil(w / tile) + 1``. Every piece is in
    exactly one block, and a piece within distance r of a point lies in a block of the
    point's [x - r, x + r] x [y - r, y + r] box."""
    tw = (w + tile - 1) // tile + 1
    th = (h + tile - 1) // tile + 1
    nb = tw * th
    m = 0
    for s in range(segs.shape[0]):
        lo = int(segs[s, 2])
        hi = int(segs[s, 3])
        m += (hi - 1) // tile - lo // tile + 1
    pieces = np.empty((m, 5), dtype=np.float64)
    block = np.empty(m, dtype=np.int64)
    j = 0
    for s in range(segs.shape[0]):
        c = int(segs[s, 1])
        lo = int(segs[s, 2])
        hi = int(segs[s, 3])
        k = lo
        while k < hi:
            e = min((k // tile + 1) * tile, hi)
            pieces[j, 0] = segs[s, 0]
            pieces[j, 1] = c
            pieces[j, 2] = k
            pieces[j, 3] = e
            pieces[j, 4] = segs[s, 4]
            if segs[s, 0] == 0.0:
                block[j] = (k // tile) * tw + c // tile
            else:
                block[j] = (c // tile) * tw + k // tile
            j += 1
            k = e
    order = np.argsort(block, kind="mergesort")
    ptr = np.zeros(nb + 1, dtype=np.int64)
    for q in range(m):
        ptr[block[q] + 1] += 1
    for q in range(nb):
        ptr[q + 1] += ptr[q]
    return pieces[order].copy(), ptr


class RayCaster:
    """The static map prepared for fast scans (build once per map, reuse for every scan).

    Holds the occupancy, its exposed cell edges merged into wall segments (a house map has
    about a hundred), the segments bucketed in 32 x 32-cell tiles, and the free-radius field
    (:func:`skip_field`). A scan then intersects each beam with the few front-facing wall
    segments within ``range_max`` whose angular extent covers it (one compiled call per
    scan), instead of walking the cells; the distance along a beam to a vertical wall at
    ``x = c`` is ``(c - gx) / dx``, the same formula (and bits) the cell walk uses when it
    enters that cell, so the ranges equal :func:`cast_rays`'s within float rounding at
    cell corners (a beam within 1e-9 cells of a wall's end counts as a hit there; the walk
    counts it only through the exact corner).

    Args:
        occupied: (H, W) bool, True = blocks the beam; ``occupied[iy, ix]``.

    Example::

        caster = RayCaster(grid.occupied_mask())
        scan = simulate_scan(grid.occupied_mask(), grid.geometry, Pose2D(1.0, 2.0, 0.0),
                             LaserConfig(), caster=caster)
    """

    TILE = 32

    def __init__(self, occupied: NDArray[np.bool_]) -> None:
        occ = np.ascontiguousarray(occupied, dtype=np.bool_)
        if occ.ndim != 2:
            raise ValueError(f"occupied must be 2-D, got shape {occ.shape}")
        self.occupied = occ
        self.segments, self.tile_ptr = _bucket_segments(
            _wall_segments(occ), occ.shape[0], occ.shape[1], self.TILE
        )

    @property
    def shape(self) -> tuple[int, int]:
        h, w = self.occupied.shape
        return int(h), int(w)


#: A beam within this many cells of a wall segment's end counts as hitting it (so rounding
#: at a corner can never let a beam leak between two diagonal cells).
_END_EPS = 1e-9


@njit(cache=True)
def _scan_walls(
    occ: NDArray[np.bool_],
    segs: NDArray[np.float64],
    tile_ptr: NDArray[np.int64],
    tile: int,
    gx: float,
    gy: float,
    ux: NDArray[np.float64],
    uy: NDArray[np.float64],
    heading: float,
    angle_min: float,
    inc: float,
    full: bool,
    rmax_cells: float,
    best: NDArray[np.float64],
) -> None:
    """Fill ``best`` (N,) with each beam's grid distance (cells) to the nearest wall, ``inf``
    beyond ``rmax_cells``; ``(ux, uy)`` are the (N,) world beam directions, the beams at
    ``heading + angle_min + i * inc``."""
    h, w = occ.shape
    n = ux.shape[0]
    best[:] = np.inf
    fx = math.floor(gx)
    fy = math.floor(gy)
    if 0.0 <= fx < w and 0.0 <= fy < h and occ[int(fy), int(fx)]:
        best[:] = 0.0
        return
    tw = (w + tile - 1) // tile + 1
    th = (h + tile - 1) // tile + 1
    bx0 = max(int(math.floor((gx - rmax_cells) / tile)), 0)
    bx1 = min(int(math.floor((gx + rmax_cells) / tile)), tw - 1)
    by0 = max(int(math.floor((gy - rmax_cells) / tile)), 0)
    by1 = min(int(math.floor((gy + rmax_cells) / tile)), th - 1)
    r2 = rmax_cells * rmax_cells
    for by in range(by0, by1 + 1):
        for bx in range(bx0, bx1 + 1):
            b = by * tw + bx
            for s in range(tile_ptr[b], tile_ptr[b + 1]):
                axis = segs[s, 0]
                c = segs[s, 1]
                lo = segs[s, 2]
                hi = segs[s, 3]
                face = segs[s, 4]
                if axis == 0.0:
                    oc = gx
                    oa = gy
                else:
                    oc = gy
                    oa = gx
                # front-facing: the origin is on the free side of the wall's line
                if face * (c - oc) <= 0.0:
                    continue
                da = max(lo - oa, 0.0, oa - hi)
                if (c - oc) * (c - oc) + da * da > r2:
                    continue
                # candidate beams: directions between the segment's two ends, +-1 beam
                if axis == 0.0:
                    a0 = math.atan2(lo - gy, c - gx)
                    a1 = math.atan2(hi - gy, c - gx)
                else:
                    a0 = math.atan2(c - gy, lo - gx)
                    a1 = math.atan2(c - gy, hi - gx)
                span = a1 - a0
                if span > math.pi:
                    span -= _TWO_PI
                elif span < -math.pi:
                    span += _TWO_PI
                if span < 0.0:
                    a0 = a1
                    span = -span
                rel = (a0 - heading - angle_min) % _TWO_PI
                for wrap in range(1 if full else 2):
                    start = rel - wrap * _TWO_PI
                    k0 = int(math.floor(start / inc)) - 1
                    k1 = int(math.ceil((start + span) / inc)) + 1
                    if not full:
                        k0 = max(k0, 0)
                        k1 = min(k1, n - 1)
                    for k in range(k0, k1 + 1):
                        i = k % n
                        if axis == 0.0:
                            d = ux[i]
                            e = uy[i]
                        else:
                            d = uy[i]
                            e = ux[i]
                        if face * d <= 0.0:
                            continue
                        # the cell walk's formula for entering across this boundary
                        t = (c - oc) * (1.0 / d)
                        if not t < best[i]:
                            continue
                        a = oa + t * e
                        if lo - _END_EPS <= a <= hi + _END_EPS:
                            best[i] = t
    for i in range(n):
        if best[i] > rmax_cells:
            best[i] = math.inf

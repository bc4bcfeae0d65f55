"""Simulated 2-D laser scanner with sensor_msgs/LaserScan semantics.

Rays are cast through the static occupancy grid with an exact grid traversal
(Amanatides & Woo, "A Fast Voxel Traversal Algorithm for Ray Tracing", 1987) and against moving
discs analytically; the nearer hit wins. Range conventions follow REP 117: a beam that sees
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

    def sensor_pose(self, pose: Pose2D) -> Pose2D:
        """The sensor's pose in the world (m, m, rad) when the robot is at ``pose``: the
        mounting offset ``(offset_x, offset_y, offset_yaw)`` composed onto ``pose``."""
        if self.offset_x == 0.0 and self.offset_y == 0.0 and self.offset_yaw == 0.0:
            return pose
        c = math.cos(pose.theta)
        s = math.sin(pose.theta)
        return Pose2D(
            pose.x + c * self.offset_x - s * self.offset_y,
            pose.y + s * self.offset_x + c * self.offset_y,
            pose.theta + self.offset_yaw,
        )


#: Sphere-tracing safety margin in cells: a point's cell centre is at least ``d`` from every
#: occupied cell centre, so the point is at least ``d - sqrt(2)`` from every occupied square.
_SKIP_MARGIN = 1.5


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

    ``dist`` is either empty or (H, W): each cell centre's distance in cells to the nearest
    occupied cell centre. With it, the ray first jumps through open space by that distance
    minus a safety margin (sphere tracing), which never skips a cell the ray touches, and
    then walks the last cells exactly; the result is identical to the plain walk."""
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
    if dist.shape[0] == h and dist.shape[1] == w:
        while True:
            cx = min(max(int(math.floor(gx + t0 * dx)), 0), w - 1)
            cy = min(max(int(math.floor(gy + t0 * dy)), 0), h - 1)
            skip = dist[cy, cx] - _SKIP_MARGIN
            if skip < 1.0:
                break
            t0 += skip
            if t0 > rmax or t0 >= t1:
                return math.inf
    # First cell: the origin's cell, or the cell where the ray enters the map.
    ix = min(max(int(math.floor(gx + t0 * dx)), 0), w - 1)
    iy = min(max(int(math.floor(gy + t0 * dy)), 0), h - 1)
    sx = 1 if dx > 0.0 else -1
    sy = 1 if dy > 0.0 else -1
    inv_dx = 1.0 / dx if dx != 0.0 else math.inf
    inv_dy = 1.0 / dy if dy != 0.0 else math.inf
    t_entry = t0
    while True:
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
    """(H, W) float32 distance in cells from each cell centre to the nearest occupied centre
    (``inf``-free: capped at H + W), the acceleration field for :func:`cast_rays`."""
    occ = np.asarray(occupied, dtype=bool)
    d = distance_to_features(occ, resolution=1.0)
    return np.minimum(d, float(occ.shape[0] + occ.shape[1])).astype(np.float32)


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
def _finish_ranges(
    ranges: NDArray[np.float64],
    noise: NDArray[np.float64],
    noise_std: float,
    range_min: float,
    range_max: float,
    drop: NDArray[np.float64],
    dropout: float,
) -> NDArray[np.float64]:
    """Add noise to finite ranges, then map > range_max to +inf and < range_min to -inf; a
    beam whose ``drop`` sample is below ``dropout`` reads NaN."""
    n = ranges.shape[0]
    use_noise = noise.shape[0] == n
    use_drop = drop.shape[0] == n
    out = np.empty(n, dtype=np.float64)
    for i in range(n):
        if use_drop and drop[i] < dropout:
            out[i] = math.nan
            continue
        r = ranges[i]
        if use_noise and math.isfinite(r):
            r += noise_std * noise[i]
        if r > range_max:
            r = math.inf
        elif r < range_min:
            r = -math.inf
        out[i] = r
    return out


@functools.lru_cache(maxsize=64)
def _relative_angles(config: LaserConfig) -> NDArray[np.float64]:
    a = config.angles()
    a.setflags(write=False)
    return a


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

    Returns:
        The :class:`LaserScan` (N = ``config.num_beams`` ranges).
    """
    sensor = config.sensor_pose(pose)
    origin = (sensor.x, sensor.y)
    if not (math.isfinite(origin[0]) and math.isfinite(origin[1])):
        raise ValueError(f"pose must be finite, got {pose}")
    ang = sensor.theta + _relative_angles(config)
    occ = occupied
    if occ.dtype != np.bool_ or not occ.flags.c_contiguous:
        occ = np.ascontiguousarray(occ, dtype=np.bool_)
    if occ.shape != (geometry.height, geometry.width):
        raise ValueError(
            f"occupied has shape {occ.shape}, geometry expects "
            f"({geometry.height}, {geometry.width})"
        )
    dist = _NO_FIELD if distance_cells is None else distance_cells
    if dist.shape[0] and dist.shape != occ.shape:
        raise ValueError(f"distance_cells has shape {dist.shape}, expected {occ.shape}")
    res = float(geometry.resolution)
    ranges = _cast_rays_kernel(
        occ,
        dist,
        (origin[0] - geometry.origin_x) / res,
        (origin[1] - geometry.origin_y) / res,
        ang,
        float(config.range_max) / res,
        res,
    )
    if obstacles_xy is not None:
        if obstacles_r is None:
            raise ValueError("obstacles_r is required when obstacles_xy is given")
        if np.size(obstacles_r):
            ranges = np.minimum(
                ranges, ray_disc_intersections(origin, ang, obstacles_xy, obstacles_r)
            )
    elif obstacles_r is not None:
        raise ValueError("obstacles_xy is required when obstacles_r is given")
    noise = rng.standard_normal(config.num_beams) if rng is not None else _NO_NOISE
    drop = rng.random(config.num_beams) if rng is not None and config.dropout > 0.0 else _NO_NOISE
    ranges = _finish_ranges(
        ranges,
        noise,
        float(config.noise_std),
        float(config.range_min),
        float(config.range_max),
        drop,
        float(config.dropout),
    )
    inc = config.angle_increment
    return LaserScan(
        angle_min=config.angle_min,
        angle_max=config.angle_min + (config.num_beams - 1) * inc,
        angle_increment=inc,
        range_min=config.range_min,
        range_max=config.range_max,
        ranges=ranges,
        stamp=float(stamp),
    )

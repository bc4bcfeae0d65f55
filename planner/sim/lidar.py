"""Simulated 2-D laser scanner with sensor_msgs/LaserScan semantics.

Rays are cast through the static occupancy grid and against moving discs analytically; the
nearer hit wins. Two grid paths, one module each: :mod:`planner.sim.cell_walk`, the reference
exact grid traversal (Amanatides & Woo 1987; :func:`cast_rays`), and
:mod:`planner.sim.ray_caster`, the fast path the simulators use (:class:`RayCaster`: wall
segments built once per map, one compiled call per scan, the same hits as the walk, tested
on random maps and poses, at about 3x the speed). Both are re-exported here.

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
from numpy.typing import ArrayLike, NDArray

from planner.errors import ParameterError
from planner.kernels import njit
from planner.sim.cell_walk import (
    _NO_FIELD,
    _cast_one,
    cast_rays,
    ray_disc_intersections,
    skip_field,
)
from planner.sim.ray_caster import RayCaster, _scan_walls
from planner.types import LaserScan, Pose2D, _hits_world, beam_directions
from planner.world.grid import GridGeometry

__all__ = [
    "LaserConfig",
    "RayCaster",
    "cast_rays",
    "ray_disc_intersections",
    "PreparedLaser",
    "simulate_scan",
    "simulate_scan_hits",
    "skip_field",
]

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
        a.setflags(write=False)
        inc = self.angle_increment
        # the beam directions every hit is computed along (LaserScan.points_world's too)
        c, s = beam_directions(float(self.angle_min), float(inc), int(self.num_beams))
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
    scan, _ = _simulate(
        occupied, geometry, pose, config, obstacles_xy, obstacles_r, rng, stamp,
        distance_cells, caster, False,
    )  # fmt: skip
    return scan


def simulate_scan_hits(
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
) -> tuple[LaserScan, NDArray[np.float64]]:
    """:func:`simulate_scan` (the same arguments, the same scan and random draws) and its
    valid hits in the world, ``scan.points_world(config.sensor_pose(pose))`` (M, 2), m, in
    beam order, from the same compiled call (the simulator's laser: one call per step)."""
    scan, hits = _simulate(
        occupied, geometry, pose, config, obstacles_xy, obstacles_r, rng, stamp,
        distance_cells, caster, True,
    )  # fmt: skip
    assert hits is not None
    return scan, hits


def _simulate(
    occupied: NDArray[np.bool_],
    geometry: GridGeometry,
    pose: Pose2D,
    config: LaserConfig,
    obstacles_xy: ArrayLike | None,
    obstacles_r: ArrayLike | None,
    rng: np.random.Generator | None,
    stamp: float,
    distance_cells: NDArray[np.float32] | None,
    caster: RayCaster | None,
    with_hits: bool,
) -> tuple[LaserScan, NDArray[np.float64] | None]:
    """:func:`simulate_scan`, and with ``with_hits`` its hits in the world."""
    sensor = config.sensor_pose(pose)
    if not (math.isfinite(sensor.x) and math.isfinite(sensor.y) and math.isfinite(sensor.theta)):
        raise ValueError(f"pose must be finite, got {pose}")  # checked first, as it always was
    laser = PreparedLaser(occupied, geometry, config, distance_cells=distance_cells, caster=caster)
    return laser.scan(
        pose,
        obstacles_xy=obstacles_xy,
        obstacles_r=obstacles_r,
        rng=rng,
        stamp=stamp,
        with_hits=with_hits,
    )


class PreparedLaser:
    """A laser model on one static map, checked and packed once for many scans (the
    simulator's laser: :func:`simulate_scan` prepares one per call).

    One scan at a time: the object keeps one noise buffer that a scan fills and its
    compiled call reads, so two threads must not scan with the same object at once (the
    simulator scans from its own thread only).

    Args:
        occupied, geometry, config, distance_cells, caster: as for :func:`simulate_scan`.

    Example::

        occ = grid.occupied_mask()
        laser = PreparedLaser(occ, grid.geometry, LaserConfig(), caster=RayCaster(occ))
        scan, hits = laser.scan(Pose2D(1.0, 2.0, 0.0), rng=np.random.default_rng(0))
    """

    def __init__(
        self,
        occupied: NDArray[np.bool_],
        geometry: GridGeometry,
        config: LaserConfig,
        *,
        distance_cells: NDArray[np.float32] | None = None,
        caster: RayCaster | None = None,
    ) -> None:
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
        k = config._consts
        res = float(geometry.resolution)
        if caster is not None and k.inc > 0.0:
            segs, ptr, tile = caster.segments, caster.tile_ptr, caster.TILE
        else:
            segs, ptr, tile = _NO_SEGS, _NO_PTR, 0
        #: what it was prepared from (a caller may check it is still the same)
        self.source = (occupied, geometry, config, distance_cells, caster)
        self.config = config
        self._occ, self._dist, self._segs, self._ptr = occ, dist, segs, ptr
        self._k = k
        self._origin = (geometry.origin_x, geometry.origin_y)
        self._res = res
        n = int(config.num_beams)
        self._rnd = np.empty(2 * n if config.dropout > 0.0 else n)
        self._consts = np.array(
            [
                float(tile), float(config.angle_min), float(k.inc), float(k.full),
                float(config.range_max) / res, res, float(config.noise_std),
                float(config.range_min), float(config.range_max), float(config.dropout),
            ],
            dtype=np.float64,
        )  # fmt: skip

    def scan(
        self,
        pose: Pose2D,
        *,
        obstacles_xy: ArrayLike | None = None,
        obstacles_r: ArrayLike | None = None,
        rng: np.random.Generator | None = None,
        stamp: float = 0.0,
        with_hits: bool = True,
    ) -> tuple[LaserScan, NDArray[np.float64] | None]:
        """One scan from the robot at ``pose`` (see :func:`simulate_scan`'s arguments) and,
        with ``with_hits``, its valid hits in the world (M, 2), m, in beam order: what
        ``scan.points_world(config.sensor_pose(pose))`` gives, from the same compiled call
        (None without)."""
        config = self.config
        sensor = config.sensor_pose(pose)
        ox = sensor.x
        oy = sensor.y
        if not (math.isfinite(ox) and math.isfinite(oy) and math.isfinite(sensor.theta)):
            raise ValueError(f"pose must be finite, got {pose}")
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
        k = self._k
        n = config.num_beams
        if rng is None:
            rnd = _NO_NOISE
        else:
            # drawn into one buffer, the same object each scan (the kernel only reads it
            # during the call): the noise, then with dropout the uniforms, as before
            rnd = self._rnd
            if config.dropout > 0.0:
                rng.standard_normal(out=rnd[:n])
                rng.random(out=rnd[n:])
            else:
                rng.standard_normal(out=rnd)
        res = self._res
        ranges, hits = _scan_packed(
            self._occ, self._dist, self._segs, self._ptr, k.cos_rel, k.sin_rel, self._consts,
            (ox - self._origin[0]) / res, (oy - self._origin[1]) / res, sensor.theta, ox, oy,
            discs, rnd, bool(with_hits),
        )  # fmt: skip
        # the kernel's ranges are a new array: the scan takes it without a copy
        scan = LaserScan._of_new_ranges(
            config.angle_min,
            k.angle_max_beam,
            k.inc,
            config.range_min,
            config.range_max,
            ranges,
            float(stamp),
        )
        return scan, (hits if with_hits else None)


@njit(cache=True)
def _scan_packed(
    occ: NDArray[np.bool_],
    dist: NDArray[np.float32],
    segs: NDArray[np.float64],
    tile_ptr: NDArray[np.int64],
    cos_rel: NDArray[np.float64],
    sin_rel: NDArray[np.float64],
    consts: NDArray[np.float64],
    gx: float,
    gy: float,
    theta: float,
    ox: float,
    oy: float,
    discs: NDArray[np.float64],
    rnd: NDArray[np.float64],
    with_hits: bool,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`_scan_kernel` with the model's numbers in ``consts`` (``tile, angle_min, inc,
    full, rmax_cells, resolution, noise_std, range_min, range_max, dropout``; see
    :class:`PreparedLaser`), then with ``with_hits`` its valid hits (M, 2) in the world from
    the sensor at ``(ox, oy)``, as :meth:`LaserScan.points_world` computes them (else an
    empty (0, 2))."""
    c = consts
    angle_min = c[1]
    inc = c[2]
    range_min = c[7]
    range_max = c[8]
    ranges = _scan_kernel(
        occ, dist, segs, tile_ptr, int(c[0]), gx, gy, cos_rel, sin_rel, theta, angle_min, inc,
        c[3] != 0.0, c[4], c[5], ox, oy, discs, rnd, c[6], range_min, range_max, c[9],
    )  # fmt: skip
    if with_hits:
        return ranges, _hits_world(ranges, cos_rel, sin_rel, theta, range_min, range_max, ox, oy)
    return ranges, np.zeros((0, 2))

"""The shared vocabulary of the stack: poses, twists and laser scans (SI units, radians).

``Pose2D`` and ``Twist2D`` are the planar pose and the body-frame velocity command,
``LaserScan`` one scan laid out like sensor_msgs/LaserScan (REP 117 ranges); ``wrap_angle``
wraps angles to ``(-pi, pi]``; :func:`frozen_of` makes a frozen dataclass's instance on a
hot path. Every layer may import this module; it imports nothing of the
project but ``numpy`` and numba.

Example::

    pose = Pose2D(1.0, 2.0, wrap_angle(7.0))
    scan = LaserScan(-math.pi, math.pi, math.pi / 2, 0.1, 3.5, np.full(4, np.inf), stamp=0.0)
    assert scan.points_world(pose).shape == (0, 2)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, TypeVar, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner.kernels import njit

_TWO_PI = 2.0 * math.pi
_T = TypeVar("_T")


def frozen_of(cls: type[_T], **fields: Any) -> _T:
    """An instance of the frozen dataclass ``cls`` holding ``fields`` (every field, by
    name), made without its generated ``__init__``, which sets each field through
    ``object.__setattr__`` (about 0.15 us a field): for the objects the control loop makes
    every step. Only for dataclasses without ``__post_init__``, slots or field converters;
    the result equals ``cls(**fields)``."""
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj


def as_points(points: ArrayLike) -> NDArray[np.float64]:
    """``points`` as a C-contiguous (M, 2) float64 array: the array itself when it already
    is one (the same object, so a compiled kernel's argument check sees it again), else a
    converted copy or view."""
    if (
        type(points) is np.ndarray
        and points.ndim == 2
        and points.shape[1] == 2
        and points.dtype == np.float64
        and points.flags.c_contiguous
    ):
        return points
    return np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)


@overload
def wrap_angle(a: float) -> float: ...


@overload
def wrap_angle(a: NDArray[np.float64]) -> NDArray[np.float64]: ...


def wrap_angle(a: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
    """Wrap angles (radians) to ``(-pi, pi]``.

    Args:
        a: a float or an array of any shape (radians).

    Returns:
        A float for a scalar input (Python or NumPy scalar), otherwise a float64 array of the
        same shape. ``pi`` stays ``pi`` and ``-pi`` becomes ``pi``.
    """
    if isinstance(a, float | int) or np.ndim(a) == 0:
        x = float(a)
        if not math.isfinite(x):
            return math.nan
        r = math.pi - (math.pi - x) % _TWO_PI
        return r + _TWO_PI if r <= -math.pi else r
    arr = np.asarray(a, dtype=np.float64)
    out = np.pi - np.mod(np.pi - arr, _TWO_PI)
    return np.where(out <= -np.pi, out + _TWO_PI, out)


@dataclass(frozen=True, init=False)
class Pose2D:
    """A planar pose: position ``(x, y)`` in metres and heading ``theta`` in radians."""

    x: float
    y: float
    theta: float

    def __init__(self, x: float, y: float, theta: float) -> None:
        # what the frozen dataclass's own __init__ sets, without its object.__setattr__
        # call per field (the control loop makes several poses a step)
        d = self.__dict__
        d["x"] = x
        d["y"] = y
        d["theta"] = theta

    def as_array(self) -> NDArray[np.float64]:
        """The pose as a (3,) float64 array ``[x, y, theta]``."""
        return np.array([self.x, self.y, self.theta], dtype=np.float64)


@dataclass(frozen=True, init=False)
class Twist2D:
    """A body-frame velocity command: forward speed ``v`` (m/s) and yaw rate ``w`` (rad/s)."""

    v: float = 0.0
    w: float = 0.0

    def __init__(self, v: float = 0.0, w: float = 0.0) -> None:
        d = self.__dict__  # as Pose2D's
        d["v"] = v
        d["w"] = w


@dataclass(frozen=True, eq=False)
class LaserScan:
    """One scan, laid out like sensor_msgs/LaserScan.

    Attributes:
        angle_min: angle of the first beam, rad, relative to the sensor's forward axis.
        angle_max: angle of the last beam, rad (``angle_min + (N-1) * angle_increment``).
        angle_increment: angle between consecutive beams, rad.
        range_min: smallest valid range, m.
        range_max: largest valid range, m.
        ranges: (N,) float64 read-only, m; ``+inf`` = nothing within range_max, ``-inf`` =
            closer than range_min.
        stamp: simulated time of the scan, s.
        frame_id: name of the sensor frame.
    """

    angle_min: float
    angle_max: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: NDArray[np.float64]
    stamp: float
    frame_id: str = "base_scan"

    def __post_init__(self) -> None:
        r = np.array(self.ranges, dtype=np.float64)
        if r.ndim != 1:
            raise ValueError(f"LaserScan.ranges must be 1-D, got shape {r.shape}")
        r.setflags(write=False)
        object.__setattr__(self, "ranges", r)

    @classmethod
    def _of_new_ranges(
        cls,
        angle_min: float,
        angle_max: float,
        angle_increment: float,
        range_min: float,
        range_max: float,
        ranges: NDArray[np.float64],
        stamp: float,
    ) -> LaserScan:
        """A scan around ``ranges``, a new (N,) float64 array that nobody else holds (a
        simulated scan's): made read-only in place instead of copied."""
        if ranges.dtype != np.float64 or ranges.ndim != 1:
            return cls(angle_min, angle_max, angle_increment, range_min, range_max, ranges, stamp)
        ranges.setflags(write=False)
        scan = object.__new__(cls)
        # the fields a frozen dataclass's __init__ would set, in one dict update
        scan.__dict__.update(
            angle_min=angle_min,
            angle_max=angle_max,
            angle_increment=angle_increment,
            range_min=range_min,
            range_max=range_max,
            ranges=ranges,
            stamp=stamp,
            frame_id="base_scan",
        )
        return scan

    def __len__(self) -> int:
        return int(self.ranges.shape[0])

    def angles(self) -> NDArray[np.float64]:
        """(N,) beam angles, rad, relative to the sensor's forward axis."""
        n = self.ranges.shape[0]
        return self.angle_min + np.arange(n, dtype=np.float64) * self.angle_increment

    def points_mask(self) -> NDArray[np.bool_]:
        """(N,) True for beams with a valid hit: finite, ``range_min <= r < range_max``."""
        r = self.ranges
        return np.isfinite(r) & (r >= self.range_min) & (r < self.range_max)

    def points_world(self, pose: Pose2D, *, offset_x: float = 0.0) -> NDArray[np.float64]:
        """(M, 2) world coordinates (m) of the valid hits, in beam order.

        Args:
            pose: pose of the robot when the scan was taken (m, m, rad).
            offset_x: forward offset of the sensor from the robot's origin, m (use the
                :attr:`LaserConfig.offset_x` the scan was simulated with; 0 when ``pose`` is
                the sensor's own pose).
        """
        sx = pose.x + offset_x * math.cos(pose.theta)
        sy = pose.y + offset_x * math.sin(pose.theta)
        cos_rel, sin_rel = beam_directions(
            float(self.angle_min), float(self.angle_increment), int(self.ranges.shape[0])
        )
        out: NDArray[np.float64] = _hits_world(
            self.ranges,
            cos_rel,
            sin_rel,
            float(pose.theta),
            float(self.range_min),
            float(self.range_max),
            sx,
            sy,
        )
        return out


#: :func:`beam_directions` of the last few beam layouts
_DIRECTIONS: dict[tuple[float, float, int], tuple[NDArray[np.float64], NDArray[np.float64]]] = {}


def beam_directions(
    angle_min: float, angle_increment: float, n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(cos, sin)`` (N,) of the beam angles ``angle_min + i angle_increment`` (rad), read-only
    and kept for the last few layouts: a hit is the sensor's position plus its range along
    the beam's direction rotated by the sensor's heading, the direction the simulated laser
    casts the beam along (:class:`planner.sim.lidar.LaserConfig`'s tables are these)."""
    key = (angle_min, angle_increment, n)
    table = _DIRECTIONS.get(key)
    if table is None:
        a = angle_min + np.arange(n, dtype=np.float64) * angle_increment
        c, s = np.cos(a), np.sin(a)
        c.setflags(write=False)
        s.setflags(write=False)
        if len(_DIRECTIONS) >= 8:
            _DIRECTIONS.pop(next(iter(_DIRECTIONS)))
        table = _DIRECTIONS[key] = (c, s)
    return table


@njit(cache=True)
def _hits_world(
    ranges: NDArray[np.float64],
    cos_rel: NDArray[np.float64],
    sin_rel: NDArray[np.float64],
    theta: float,
    rmin: float,
    rmax: float,
    sx: float,
    sy: float,
) -> NDArray[np.float64]:
    """The valid hits (M, 2) of ``ranges`` (N,) from the sensor at ``(sx, sy)`` heading
    ``theta``: each beam's direction ``(cos_rel, sin_rel)`` (N,) rotated by the heading, as
    the simulated laser casts it."""
    n = ranges.shape[0]
    ct = math.cos(theta)
    st = math.sin(theta)
    out = np.empty((n, 2), dtype=np.float64)
    m = 0
    for i in range(n):
        r = ranges[i]
        if math.isfinite(r) and r >= rmin and r < rmax:
            out[m, 0] = sx + r * (ct * cos_rel[i] - st * sin_rel[i])
            out[m, 1] = sy + r * (st * cos_rel[i] + ct * sin_rel[i])
            m += 1
    return out[:m].copy()

"""Dynamic obstacles: moving discs that are not part of the static map.

Each obstacle moves at a constant speed along a polyline of waypoints. Its position is a closed
form function of the simulated time (arc length ``speed * t`` along the polyline), so the
motion is deterministic and can be evaluated at any time in any order (seeking, replay).

* ``loop=True``: after the last waypoint the disc travels straight back to the first one and
  goes round again (a closed circuit of period ``perimeter / speed``).
* ``loop=False``: the disc turns round at each end of the open polyline and travels back along
  it (ping-pong, period ``2 * length / speed``).

A single waypoint, zero speed or a polyline of zero length gives a stationary obstacle at the
first waypoint. Units: metres, seconds, m/s.

Example::

    obs = DynamicObstacles([DynamicObstacleSpec(0.2, ((0.0, 0.0), (2.0, 0.0)), speed=0.5)])
    xy = obs.positions(5.0)       # (1, 2) -> [[1.5, 0.0]], on the way back from (2, 0)
"""

from __future__ import annotations

import math
import numbers
from bisect import bisect_right
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner.errors import ParameterError


@dataclass(frozen=True)
class _Track:
    """Precomputed polyline: per segment start point, unit direction, start arc length."""

    x0: tuple[float, ...]
    y0: tuple[float, ...]
    ux: tuple[float, ...]
    uy: tuple[float, ...]
    cum: tuple[float, ...]
    length: float


def _real(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"DynamicObstacleSpec.{what} must be a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ParameterError(f"DynamicObstacleSpec.{what} must be finite, got {value!r}")
    return x


def _build_track(points: tuple[tuple[float, float], ...], loop: bool) -> _Track:
    pts = list(points)
    if loop and len(pts) >= 2:
        pts.append(pts[0])
    x0: list[float] = []
    y0: list[float] = []
    ux: list[float] = []
    uy: list[float] = []
    cum: list[float] = []
    s = 0.0
    for (ax, ay), (bx, by) in zip(pts[:-1], pts[1:], strict=True):
        seg = math.hypot(bx - ax, by - ay)
        x0.append(ax)
        y0.append(ay)
        ux.append((bx - ax) / seg if seg > 0 else 0.0)
        uy.append((by - ay) / seg if seg > 0 else 0.0)
        cum.append(s)
        s += seg
    return _Track(tuple(x0), tuple(y0), tuple(ux), tuple(uy), tuple(cum), s)


@dataclass(frozen=True)
class DynamicObstacleSpec:
    """A moving disc.

    Attributes:
        radius: disc radius, m (> 0).
        waypoints: ``((x, y), ...)`` in world metres, at least one. Stored as float tuples.
        speed: constant speed along the polyline, m/s (>= 0).
        loop: True to go round a closed circuit, False to ping-pong along the open polyline.

    Raises:
        ParameterError (a ValueError): on a non-positive or non-finite radius, a negative or
        non-finite speed, no waypoints, or a waypoint that is not two finite numbers.
    """

    radius: float
    waypoints: tuple[tuple[float, float], ...]
    speed: float
    loop: bool = True
    _track: _Track = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        radius = _real(self.radius, "radius")
        if radius <= 0:
            raise ParameterError(f"DynamicObstacleSpec.radius must be > 0, got {self.radius!r}")
        speed = _real(self.speed, "speed")
        if speed < 0:
            raise ParameterError(f"DynamicObstacleSpec.speed must be >= 0, got {self.speed!r}")
        raw = self.waypoints
        if isinstance(raw, np.ndarray):
            raw = raw.tolist()
        if isinstance(raw, str | bytes) or not isinstance(raw, Iterable):
            raise ParameterError(
                f"DynamicObstacleSpec.waypoints must be a sequence of (x, y), got {raw!r}"
            )
        points: list[tuple[float, float]] = []
        for i, wp in enumerate(raw):
            if isinstance(wp, np.ndarray):
                wp = wp.tolist()
            if isinstance(wp, str | bytes) or not isinstance(wp, Sequence) or len(wp) != 2:
                raise ParameterError(
                    f"DynamicObstacleSpec.waypoints[{i}] must be an (x, y) pair, got {wp!r}"
                )
            points.append((_real(wp[0], f"waypoints[{i}][0]"), _real(wp[1], f"waypoints[{i}][1]")))
        if not points:
            raise ParameterError("DynamicObstacleSpec.waypoints must contain at least one point")
        pts = tuple(points)
        loop = bool(self.loop)
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "speed", speed)
        object.__setattr__(self, "waypoints", pts)
        object.__setattr__(self, "loop", loop)
        object.__setattr__(self, "_track", _build_track(pts, loop))

    @property
    def path_length(self) -> float:
        """Length travelled in one period, m (perimeter for a loop, twice the length if not)."""
        return self._track.length if self.loop else 2.0 * self._track.length

    @property
    def period(self) -> float:
        """Duration of one full cycle, s (``inf`` for a stationary obstacle)."""
        if self.speed == 0.0 or self._track.length == 0.0:
            return math.inf
        return self.path_length / self.speed

    def state_at(self, t: float) -> tuple[float, float, float, float]:
        """``(x, y, vx, vy)`` at simulated time ``t`` (s): position in m, velocity in m/s.

        Negative times continue the periodic motion backwards. At a waypoint the velocity of
        the segment that starts there is reported.
        """
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"time must be finite, got {t!r}")
        tr = self._track
        length = tr.length
        x_first, y_first = self.waypoints[0]
        if self.speed == 0.0 or length == 0.0:
            return x_first, y_first, 0.0, 0.0
        d = self.speed * t
        sign = 1.0
        if self.loop:
            s = d % length
        else:
            s = d % (2.0 * length)
            if s > length:
                s = 2.0 * length - s
                sign = -1.0
        s = min(max(s, 0.0), length)
        i = min(max(bisect_right(tr.cum, s) - 1, 0), len(tr.cum) - 1)
        along = s - tr.cum[i]
        return (
            tr.x0[i] + tr.ux[i] * along,
            tr.y0[i] + tr.uy[i] * along,
            sign * self.speed * tr.ux[i],
            sign * self.speed * tr.uy[i],
        )


def _states_at(specs: Sequence[DynamicObstacleSpec], t: float) -> NDArray[np.float64]:
    out = np.empty((len(specs), 4), dtype=np.float64)
    for k, spec in enumerate(specs):
        out[k] = spec.state_at(t)
    return out


def positions_at(specs: Sequence[DynamicObstacleSpec], t: float) -> NDArray[np.float64]:
    """Positions of all obstacles at simulated time ``t`` (s): (K, 2) float64, metres.

    The per-obstacle work is a handful of scalar operations (K is small), so this loops over
    the obstacles rather than over anything per time step or per beam.
    """
    return _states_at(specs, t)[:, :2].copy()


def velocities_at(specs: Sequence[DynamicObstacleSpec], t: float) -> NDArray[np.float64]:
    """Velocities of all obstacles at simulated time ``t`` (s): (K, 2) float64, m/s."""
    return _states_at(specs, t)[:, 2:].copy()


class DynamicObstacles:
    """An immutable collection of :class:`DynamicObstacleSpec`.

    Attributes:
        specs: the obstacle specifications, in order.
        radii: (K,) float64 read-only array of radii, m.
    """

    __slots__ = ("_specs", "_radii")

    def __init__(self, specs: Iterable[DynamicObstacleSpec] = ()) -> None:
        items = tuple(specs)
        for i, spec in enumerate(items):
            if not isinstance(spec, DynamicObstacleSpec):
                raise TypeError(f"specs[{i}] must be a DynamicObstacleSpec, got {spec!r}")
        radii = np.array([s.radius for s in items], dtype=np.float64).reshape(len(items))
        radii.setflags(write=False)
        self._specs = items
        self._radii = radii

    @property
    def specs(self) -> tuple[DynamicObstacleSpec, ...]:
        return self._specs

    @property
    def radii(self) -> NDArray[np.float64]:
        """(K,) radii, m (read-only)."""
        return self._radii

    def positions(self, t: float) -> NDArray[np.float64]:
        """(K, 2) positions at time ``t`` (s), m. See :func:`positions_at`."""
        return positions_at(self._specs, t)

    def velocities(self, t: float) -> NDArray[np.float64]:
        """(K, 2) velocities at time ``t`` (s), m/s. See :func:`velocities_at`."""
        return velocities_at(self._specs, t)

    def with_added(self, spec: DynamicObstacleSpec) -> DynamicObstacles:
        """A new collection with ``spec`` appended."""
        return DynamicObstacles((*self._specs, spec))

    def with_removed(self, index: int) -> DynamicObstacles:
        """A new collection without the obstacle at ``index``."""
        items = list(self._specs)
        del items[index]
        return DynamicObstacles(items)

    def cleared(self) -> DynamicObstacles:
        """A new, empty collection."""
        return DynamicObstacles()

    def __len__(self) -> int:
        return len(self._specs)

    def __iter__(self) -> Iterator[DynamicObstacleSpec]:
        return iter(self._specs)

    def __getitem__(self, index: int) -> DynamicObstacleSpec:
        return self._specs[index]

    def __repr__(self) -> str:
        return f"DynamicObstacles({list(self._specs)!r})"


# ============================================================================ behaviours
# Obstacle motions that make the moving-obstacle tests hard (the robot drives along a line
# from ``a`` to ``b``); each returns specs for :class:`DynamicObstacles`. Speeds in m/s.


def _unit(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float, float]:
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = math.hypot(dx, dy)
    if n <= 0:
        raise ParameterError("a behaviour needs two distinct points")
    return dx / n, dy / n, n


def crossing(
    point: tuple[float, float],
    heading: float,
    *,
    speed: float,
    radius: float = 0.2,
    meet_time: float,
    span: float = 3.0,
) -> DynamicObstacleSpec:
    """A disc that crosses ``point`` at ``meet_time`` (s) moving along ``heading`` (rad),
    from ``speed * meet_time`` before it to ``span`` beyond it, then back (ping-pong)."""
    ux, uy = math.cos(heading), math.sin(heading)
    back = speed * meet_time
    start = (point[0] - ux * back, point[1] - uy * back)
    end = (point[0] + ux * span, point[1] + uy * span)
    return DynamicObstacleSpec(radius, (start, end), speed, loop=False)


def head_on(
    robot_start: tuple[float, float],
    robot_goal: tuple[float, float],
    *,
    speed: float,
    radius: float = 0.2,
    lateral: float = 0.0,
) -> DynamicObstacleSpec:
    """A disc that walks from the robot's goal towards its start (``lateral`` metres to
    the left of the line), e.g. down a corridor the robot drives up."""
    ux, uy, _ = _unit(robot_start, robot_goal)
    ox, oy = -uy * lateral, ux * lateral
    a = (robot_goal[0] + ox, robot_goal[1] + oy)
    b = (robot_start[0] + ox, robot_start[1] + oy)
    return DynamicObstacleSpec(radius, (a, b), speed, loop=False)


def overtaking(
    robot_start: tuple[float, float],
    robot_goal: tuple[float, float],
    *,
    speed: float,
    radius: float = 0.2,
    behind: float = 1.5,
    lateral: float = 0.0,
) -> DynamicObstacleSpec:
    """A disc that starts ``behind`` metres behind the robot and walks its way, faster than
    it (it overtakes, and the robot must not drive into it once it is ahead)."""
    ux, uy, n = _unit(robot_start, robot_goal)
    ox, oy = -uy * lateral, ux * lateral
    a = (robot_start[0] - ux * behind + ox, robot_start[1] - uy * behind + oy)
    b = (robot_goal[0] + ux * 1.0 + ox, robot_goal[1] + uy * 1.0 + oy)
    return DynamicObstacleSpec(radius, (a, b), speed, loop=False)


def crowd(
    n: int,
    area: tuple[float, float, float, float],
    *,
    rng: np.random.Generator,
    speed: tuple[float, float] = (0.3, 1.0),
    radius: float = 0.2,
    waypoints: int = 5,
    keep_out: Sequence[tuple[float, float, float]] = (),
) -> list[DynamicObstacleSpec]:
    """``n`` discs walking closed loops through random waypoints in ``area``
    ``(x_min, y_min, x_max, y_max)`` (m) at random speeds in ``speed`` (m/s). No waypoint
    lies inside a ``keep_out`` disc ``(x, y, r)`` (e.g. the robot's start)."""
    x0, y0, x1, y1 = area
    out: list[DynamicObstacleSpec] = []
    for _ in range(n):
        pts: list[tuple[float, float]] = []
        while len(pts) < waypoints:
            p = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)))
            if all(math.hypot(p[0] - kx, p[1] - ky) > kr + radius for kx, ky, kr in keep_out):
                pts.append(p)
        out.append(DynamicObstacleSpec(radius, tuple(pts), float(rng.uniform(*speed)), loop=True))
    return out

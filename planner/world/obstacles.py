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

"""The ``footprint`` parameter's value: a simple polygon in the robot frame, as ROS writes it.

costmap_2d and Nav2 take ``footprint`` as a list of ``[x, y]`` points (metres, ``base_link``
frame, x forward, y left) or as the same list written in a string, ``"[[x, y], ...]"``
(Nav2's declared type; costmap_2d's ``makeFootprintFromString``); ``"[]"`` (Nav2's default)
means "no polygon: use ``robot_radius``". This module parses either form into one canonical
string (what the parameter tree stores, so values stay hashable and comparable) and refuses
anything that is not a simple polygon, with one line naming the key:

* fewer than 3 points (costmap_2d's own rule), a point that is not two numbers, a
  non-finite coordinate, a coordinate beyond :data:`MAX_COORD` m;
* a polygon that is not simple: repeated consecutive vertices, zero area, or two edges
  that cross or touch other than at their shared vertex;
* a polygon that does not contain the robot's origin (the centre the robot turns about;
  costmap_2d's inscribed radius is measured from it).

Example::

    parse_footprint([[0.3, 0.15], [-0.3, 0.15], [-0.3, -0.15], [0.3, -0.15]], key="footprint")
    # '[[0.3, 0.15], [-0.3, 0.15], [-0.3, -0.15], [0.3, -0.15]]'
    footprint_points("[[0.3, 0.15], [-0.3, 0.15], [-0.3, -0.15]]")[1]   # (-0.3, 0.15)
    parse_footprint("[]", key="footprint")                               # '[]'
"""

from __future__ import annotations

import ast
import math
from collections.abc import Sequence
from typing import Any

from planner.errors import ParameterError
from planner.fileio import short_repr

#: No polygon: the robot is the disc of ``robot_radius`` (Nav2's default ``footprint``).
NO_FOOTPRINT = "[]"
#: Largest accepted |coordinate|, m (a footprint is a robot, not a building).
MAX_COORD = 50.0
#: Most accepted vertices (the collision kernel's cost grows with them).
MAX_POINTS = 64
#: Longest accepted footprint string (characters).
_MAX_TEXT = 10_000

Point = tuple[float, float]


def _fail(key: str, why: str) -> ParameterError:
    return ParameterError(f"{key} {why}")


def _as_points(value: Any, key: str) -> list[Point]:
    if isinstance(value, str):
        text = value.strip()
        if len(text) > _MAX_TEXT:
            raise _fail(key, f"is too long ({len(text)} characters)")
        if text in ("", NO_FOOTPRINT):
            return []
        try:
            value = ast.literal_eval(text)
        except (ValueError, SyntaxError, MemoryError, RecursionError, TypeError):
            raise _fail(
                key,
                f"must be a list of [x, y] points like [[0.2, 0.1], ...], got {short_repr(text)}",
            ) from None
    if not isinstance(value, list | tuple):
        raise _fail(key, f"must be a list of [x, y] points, got {short_repr(value)}")
    if len(value) == 0:
        return []
    if len(value) > MAX_POINTS:
        raise _fail(key, f"has {len(value)} points; at most {MAX_POINTS} are accepted")
    pts: list[Point] = []
    for i, p in enumerate(value):
        if not isinstance(p, list | tuple) or len(p) != 2:
            raise _fail(key, f"point {i} must be a pair [x, y] of numbers, got {short_repr(p)}")
        xy = []
        for c in p:
            if isinstance(c, bool) or not isinstance(c, int | float):
                raise _fail(key, f"point {i} must be a pair [x, y] of numbers, got {short_repr(p)}")
            try:
                f = float(c)
            except OverflowError:
                raise _fail(key, f"point {i} has a coordinate out of range") from None
            if not math.isfinite(f):
                raise _fail(key, f"point {i} has a non-finite coordinate {short_repr(c)}")
            if abs(f) > MAX_COORD:
                raise _fail(key, f"point {i} is more than {MAX_COORD:g} m from the robot")
            xy.append(f)
        pts.append((xy[0], xy[1]))
    return pts


def _orient(a: Point, b: Point, c: Point) -> float:
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def _on_segment(a: Point, b: Point, p: Point) -> bool:
    return min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])


def _segments_meet(a: Point, b: Point, c: Point, d: Point) -> bool:
    """True if the closed segments ab and cd share a point (crossing or touching)."""
    o1, o2, o3, o4 = _orient(a, b, c), _orient(a, b, d), _orient(c, d, a), _orient(c, d, b)
    if ((o1 > 0 and o2 < 0) or (o1 < 0 and o2 > 0)) and (
        (o3 > 0 and o4 < 0) or (o3 < 0 and o4 > 0)
    ):
        return True
    return (
        (o1 == 0 and _on_segment(a, b, c))
        or (o2 == 0 and _on_segment(a, b, d))
        or (o3 == 0 and _on_segment(c, d, a))
        or (o4 == 0 and _on_segment(c, d, b))
    )


def signed_area(pts: Sequence[Point]) -> float:
    """Shoelace area, m^2: positive for counter-clockwise vertices."""
    n = len(pts)
    return 0.5 * sum(
        pts[i][0] * pts[(i + 1) % n][1] - pts[(i + 1) % n][0] * pts[i][1] for i in range(n)
    )


def _contains_origin(pts: Sequence[Point]) -> bool:
    """Even-odd test of (0, 0), boundary included."""
    n = len(pts)
    inside = False
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        if _orient(a, b, (0.0, 0.0)) == 0 and _on_segment(a, b, (0.0, 0.0)):
            return True
        if (a[1] > 0.0) != (b[1] > 0.0):
            x = a[0] + (0.0 - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            if x > 0.0:
                inside = not inside
    return inside


def check_simple_polygon(pts: Sequence[Point], key: str) -> None:
    """Raise :class:`ParameterError` (naming ``key``) unless ``pts`` is a simple polygon
    (at least 3 distinct vertices, non-zero area, no two edges meeting except consecutive
    ones at their shared vertex) that contains the robot's origin."""
    n = len(pts)
    if n < 3:
        raise _fail(key, f"needs at least 3 points for a polygon, got {n}")
    for i in range(n):
        if pts[i] == pts[(i + 1) % n]:
            raise _fail(key, f"repeats point {i} ({pts[i][0]:g}, {pts[i][1]:g})")
    for i in range(n):
        prev, cur, nxt = pts[i - 1], pts[i], pts[(i + 1) % n]
        back = (prev[0] - cur[0]) * (nxt[0] - cur[0]) + (prev[1] - cur[1]) * (nxt[1] - cur[1])
        if _orient(prev, cur, nxt) == 0 and back > 0:
            raise _fail(key, f"is not a simple polygon: it folds back on itself at point {i}")
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue  # neighbours (they share point 0)
            c, d = pts[j], pts[(j + 1) % n]
            if _segments_meet(a, b, c, d):
                raise _fail(
                    key,
                    f"is not a simple polygon: edge {i} meets edge {j} "
                    "(list the points in order around the robot)",
                )
    if abs(signed_area(pts)) < 1e-12:
        raise _fail(key, "has zero area (its points lie on one line)")
    if not _contains_origin(pts):
        raise _fail(key, "must contain the robot's origin (0, 0), the centre it turns about")


def format_footprint(pts: Sequence[Point]) -> str:
    """The canonical string of ``pts``: ``"[[x, y], ...]"`` with ``repr`` floats (round-trips
    exactly), or ``"[]"``."""
    if not pts:
        return NO_FOOTPRINT
    return "[" + ", ".join(f"[{float(x)!r}, {float(y)!r}]" for x, y in pts) + "]"


def parse_footprint(value: Any, *, key: str) -> str:
    """A footprint given as a list of points or a string (see the module doc) in its
    canonical string form; raises :class:`ParameterError` naming ``key``."""
    pts = _as_points(value, key)
    if pts:
        check_simple_polygon(pts, key)
    return format_footprint(pts)


def footprint_points(value: str) -> tuple[Point, ...]:
    """The points of an already-checked canonical footprint string (``()`` for ``"[]"``)."""
    return tuple(_as_points(value, "footprint"))


def _sign0(v: float) -> float:
    return 1.0 if v > 0.0 else -1.0 if v < 0.0 else 0.0


def pad_points(pts: Sequence[Point], padding: float) -> tuple[Point, ...]:
    """costmap_2d's ``padFootprint``: every vertex moves ``padding`` metres away from the
    robot's axes in x and in y (``x += sign0(x) * padding``, the same for y)."""
    p = float(padding)
    return tuple((x + _sign0(x) * p, y + _sign0(y) * p) for x, y in pts)


def _point_segment_distance(a: Point, b: Point) -> float:
    """Distance (m) from the origin to the segment ab."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    l2 = dx * dx + dy * dy
    t = 0.0 if l2 <= 0.0 else min(max(-(a[0] * dx + a[1] * dy) / l2, 0.0), 1.0)
    return math.hypot(a[0] + t * dx, a[1] + t * dy)


def min_max_distances(pts: Sequence[Point]) -> tuple[float, float]:
    """costmap_2d's ``calculateMinAndMaxDistances``: ``(inscribed, circumscribed)`` radii
    (m) of a polygon, the smallest distance from the robot's origin to an edge and the
    largest distance to a vertex (every edge and vertex taken, the closing edge too)."""
    n = len(pts)
    if n < 3:
        raise ValueError("a footprint polygon needs at least 3 points")
    inscribed = min(_point_segment_distance(pts[i], pts[(i + 1) % n]) for i in range(n))
    circumscribed = max(math.hypot(x, y) for x, y in pts)
    return inscribed, circumscribed


def footprint_radii(footprint: str, robot_radius: float, padding: float) -> tuple[float, float]:
    """``(inscribed, circumscribed)`` radii (m) of the padded footprint the parameters give:
    the polygon ``footprint`` if not ``[]``, else the disc ``robot_radius`` (grown by
    ``padding``)."""
    pts = footprint_points(footprint)
    if not pts:
        r = float(robot_radius) + float(padding)
        return r, r
    return min_max_distances(pad_points(pts, padding))

"""The seed's run analysis on a bag (:func:`analyze_bag`) and its text report.

Works on any ROS 1 or ROS 2 bag (rosbags' ``AnyReader``) with the usual navigation topics,
so also on bags recorded on real robots: nothing here relies on what
:class:`planner.bag.record.BagRecorder` adds. Type names may be ROS 1 (``nav_msgs/Odometry``) or
ROS 2 (``nav_msgs/msg/Odometry``) style; ROS 2 bags without embedded definitions (sqlite3
bags from Humble) are read with the Humble definitions. All times are bag receive times.

Metrics:

* ``path_points``: poses in the last ``/global_path`` message.
* ``distance``: sum of the distances between consecutive ``/odom`` positions (m).
* ``time_to_goal``: only when the robot reached the goal: from the first ``/global_path``
  for the final goal (or the first ``/odom`` if there is none) to the first ``/odom``
  position within ``goal_tolerance`` (default 0.1 m, the stack's ``xy_goal_tolerance``) of
  the goal, compared in the goal's frame through ``/tf`` (s). The goal is the last ``/goal``,
  else the end of the last path. Otherwise None ("not reached", with
  ``final_goal_distance``, the last position's distance to the goal); ``goal_reached`` says
  which (None: no goal in the bag).
* ``min_obstacle_distance``: smallest valid ``/scan`` range over all scans (m), measured
  from the laser; inf, nan, ranges outside ``[range_min, range_max]`` and non-positive ranges
  are ignored.
* ``min_clearance``: the studio's clearance, from the robot's surface: the smallest distance
  from the robot's centre (the odometry's child frame) to a valid scan point, the laser
  placed by ``/tf_static`` (or ``/tf``), minus ``robot_radius`` (default 0.105 m, the stack's
  ``robot_radius``). Without a laser transform the points are measured from the laser (and
  a note says so). A scan samples the obstacles, so this is at least the true clearance up
  to the laser's noise.
* ``replans``: the number of ``/global_path`` messages after the first.

A missing topic makes the metrics that need it ``None`` (and is listed in
``missing_topics``); a topic with another type than its role needs is listed in
``wrong_type_topics`` instead. Without ``/odom`` there is nothing to analyse and
:class:`BagError` is raised. So is it for anything that is not a readable bag (a truncated
file, a folder without ``metadata.yaml``, a FIFO), with the file and the problem.

This module holds the metrics (:class:`BagAnalysis`, :func:`analyze_bag`); the text
report is :mod:`planner.bag.report`; opening and reading a bag (and its errors) is
:mod:`planner.bag.reader`, frames and transforms :mod:`planner.bag.frames`.
The PNG of the driven trajectory over the plans is :mod:`planner.bag.plot`.
"""

from __future__ import annotations

import math
import os
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.bag.frames import _frame, _laser_pose, _tf_rows, _to_frame
from planner.bag.reader import (
    _Bag,
    _check_bag_path,
    _data_problem,
    _open_problem,
    normalize_msgtype,
)
from planner.errors import BagError

#: The default goal tolerance (m): the stack's ``xy_goal_tolerance`` default.
DEFAULT_GOAL_TOLERANCE = 0.1
#: The default robot radius (m): the stack's ``robot_radius`` default.
DEFAULT_ROBOT_RADIUS = 0.105
#: What each topic is for, in messages.
ROLE_NAMES = {
    "odom": "odometry topic (--odom-topic)",
    "path": "path topic (--path-topic)",
    "scan": "scan topic (--scan-topic)",
    "goal": "goal topic (--goal-topic)",
}

_ODOM = "nav_msgs/msg/Odometry"
_PATH = "nav_msgs/msg/Path"
_SCAN = "sensor_msgs/msg/LaserScan"
_GOAL = "geometry_msgs/msg/PoseStamped"
_TF = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
_MAP = "nav_msgs/msg/OccupancyGrid"


@dataclass(frozen=True, eq=False)
class BagAnalysis:
    """The result of :func:`analyze_bag` (SI units; times in s since the bag's start)."""

    bag: Path
    kind: str
    duration: float
    topics: dict[str, tuple[str, int]]
    missing_topics: tuple[str, ...]
    notes: tuple[str, ...]
    path_points: int | None
    distance: float
    time_to_goal: float | None
    min_obstacle_distance: float | None
    replans: int | None
    odom_frame: str
    path_frame: str | None
    odom_t: NDArray[np.float64] = field(repr=False)
    odom_xy: NDArray[np.float64] = field(repr=False)
    #: ``odom_xy`` in the path's frame (through ``/tf``) when that could be done, else as is.
    plot_xy: NDArray[np.float64] = field(repr=False)
    paths: tuple[NDArray[np.float64], ...] = field(repr=False)
    goal_xy: tuple[float, float] | None = None
    topic_names: dict[str, str] = field(default_factory=dict)
    #: The last ``/map`` (nav_msgs/OccupancyGrid) if the bag has one: (H, W) int8 cells
    #: (row 0 at the origin), ``(origin_x, origin_y, resolution)``; drawn under the paths.
    map_data: NDArray[np.int8] | None = field(default=None, repr=False)
    map_geometry: tuple[float, float, float] | None = None
    #: The last ``/global_costmap`` (costmap_2d's occupancy values, -1..100) if the bag has
    #: one, (H, W) int8, and how many the bag holds.
    costmap_data: NDArray[np.int8] | None = field(default=None, repr=False)
    costmap_updates: int = 0
    #: Topics given for a role but holding another type: topic -> (found, expected).
    wrong_type_topics: dict[str, tuple[str, str]] = field(default_factory=dict)
    #: Whether the odometry came within ``goal_tolerance`` of the goal (None: no goal).
    goal_reached: bool | None = None
    #: Distance (m) from the last odometry position to the goal (None: no goal).
    final_goal_distance: float | None = None
    goal_tolerance: float = DEFAULT_GOAL_TOLERANCE
    #: Smallest distance from the robot's surface (scan points to ``base_link`` minus
    #: ``robot_radius``), the studio's clearance; None without valid scans.
    min_clearance: float | None = None
    robot_radius: float = DEFAULT_ROBOT_RADIUS
    #: ``"surface"`` (laser pose from TF) or ``"laser"`` (no laser transform: scan points
    #: measured from the laser, minus the radius).
    clearance_from: str = "surface"

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``bag analyze --json`` (strict JSON: a non-finite number is None)."""
        return _finite(self._dict())

    def _dict(self) -> dict[str, Any]:
        return {
            "path_points": self.path_points,
            "distance": self.distance,
            "time_to_goal": self.time_to_goal,
            "goal_reached": self.goal_reached,
            "final_goal_distance": self.final_goal_distance,
            "goal_tolerance": self.goal_tolerance,
            "min_obstacle_distance": self.min_obstacle_distance,
            "min_clearance": self.min_clearance,
            "robot_radius": self.robot_radius,
            "clearance_definition": (
                "distance from the robot's surface: nearest scan point to the robot's centre "
                "minus robot_radius"
                if self.clearance_from == "surface"
                else "nearest scan point to the laser (no base -> laser transform) minus "
                "robot_radius"
            ),
            "replans": self.replans,
            "global_costmap": (
                None
                if self.costmap_data is None
                else {
                    "width": int(self.costmap_data.shape[1]),
                    "height": int(self.costmap_data.shape[0]),
                    "updates": self.costmap_updates,
                    "lethal_cells": int(np.count_nonzero(self.costmap_data == 100)),
                }
            ),
            "bag": str(self.bag),
            "format": self.kind,
            "duration": self.duration,
            "missing_topics": list(self.missing_topics),
            "wrong_type_topics": {
                k: {"type": v[0], "expected": v[1]} for k, v in self.wrong_type_topics.items()
            },
            "notes": list(self.notes),
            "topics": {k: {"type": v[0], "count": v[1]} for k, v in self.topics.items()},
        }


def _finite(o: Any) -> Any:
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, list):
        return [_finite(v) for v in o]
    return o


def analyze_bag(
    path: str | os.PathLike[str],
    *,
    odom_topic: str = "/odom",
    path_topic: str = "/global_path",
    scan_topic: str = "/scan",
    goal_topic: str = "/goal",
    tf_topic: str = "/tf",
    map_topic: str = "/map",
    costmap_topic: str = "/global_costmap",
    goal_tolerance: float = DEFAULT_GOAL_TOLERANCE,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
) -> BagAnalysis:
    """Analyse the bag at ``path`` (see the module docs). Raises :class:`BagError`."""
    p = Path(path)
    for name, v in (("goal tolerance", goal_tolerance), ("robot radius", robot_radius)):
        if not (math.isfinite(v) and v >= 0):
            raise BagError(f"{p}: the {name} must be a finite number >= 0, got {v!r}")
    ros1 = _check_bag_path(p)
    with tempfile.TemporaryDirectory(prefix="hp-bag-") as tmp:
        read_path = p
        if ros1 and p.suffix != ".bag":
            # rosbags tells ROS 1 bags by their name: read another name through a link.
            read_path = Path(tmp) / "bag.bag"
            read_path.symlink_to(p.resolve())
        bag = _Bag(p, read_path)
        try:
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                # garbage in a corrupt bag (NaN, huge values) must not print numpy warnings
                warnings.simplefilter("ignore", RuntimeWarning)
                return _analyze(
                    bag,
                    odom_topic,
                    path_topic,
                    scan_topic,
                    goal_topic,
                    tf_topic,
                    map_topic,
                    costmap_topic,
                    float(goal_tolerance),
                    float(robot_radius),
                )
        finally:
            bag.close()


def _analyze(
    bag: _Bag,
    odom_topic: str,
    path_topic: str,
    scan_topic: str,
    goal_topic: str,
    tf_topic: str,
    map_topic: str,
    costmap_topic: str,
    goal_tolerance: float,
    robot_radius: float,
) -> BagAnalysis:
    reader = bag.reader
    try:
        start_ns = int(reader.start_time) if reader.message_count else 0
        # Rounded to us: ROS 2 readers report one nanosecond more than the span.
        duration = round(max(0, int(reader.duration)) / 1e9, 6) if reader.message_count else 0.0
        conns = list(reader.connections)
    except Exception as exc:  # any failure here means an unreadable bag
        raise BagError(f"{bag.path}: not a valid bag: {_open_problem(bag.path, exc)}") from exc
    topics: dict[str, tuple[str, int]] = {}
    for c in conns:
        typ, n = topics.get(c.topic, (normalize_msgtype(c.msgtype), 0))
        topics[c.topic] = (typ, n + max(0, int(c.msgcount)))
    # role -> (topic, expected type, what its absence costs)
    roles = {
        "odom": (odom_topic, _ODOM, "nothing to analyse"),
        "path": (
            path_topic,
            _PATH,
            "path_points, replans are null; time_to_goal from the first odometry",
        ),
        "scan": (scan_topic, _SCAN, "min_obstacle_distance and min_clearance are null"),
        "goal": (goal_topic, _GOAL, "the goal is the end of the last path"),
    }
    missing: list[str] = []
    wrong: dict[str, tuple[str, str]] = {}
    notes: list[str] = []
    use: dict[str, list[Any]] = {}
    for role, (topic, want, effect) in roles.items():
        cs = [c for c in conns if c.topic == topic]
        good = [c for c in cs if normalize_msgtype(c.msgtype) == want]
        if not cs:
            missing.append(topic)
            notes.append(f"{topic} missing: no {want} for the {ROLE_NAMES[role]}; {effect}")
        elif not good:
            found = normalize_msgtype(cs[0].msgtype)
            # a topic given for two roles that fits neither expects either type
            wanted = f"{wrong[topic][1]} or {want}" if topic in wrong else want
            wrong[topic] = (found, wanted)
            notes.append(
                f"{topic} has type {found}, but the {ROLE_NAMES[role]} must be {want}: {effect}"
            )
        use[role] = good
    if not use["odom"]:
        present = ", ".join(f"{k} ({v[0]})" for k, v in sorted(topics.items())) or "none"
        if odom_topic in wrong:
            problem = (
                f"{odom_topic} has type {wrong[odom_topic][0]}, but the odometry topic must be "
                f"{_ODOM}"
            )
        else:
            problem = f"no {odom_topic} topic of type {_ODOM}"
        raise BagError(
            f"{bag.path}: {problem}: cannot compute the driven distance or time to goal "
            f"(topics in the bag: {present})"
        )

    odom_ns: list[int] = []
    odom_xy: list[tuple[float, float]] = []
    odom_frame = ""
    base_frame = ""
    path_ns: list[int] = []
    paths: list[NDArray[np.float64]] = []
    path_frame: str | None = None
    goals: list[tuple[int, float, float, str]] = []
    scans: list[tuple[str, NDArray[np.float64], NDArray[np.float64]]] = []  # frame, angles, r
    min_range = math.inf
    map_conns = [c for c in conns if c.topic == map_topic and normalize_msgtype(c.msgtype) == _MAP]
    tf_topics = (tf_topic, "/tf_static")
    tf_conns = [c for c in conns if c.topic in tf_topics and normalize_msgtype(c.msgtype) in _TF]
    tf_rows: list[tuple[int, str, str, float, float, float]] = []
    map_data: NDArray[np.int8] | None = None
    map_geometry: tuple[float, float, float] | None = None
    cost_conns = [
        c for c in conns if c.topic == costmap_topic and normalize_msgtype(c.msgtype) == _MAP
    ]
    costmap_data: NDArray[np.int8] | None = None
    costmap_updates = 0
    # One topic may be given for two roles (--scan-topic /odom): it serves the one its type fits.
    role_of = {roles[r][0]: r for r in roles if use[r]}
    all_conns = [c for cs in use.values() for c in cs] + map_conns + cost_conns + tf_conns
    topic = ""
    try:
        for conn, ns, msg in bag.messages(all_conns):
            topic = conn.topic
            what = role_of.get(topic)
            if what == "odom":
                pos = msg.pose.pose.position
                odom_ns.append(ns)
                odom_xy.append((float(pos.x), float(pos.y)))
                if not odom_frame:
                    odom_frame = _frame(msg.header.frame_id)
                    base_frame = _frame(msg.child_frame_id)
            elif what == "scan":
                r = np.asarray(msg.ranges, dtype=np.float64)
                ok = np.isfinite(r) & (r > 0.0) & (r >= msg.range_min) & (r <= msg.range_max)
                if np.any(ok):
                    min_range = min(min_range, float(np.min(r[ok])))
                    ang = float(msg.angle_min) + float(msg.angle_increment) * np.arange(r.size)
                    scans.append((_frame(msg.header.frame_id), ang[ok], r[ok]))
                else:
                    scans.append(("", np.zeros(0), np.zeros(0)))
            elif what == "path":
                path_ns.append(ns)
                pts = np.array(
                    [(pp.pose.position.x, pp.pose.position.y) for pp in msg.poses], dtype=np.float64
                ).reshape(-1, 2)
                paths.append(pts)
                frame = _frame(msg.header.frame_id)
                if not frame and msg.poses:
                    frame = _frame(msg.poses[0].header.frame_id)
                path_frame = frame or path_frame
            elif what == "goal":
                goals.append(
                    (
                        ns,
                        float(msg.pose.position.x),
                        float(msg.pose.position.y),
                        _frame(msg.header.frame_id),
                    )
                )
            elif topic == map_topic:
                info = msg.info
                cells = np.asarray(msg.data, dtype=np.int8)
                if info.width * info.height == cells.size and cells.size and info.resolution > 0:
                    map_data = cells.reshape(int(info.height), int(info.width))
                    o = info.origin.position
                    map_geometry = (float(o.x), float(o.y), float(info.resolution))
            elif topic == costmap_topic:
                info = msg.info
                cells = np.asarray(msg.data, dtype=np.int8)
                if info.width * info.height == cells.size and cells.size and info.resolution > 0:
                    costmap_data = cells.reshape(int(info.height), int(info.width))
                    costmap_updates += 1
            else:  # a TF message
                tf_rows.extend(_tf_rows(ns, msg))
    except BagError:
        raise
    except Exception as exc:  # a message that decoded to nonsense
        raise BagError(
            f"{bag.path}: corrupt bag (a {topic} message): {_data_problem(exc)}"
        ) from exc

    if not odom_ns:
        raise BagError(f"{bag.path}: {odom_topic} has no messages: nothing to analyse")

    t_ns = np.asarray(odom_ns, dtype=np.int64)
    xy = np.asarray(odom_xy, dtype=np.float64).reshape(-1, 2)
    finite = np.all(np.isfinite(xy), axis=1)
    if not np.all(finite):
        notes.append(
            f"{odom_topic}: {int(np.sum(~finite))} messages with a non-finite position ignored"
        )
        t_ns, xy = t_ns[finite], xy[finite]
        if not len(xy):
            raise BagError(f"{bag.path}: {odom_topic} has no finite positions: nothing to analyse")
    distance = float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) if len(xy) > 1 else 0.0
    if use["scan"] and not math.isfinite(min_range):
        notes.append(f"{scan_topic}: {len(scans)} scans but no valid range")

    def in_frame(frame: str | None) -> NDArray[np.float64] | None:
        """The odometry positions in ``frame`` (None if there is no transform)."""
        if not frame or not odom_frame or frame == odom_frame:
            return xy
        return _to_frame(tf_rows, frame, odom_frame, t_ns, xy)

    plot_xy = xy
    if paths and path_frame:
        aligned = in_frame(path_frame)
        if aligned is None:
            notes.append(
                f"odometry (frame {odom_frame}) drawn as is over the paths (frame {path_frame}):"
                f" no {path_frame} -> {odom_frame} transform on {tf_topic}"
            )
        else:
            plot_xy = aligned

    # The goal: the last /goal (else the end of the last path); arrival within the tolerance.
    goal: tuple[float, float] | None = None
    goal_frame: str | None = None
    goal_set_ns: int | None = None
    goals = [g for g in goals if math.isfinite(g[1]) and math.isfinite(g[2])]
    if goals:
        goal_set_ns, gx, gy, goal_frame = goals[-1]
        goal = (gx, gy)
    elif paths and len(paths[-1]) and np.all(np.isfinite(paths[-1][-1])):
        goal = (float(paths[-1][-1, 0]), float(paths[-1][-1, 1]))
        goal_frame = path_frame
    time_to_goal: float | None = None
    reached: bool | None = None
    final_goal_distance: float | None = None
    if goal is None:
        notes.append(
            f"no goal in the bag (no {goal_topic}, no path): time_to_goal cannot be measured"
        )
    else:
        gxy = in_frame(goal_frame)
        if gxy is None:
            notes.append(
                f"no {goal_frame} -> {odom_frame} transform on {tf_topic}: the goal (frame "
                f"{goal_frame}) is compared with the odometry (frame {odom_frame}) as is"
            )
            gxy = xy
        dist = np.hypot(gxy[:, 0] - goal[0], gxy[:, 1] - goal[1])
        final_goal_distance = float(dist[-1])
        # Timed from the first plan for the final goal (the first odometry if there is none).
        after = [n for n in path_ns if goal_set_ns is None or n >= goal_set_ns]
        if after:
            t0 = after[0]
        elif goal_set_ns is not None:
            t0 = max(goal_set_ns, int(t_ns[0]))
        else:
            t0 = int(t_ns[0])
        inside = (dist <= goal_tolerance) & (t_ns >= t0)
        reached = bool(np.any(inside))
        if reached:
            time_to_goal = (int(t_ns[int(np.argmax(inside))]) - t0) / 1e9
        else:
            notes.append(
                f"goal not reached: the robot ends {final_goal_distance:.3f} m from the goal "
                f"(tolerance {goal_tolerance:g} m); time_to_goal is null"
            )

    min_clearance: float | None = None
    clearance_from = "surface"
    if scans and math.isfinite(min_range):
        laser = _laser_pose(tf_rows, base_frame, next((f for f, _a, _r in scans if f), ""))
        if laser is None:
            notes.append(
                f"no {base_frame or 'base'} -> laser transform on /tf_static or {tf_topic}: "
                "the clearance is measured from the laser's position"
            )
            laser = (0.0, 0.0, 0.0)
            clearance_from = "laser"
        lx, ly, lyaw = laser
        centre = math.inf
        for _f, ang, r in scans:
            if r.size:
                px = lx + r * np.cos(ang + lyaw)
                py = ly + r * np.sin(ang + lyaw)
                centre = min(centre, float(np.min(np.hypot(px, py))))
        min_clearance = centre - robot_radius

    rel = (t_ns - start_ns).astype(np.float64) / 1e9
    return BagAnalysis(
        bag=bag.path,
        kind=bag.kind,
        duration=duration,
        topics=dict(sorted(topics.items())),
        missing_topics=tuple(missing),
        notes=tuple(notes),
        path_points=int(len(paths[-1])) if paths else None,
        distance=distance,
        time_to_goal=time_to_goal,
        min_obstacle_distance=min_range if math.isfinite(min_range) else None,
        replans=len(paths) - 1 if paths else None,
        odom_frame=odom_frame,
        path_frame=path_frame,
        odom_t=rel,
        odom_xy=xy,
        plot_xy=plot_xy,
        paths=tuple(paths),
        goal_xy=goal,
        topic_names={
            "odom": odom_topic,
            "path": path_topic,
            "scan": scan_topic,
            "goal": goal_topic,
        },
        map_data=map_data,
        map_geometry=map_geometry,
        costmap_data=costmap_data,
        costmap_updates=costmap_updates,
        wrong_type_topics=wrong,
        goal_reached=reached,
        final_goal_distance=final_goal_distance,
        goal_tolerance=goal_tolerance,
        min_clearance=min_clearance,
        robot_radius=robot_radius,
        clearance_from=clearance_from,
    )


__all__ = [
    "BagAnalysis",
    "DEFAULT_GOAL_TOLERANCE",
    "DEFAULT_ROBOT_RADIUS",
    "analyze_bag",
    "normalize_msgtype",
]

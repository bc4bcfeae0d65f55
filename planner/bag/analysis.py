"""The seed's run analysis on a bag (:func:`analyze_bag`) and its text report.

Works on any ROS 1 or ROS 2 bag (rosbags' ``AnyReader``) with the usual navigation topics,
so also on bags recorded on real robots: nothing here relies on what
:class:`planner.bag.record.BagRecorder` adds. Type names may be ROS 1 (``nav_msgs/Odometry``) or
ROS 2 (``nav_msgs/msg/Odometry``) style; ROS 2 bags without embedded definitions (sqlite3
bags from Humble) are read with the Humble definitions. All times are bag receive times.

Metrics:

* ``path_points``: poses in the last ``/global_path`` message.
* ``distance``: sum of the distances between consecutive ``/odom`` positions (m).
* ``time_to_goal``: from the first ``/global_path`` (or the first ``/odom`` if there is no
  path) to the first ``/odom`` from then on within 5 cm of the final ``/odom`` position (s).
* ``min_obstacle_distance``: smallest valid ``/scan`` range over all scans (m); inf, nan,
  ranges outside ``[range_min, range_max]`` and non-positive ranges are ignored.
* ``replans``: the number of ``/global_path`` messages after the first.

A missing topic makes the metrics that need it ``None`` (and is listed in
``missing_topics``); without ``/odom`` there is nothing to analyse and :class:`BagError` is
raised. So is it for anything that is not a readable bag, with the file and the problem.

The PNG of the driven trajectory over the plans is :mod:`planner.bag.plot`.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import BagError

#: ``/odom`` positions within this distance (m) of the final one count as arrived.
ARRIVAL_RADIUS = 0.05

_ODOM = "nav_msgs/msg/Odometry"
_PATH = "nav_msgs/msg/Path"
_SCAN = "sensor_msgs/msg/LaserScan"
_GOAL = "geometry_msgs/msg/PoseStamped"
_TF = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
_MAP = "nav_msgs/msg/OccupancyGrid"
_ROS1_MAGIC = b"#ROSBAG V2.0\n"


def normalize_msgtype(name: str) -> str:
    """``pkg/Name`` (ROS 1) or ``pkg/msg/Name`` (ROS 2) -> ``pkg/msg/Name``."""
    parts = [p for p in name.strip().split("/") if p]
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return "/".join(parts)


def _frame(name: str) -> str:
    return name.strip().lstrip("/")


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

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``bag analyze --json``."""
        return {
            "path_points": self.path_points,
            "distance": self.distance,
            "time_to_goal": self.time_to_goal,
            "min_obstacle_distance": self.min_obstacle_distance,
            "replans": self.replans,
            "bag": str(self.bag),
            "format": self.kind,
            "duration": self.duration,
            "missing_topics": list(self.missing_topics),
            "notes": list(self.notes),
            "topics": {k: {"type": v[0], "count": v[1]} for k, v in self.topics.items()},
        }


# ---------------------------------------------------------------------------------- reading


def _describe(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) < 300 else text[:300] + "..."


def _head(p: Path) -> bytes:
    try:
        with p.open("rb") as fh:
            return fh.read(len(_ROS1_MAGIC))
    except OSError as exc:
        raise BagError(f"{p}: cannot read: {_describe(exc)}") from exc


def _check_bag_path(p: Path) -> bool:
    """Raise :class:`BagError` unless ``p`` can be a bag; True for a ROS 1 bag file."""
    if not p.exists():
        raise BagError(f"{p}: no such bag (file or directory)")
    if p.is_dir():
        if not (p / "metadata.yaml").is_file():
            inside = sorted(x.name for x in p.iterdir())[:5]
            hint = f" (it holds {', '.join(inside)})" if inside else " (it is empty)"
            raise BagError(
                f"{p}: not a ROS 2 bag: the directory has no metadata.yaml{hint}; "
                "give the bag directory, a .bag file, or a .mcap / .db3 file"
            )
        return False
    suffix = p.suffix.lower()
    if suffix in (".mcap", ".db3"):
        return False
    if _head(p) == _ROS1_MAGIC:
        return True
    if suffix == ".bag":
        raise BagError(f"{p}: not a ROS 1 bag (no '#ROSBAG V2.0' header)")
    raise BagError(
        f"{p}: not a bag: expected a ROS 1 .bag file, a ROS 2 bag directory or a .mcap / .db3 file"
    )


class _Bag:
    """An open AnyReader with a deserializer that falls back to the Humble definitions."""

    def __init__(self, path: Path, read_path: Path) -> None:
        try:
            from rosbags.highlevel import AnyReader
            from rosbags.typesys import Stores, get_typestore
        except ImportError as exc:
            raise BagError(
                f"{path}: reading bags needs the rosbags package (pip install rosbags): {exc}"
            ) from exc
        self.path = path
        self.fallback = get_typestore(Stores.ROS2_HUMBLE)
        try:
            self.reader = AnyReader([read_path], default_typestore=self.fallback)
            self.reader.open()
        except Exception as exc:  # any failure here means a bad bag
            raise BagError(f"{path}: not a readable bag: {_describe(exc)}") from exc

    def close(self) -> None:
        try:
            self.reader.close()
        except Exception:  # closing a broken reader must not hide its error
            pass

    @property
    def kind(self) -> str:
        if not self.reader.is2:
            return "ROS 1"
        p = self.path
        if p.is_file():
            return "ROS 2 " + ("mcap" if p.suffix.lower() == ".mcap" else "sqlite3")
        names = [x.suffix for x in p.iterdir()]
        if ".mcap" in names:
            return "ROS 2 mcap"
        if ".db3" in names:
            return "ROS 2 sqlite3"
        return "ROS 2"

    def deserialize(self, raw: bytes, msgtype: str) -> Any:
        if self.reader.is2 and msgtype not in self.reader.typestore.types:
            return self.fallback.deserialize_cdr(raw, msgtype)
        return self.reader.deserialize(raw, msgtype)

    def messages(self, connections: list[Any]) -> Any:
        """(connection, time ns, message) for ``connections`` in time order."""
        if not connections:
            return
        conn = None
        try:
            for conn, ns, raw in self.reader.messages(connections=connections):
                yield conn, int(ns), self.deserialize(raw, conn.msgtype)
        except BagError:
            raise
        except Exception as exc:  # a truncated or corrupt file
            where = f" (reading {conn.topic})" if conn is not None else ""
            raise BagError(f"{self.path}: corrupt bag{where}: {_describe(exc)}") from exc


def _quat_yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def analyze_bag(
    path: str | os.PathLike[str],
    *,
    odom_topic: str = "/odom",
    path_topic: str = "/global_path",
    scan_topic: str = "/scan",
    goal_topic: str = "/goal",
    tf_topic: str = "/tf",
    map_topic: str = "/map",
) -> BagAnalysis:
    """Analyse the bag at ``path`` (see the module docs). Raises :class:`BagError`."""
    p = Path(path)
    ros1 = _check_bag_path(p)
    with tempfile.TemporaryDirectory(prefix="hp-bag-") as tmp:
        read_path = p
        if ros1 and p.suffix != ".bag":
            # rosbags tells ROS 1 bags by their name: read another name through a link.
            read_path = Path(tmp) / "bag.bag"
            read_path.symlink_to(p.resolve())
        bag = _Bag(p, read_path)
        try:
            return _analyze(
                bag, odom_topic, path_topic, scan_topic, goal_topic, tf_topic, map_topic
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
) -> BagAnalysis:
    reader = bag.reader
    try:
        start_ns = int(reader.start_time) if reader.message_count else 0
        # Rounded to us: ROS 2 readers report one nanosecond more than the span.
        duration = round(max(0, int(reader.duration)) / 1e9, 6) if reader.message_count else 0.0
        conns = list(reader.connections)
    except Exception as exc:  # any failure here means an unreadable bag
        raise BagError(f"{bag.path}: not a readable bag: {_describe(exc)}") from exc
    topics: dict[str, tuple[str, int]] = {}
    for c in conns:
        typ, n = topics.get(c.topic, (normalize_msgtype(c.msgtype), 0))
        topics[c.topic] = (typ, n + max(0, int(c.msgcount)))
    wanted = {
        odom_topic: (_ODOM,),
        path_topic: (_PATH,),
        scan_topic: (_SCAN,),
        goal_topic: (_GOAL,),
    }
    effect = {
        odom_topic: "nothing to analyse",
        path_topic: "path_points, replans are null; time_to_goal from the first /odom",
        scan_topic: "min_obstacle_distance is null",
        goal_topic: "the goal marker is the end of the last path",
    }
    missing: list[str] = []
    notes: list[str] = []
    use: dict[str, list[Any]] = {}
    for topic, types in wanted.items():
        cs = [c for c in conns if c.topic == topic]
        good = [c for c in cs if normalize_msgtype(c.msgtype) in types]
        if not cs:
            missing.append(topic)
            notes.append(f"{topic} ({types[0]}) missing: {effect[topic]}")
        elif not good:
            missing.append(topic)
            notes.append(
                f"{topic} has type {normalize_msgtype(cs[0].msgtype)}, expected {types[0]}: "
                f"{effect[topic]}"
            )
        use[topic] = good
    if not use[odom_topic]:
        present = ", ".join(f"{k} ({v[0]})" for k, v in sorted(topics.items())) or "none"
        raise BagError(
            f"{bag.path}: no {odom_topic} topic of type {_ODOM}: cannot compute the driven "
            f"distance or time to goal (topics in the bag: {present}; missing: "
            f"{', '.join(missing)})"
        )

    odom_ns: list[int] = []
    odom_xy: list[tuple[float, float]] = []
    odom_frame = ""
    path_ns: list[int] = []
    paths: list[NDArray[np.float64]] = []
    path_frame: str | None = None
    goal: tuple[float, float] | None = None
    scans = 0
    min_range = math.inf
    map_conns = [c for c in conns if c.topic == map_topic and normalize_msgtype(c.msgtype) == _MAP]
    map_data: NDArray[np.int8] | None = None
    map_geometry: tuple[float, float, float] | None = None
    all_conns = [c for cs in use.values() for c in cs] + map_conns
    for conn, ns, msg in bag.messages(all_conns):
        topic = conn.topic
        if topic == odom_topic:
            pos = msg.pose.pose.position
            odom_ns.append(ns)
            odom_xy.append((float(pos.x), float(pos.y)))
            if not odom_frame:
                odom_frame = _frame(msg.header.frame_id)
        elif topic == scan_topic:
            scans += 1
            r = np.asarray(msg.ranges, dtype=np.float64)
            ok = np.isfinite(r) & (r > 0.0) & (r >= msg.range_min) & (r <= msg.range_max)
            if np.any(ok):
                min_range = min(min_range, float(np.min(r[ok])))
        elif topic == path_topic:
            path_ns.append(ns)
            pts = np.array(
                [(pp.pose.position.x, pp.pose.position.y) for pp in msg.poses], dtype=np.float64
            ).reshape(-1, 2)
            paths.append(pts)
            frame = _frame(msg.header.frame_id)
            if not frame and msg.poses:
                frame = _frame(msg.poses[0].header.frame_id)
            path_frame = frame or path_frame
        elif topic == goal_topic:
            goal = (float(msg.pose.position.x), float(msg.pose.position.y))
        elif topic == map_topic:
            info = msg.info
            cells = np.asarray(msg.data, dtype=np.int8)
            if info.width * info.height == cells.size and cells.size and info.resolution > 0:
                map_data = cells.reshape(int(info.height), int(info.width))
                o = info.origin.position
                map_geometry = (float(o.x), float(o.y), float(info.resolution))
    if not odom_ns:
        raise BagError(f"{bag.path}: {odom_topic} has no messages: nothing to analyse")

    t_ns = np.asarray(odom_ns, dtype=np.int64)
    xy = np.asarray(odom_xy, dtype=np.float64).reshape(-1, 2)
    distance = float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) if len(xy) > 1 else 0.0
    t0 = path_ns[0] if path_ns else int(t_ns[0])
    final = xy[-1]
    near = (np.hypot(xy[:, 0] - final[0], xy[:, 1] - final[1]) <= ARRIVAL_RADIUS) & (t_ns >= t0)
    time_to_goal = (int(t_ns[int(np.argmax(near))]) - t0) / 1e9 if np.any(near) else None
    if path_ns and time_to_goal is None:
        notes.append("no /odom after the first path: time_to_goal is null")
    if use[scan_topic] and not math.isfinite(min_range):
        notes.append(f"{scan_topic}: {scans} scans but no valid range")
    if goal is None and paths and len(paths[-1]):
        goal = (float(paths[-1][-1, 0]), float(paths[-1][-1, 1]))

    plot_xy = xy
    if paths and path_frame and odom_frame and path_frame != odom_frame:
        aligned = _to_frame(bag, conns, tf_topic, path_frame, odom_frame, t_ns, xy)
        if aligned is None:
            notes.append(
                f"odometry (frame {odom_frame}) drawn as is over the paths (frame {path_frame}):"
                f" no {path_frame} -> {odom_frame} transform on {tf_topic}"
            )
        else:
            plot_xy = aligned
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
    )


def _to_frame(
    bag: _Bag,
    conns: list[Any],
    tf_topic: str,
    parent: str,
    child: str,
    t_ns: NDArray[np.int64],
    xy: NDArray[np.float64],
) -> NDArray[np.float64] | None:
    """``xy`` (in ``child``) in ``parent`` through the latest ``parent -> child`` transform on
    ``tf_topic`` at each time (the first one before it), or None if there is none."""
    cs = [c for c in conns if c.topic == tf_topic and normalize_msgtype(c.msgtype) in _TF]
    rows: list[tuple[int, float, float, float]] = []
    for _conn, ns, msg in bag.messages(cs):
        for tf in msg.transforms:
            if _frame(tf.header.frame_id) == parent and _frame(tf.child_frame_id) == child:
                tr = tf.transform.translation
                rows.append((ns, float(tr.x), float(tr.y), _quat_yaw(tf.transform.rotation)))
    if not rows:
        return None
    tfs = np.asarray(rows, dtype=np.float64)
    tf_ns = np.asarray([r[0] for r in rows], dtype=np.int64)
    i = np.clip(np.searchsorted(tf_ns, t_ns, side="right") - 1, 0, len(rows) - 1)
    c, s = np.cos(tfs[i, 3]), np.sin(tfs[i, 3])
    out = np.empty_like(xy)
    out[:, 0] = tfs[i, 1] + c * xy[:, 0] - s * xy[:, 1]
    out[:, 1] = tfs[i, 2] + s * xy[:, 0] + c * xy[:, 1]
    return out


# ---------------------------------------------------------------------------------- report


def _fmt(v: float | int | None, unit: str, digits: int = 3) -> str:
    if v is None:
        return "- (n/a)"
    if isinstance(v, int):
        return f"{v}"
    return f"{v:.{digits}f} {unit}".rstrip()


def format_report(a: BagAnalysis, *, png: Path | None = None) -> str:
    """The text ``bag analyze`` prints."""
    n = a.topic_names
    lines = [
        f"{'bag':<22} {a.bag} ({a.kind}, {a.duration:.2f} s)",
        f"{'topics':<22} " + ", ".join(f"{k} {v[1]}" for k, v in a.topics.items()),
        f"{'missing topics':<22} " + (", ".join(a.missing_topics) or "none"),
        f"{'path points':<22} {_fmt(a.path_points, '')}"
        + (f"  (last of {len(a.paths)} {n['path']} messages)" if a.paths else ""),
        f"{'distance':<22} {_fmt(a.distance, 'm')}  ({len(a.odom_xy)} {n['odom']} messages)",
        f"{'time to goal':<22} {_fmt(a.time_to_goal, 's')}",
        f"{'min obstacle distance':<22} {_fmt(a.min_obstacle_distance, 'm')}",
        f"{'replans':<22} {_fmt(a.replans, '')}",
    ]
    lines += [f"{'note':<22} {note}" for note in a.notes]
    if png is not None:
        lines.append(f"{'trajectory png':<22} {png}")
    return "\n".join(lines)


__all__ = [
    "ARRIVAL_RADIUS",
    "BagAnalysis",
    "analyze_bag",
    "format_report",
    "normalize_msgtype",
]

"""The seed's run analysis on a bag, and a PNG of the driven trajectory over the plans.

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
"""

from __future__ import annotations

import io
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.bag.record import BagError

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


# ---------------------------------------------------------------------------------- PNG

_PATH_RGB = (31, 97, 199)
_ODOM_RGB = (235, 110, 0)
_START_RGB = (20, 150, 60)
_GOAL_RGB = (210, 30, 40)
_GRID_RGB = (228, 231, 236)
_TEXT_RGB = (40, 40, 40)


def _nice_step(target: float) -> float:
    """The smallest of 1, 2, 5 x 10^k at least ``target``."""
    if target <= 0 or not math.isfinite(target):
        return 1.0
    k = math.floor(math.log10(target))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10**k >= target - 1e-12:
            return m * 10**k
    return 10.0 ** (k + 1)


def _font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError, ValueError):
        return ImageFont.load_default()


def _draw_map(
    img: Any,
    cells: NDArray[np.int8],
    geometry: tuple[float, float, float],
    box: tuple[float, float, float, float],
    px: Any,
) -> None:
    """Paste an occupancy grid (occupied dark, unknown light grey, free untouched) into
    ``box`` of ``img``, where ``px`` maps world metres to image pixels."""
    from PIL import Image

    ox, oy, res = geometry
    h = cells.shape[0]
    grey = np.full(cells.shape, 255, dtype=np.uint8)
    grey[cells < 0] = 236
    occ = cells >= 50
    grey[occ] = 95
    grey[(cells > 0) & ~occ] = 215
    alpha = np.where(grey < 255, 255, 0).astype(np.uint8)
    src = Image.fromarray(np.dstack([grey, grey, grey, alpha])[::-1].copy(), "RGBA")
    # Image pixel (u, v) -> map pixel (col, row of the flipped grid), an affine map.
    (u0, v0), (u1, _) = px(ox, oy + h * res), px(ox + res, oy + h * res)
    k = (u1 - u0) or 1.0  # image pixels per cell
    x0, y0, x1, y1 = (int(round(v)) for v in box)
    size = (max(1, x1 - x0), max(1, y1 - y0))
    data = (1.0 / k, 0.0, (x0 - u0) / k, 0.0, 1.0 / k, (y0 - v0) / k)
    tile = src.transform(size, Image.Transform.AFFINE, data, resample=Image.Resampling.NEAREST)
    img.paste(tile.convert("RGB"), (x0, y0), tile)


def _path_legend(n: int) -> str:
    if n <= 1:
        return "global path" if n else "global path (none)"
    return f"global path (last of {n}; earlier ones light)"


def _metres(v: float) -> str:
    return f"{v:g} m" if v >= 1 else f"{v * 100:g} cm"


def render_trajectory_png(
    a: BagAnalysis, out: str | os.PathLike[str], *, max_size: tuple[int, int] = (1000, 800)
) -> Path:
    """Draw the paths (blue; earlier plans light and thin, the last one wide), the odometry
    trajectory (orange, thinner, on top), start, end and goal markers, a ``/map`` if the bag
    has one, a metre grid and a scale bar; written atomically to ``out``."""
    from PIL import Image, ImageDraw

    from planner.fileio import write_bytes_atomic

    ss = 2  # drawn at twice the size, then downsampled: smooth lines
    groups = [a.plot_xy, *a.paths]
    if a.goal_xy is not None:
        groups.append(np.asarray([a.goal_xy], dtype=np.float64))
    pts = np.vstack([g for g in groups if len(g)])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if not len(pts):
        pts = np.zeros((1, 2))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    span = np.maximum(hi - lo, 1.0)
    span = span + 2.0 * max(0.3, 0.08 * float(span.max()))
    lo, hi = centre - 0.5 * span, centre + 0.5 * span

    pad_l, pad_r, pad_b, head = 56, 24, 40, 86
    max_w, max_h = max_size
    scale = min((max_w - pad_l - pad_r) / span[0], (max_h - head - pad_b) / span[1])
    plot_w, plot_h = int(round(span[0] * scale)), int(round(span[1] * scale))
    width = max(plot_w + pad_l + pad_r, 640)
    height = plot_h + head + pad_b
    x_off = pad_l + (width - pad_l - pad_r - plot_w) // 2

    img = Image.new("RGB", (width * ss, height * ss), (255, 255, 255))
    d = ImageDraw.Draw(img)
    f_small, f_text, f_title = _font(11 * ss), _font(13 * ss), _font(15 * ss)

    def px(x: float, y: float) -> tuple[float, float]:
        return (
            (x_off + (x - lo[0]) * scale) * ss,
            (head + (hi[1] - y) * scale) * ss,
        )

    def line(xy: NDArray[np.float64], rgb: tuple[int, int, int], w: int) -> None:
        if len(xy) >= 2:
            d.line([px(x, y) for x, y in xy], fill=rgb, width=w * ss, joint="curve")
        elif len(xy) == 1:
            dot(float(xy[0, 0]), float(xy[0, 1]), w, rgb)

    def dot(x: float, y: float, r: float, rgb: tuple[int, int, int], edge: Any = None) -> None:
        cx, cy = px(x, y)
        d.ellipse(
            (cx - r * ss, cy - r * ss, cx + r * ss, cy + r * ss),
            fill=rgb,
            outline=edge,
            width=ss if edge else 0,
        )

    # Plot frame, metre grid with labels.
    x0, y0 = px(lo[0], hi[1])
    x1, y1 = px(hi[0], lo[1])
    step = _nice_step(70.0 / scale)
    gx = math.ceil(lo[0] / step) * step
    while gx <= hi[0] + 1e-9:
        a_, _ = px(gx, 0.0)
        d.line([(a_, y0), (a_, y1)], fill=_GRID_RGB, width=ss)
        label = f"{gx:g}"
        tw = d.textlength(label, font=f_small)
        d.text((a_ - tw / 2, y1 + 4 * ss), label, fill=(110, 110, 110), font=f_small)
        gx += step
    gy = math.ceil(lo[1] / step) * step
    while gy <= hi[1] + 1e-9:
        _, b_ = px(0.0, gy)
        d.line([(x0, b_), (x1, b_)], fill=_GRID_RGB, width=ss)
        label = f"{gy:g}"
        tw = d.textlength(label, font=f_small)
        d.text((x0 - tw - 6 * ss, b_ - 7 * ss), label, fill=(110, 110, 110), font=f_small)
        gy += step
    if a.map_data is not None and a.map_geometry is not None:
        _draw_map(img, a.map_data, a.map_geometry, (x0, y0, x1, y1), px)
        d = ImageDraw.Draw(img)
    d.rectangle((x0, y0, x1, y1), outline=(150, 150, 150), width=ss)
    frame = a.path_frame or a.odom_frame or "?"
    d.text(
        (x1 - d.textlength(f"x, y in m ({frame})", font=f_small), y1 + 20 * ss),
        f"x, y in m ({frame})",
        fill=(110, 110, 110),
        font=f_small,
    )

    # Paths (earlier plans thin, the last one bold), trajectory, markers.
    for path in a.paths[:-1]:
        line(path, (150, 180, 225), 2)
    if a.paths:
        line(a.paths[-1], _PATH_RGB, 5)
    line(a.plot_xy, _ODOM_RGB, 2)
    sx, sy = a.plot_xy[0]
    ex, ey = a.plot_xy[-1]
    dot(float(ex), float(ey), 5, _ODOM_RGB, (60, 60, 60))
    dot(float(sx), float(sy), 7, _START_RGB, (255, 255, 255))
    if a.goal_xy is not None:
        gx_, gy_ = px(*a.goal_xy)
        r = 9 * ss
        d.ellipse((gx_ - r, gy_ - r, gx_ + r, gy_ + r), outline=_GOAL_RGB, width=3 * ss)
        d.line([(gx_ - r, gy_), (gx_ + r, gy_)], fill=_GOAL_RGB, width=2 * ss)
        d.line([(gx_, gy_ - r), (gx_, gy_ + r)], fill=_GOAL_RGB, width=2 * ss)

    # Scale bar, bottom left inside the plot.
    bar = _nice_step(0.18 * span[0])
    if bar * scale > 0.4 * plot_w:
        bar = _nice_step(0.08 * span[0])
    bx0, by = x0 + 14 * ss, y1 - 16 * ss
    bx1 = bx0 + bar * scale * ss
    label = _metres(bar)
    tw = d.textlength(label, font=f_text)
    d.rectangle(
        (bx0 - 8 * ss, by - 24 * ss, max(bx1, bx0 + tw) + 8 * ss, by + 8 * ss),
        fill=(255, 255, 255),
        outline=(200, 200, 200),
        width=ss,
    )
    d.line([(bx0, by), (bx1, by)], fill=(0, 0, 0), width=3 * ss)
    for bx in (bx0, bx1):
        d.line([(bx, by - 5 * ss), (bx, by + 5 * ss)], fill=(0, 0, 0), width=2 * ss)
    d.text(((bx0 + bx1) / 2 - tw / 2, by - 22 * ss), label, fill=(0, 0, 0), font=f_text)

    # Title and legend.
    title = f"{a.bag.name}  ({a.kind})"
    d.text((12 * ss, 8 * ss), title, fill=_TEXT_RGB, font=f_title)
    ttg = f"{a.time_to_goal:.2f} s" if a.time_to_goal is not None else "n/a"
    mod = f"{a.min_obstacle_distance:.2f} m" if a.min_obstacle_distance is not None else "n/a"
    summary = (
        f"distance {a.distance:.2f} m   time to goal {ttg}   min obstacle {mod}   "
        f"replans {a.replans if a.replans is not None else 'n/a'}   "
        f"path points {a.path_points if a.path_points is not None else 'n/a'}"
    )
    d.text((12 * ss, 30 * ss), summary, fill=_TEXT_RGB, font=f_text)
    lx, ly = 12.0 * ss, 60.0 * ss
    items: list[tuple[str, str, tuple[int, int, int]]] = [
        ("line", _path_legend(len(a.paths)), _PATH_RGB),
        ("line", "odometry trajectory", _ODOM_RGB),
        ("dot", "start", _START_RGB),
        ("dot", "end", _ODOM_RGB),
        ("goal", "goal", _GOAL_RGB),
    ]
    for kind, text, rgb in items:
        if kind == "line":
            d.line([(lx, ly), (lx + 24 * ss, ly)], fill=rgb, width=3 * ss)
            lx += 30 * ss
        elif kind == "dot":
            r = 6 * ss
            d.ellipse((lx, ly - r, lx + 2 * r, ly + r), fill=rgb, outline=(60, 60, 60), width=ss)
            lx += 2 * r + 6 * ss
        else:
            r = 7 * ss
            d.ellipse((lx, ly - r, lx + 2 * r, ly + r), outline=rgb, width=2 * ss)
            d.line([(lx, ly), (lx + 2 * r, ly)], fill=rgb, width=ss)
            d.line([(lx + r, ly - r), (lx + r, ly + r)], fill=rgb, width=ss)
            lx += 2 * r + 6 * ss
        d.text((lx, ly - 8 * ss), text, fill=_TEXT_RGB, font=f_text)
        lx += d.textlength(text, font=f_text) + 18 * ss

    img = img.resize((width, height), Image.Resampling.LANCZOS)
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=True)
    return write_bytes_atomic(out, buf.getvalue())


__all__ = [
    "ARRIVAL_RADIUS",
    "BagAnalysis",
    "analyze_bag",
    "format_report",
    "normalize_msgtype",
    "render_trajectory_png",
]

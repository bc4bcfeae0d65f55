"""A bag as a timeline to replay (ours or a real robot's): the robot's pose, velocity, laser
scans, global paths, goal and map over time, in one display frame.

Reads ``/odom`` (nav_msgs/Odometry, required), ``/scan`` (sensor_msgs/LaserScan), ``/tf`` and
``/tf_static`` (tf2_msgs/TFMessage, ROS 1 tf/tfMessage), ``/map`` (nav_msgs/OccupancyGrid,
the last one), paths (nav_msgs/Path on ``/global_path``, ``/plan``, ``/move_base/NavfnROS/plan``
or ``/move_base/GlobalPlanner/plan``) and ``/goal`` or ``/move_base_simple/goal``
(geometry_msgs/PoseStamped). The display frame is the paths' frame (else the map's, else the
odometry's); odometry poses are moved into it through the ``display -> odom`` transform in force
at each time (tf), if the bag has one.

Example (not run)::

    pb = read_playback("run.bag")
    i = pb.index_at(12.5)          # the odometry sample at t = 12.5 s
    x, y, yaw = pb.pose[i]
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

from planner.bag.frames import _frame, _laser_pose, _quat_yaw, _tf_rows
from planner.bag.reader import _Bag, _check_bag_path, normalize_msgtype
from planner.errors import BagError
from planner.types import LaserScan
from planner.world.grid import OccupancyGrid

_ODOM = "nav_msgs/msg/Odometry"
_PATH = "nav_msgs/msg/Path"
_SCAN = "sensor_msgs/msg/LaserScan"
_GOAL = "geometry_msgs/msg/PoseStamped"
_TF = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
_MAP = "nav_msgs/msg/OccupancyGrid"
PATH_TOPICS = ("/global_path", "/plan", "/move_base/NavfnROS/plan", "/move_base/GlobalPlanner/plan")
GOAL_TOPICS = ("/goal", "/move_base_simple/goal", "/move_base/current_goal")
COSTMAP_TOPICS = ("/global_costmap", "/move_base/global_costmap/costmap")
#: At most this many scans are kept (evenly thinned beyond; a long real-robot bag).
MAX_SCANS = 20_000


@dataclass
class Playback:
    """A bag's timeline (times in seconds from the bag's first message).

    Attributes:
        t: (T,) odometry times, s, increasing.
        pose: (T, 3) x, y [m], yaw [rad] in ``frame``.
        twist: (T, 2) forward speed [m/s] and yaw rate [rad/s] from the odometry.
        scan_t: (S,) scan times, s; ``scans[k]`` the scan at ``scan_t[k]``.
        laser: (x, y, yaw) of the laser in the robot's frame (tf, else zero).
        path_t: (P,) times of the paths; ``paths[k]`` (N, 2) in ``frame``.
        goal: the last goal (x, y) in ``frame``, else the end of the last path, else None.
        grid: the last ``/map``, or None.
        frame: the display frame's name.
        notes: what was missing or assumed, one line each.
        costmap: the last ``/global_costmap`` (or move_base's
            ``/move_base/global_costmap/costmap``) as an OccupancyGrid of costmap_2d's
            occupancy values (-1..100; :func:`planner.world.cost_translation.
            occupancy_to_costmap` gives the costs back), or None.
    """

    source: Path
    t: NDArray[np.float64]
    pose: NDArray[np.float64]
    twist: NDArray[np.float64]
    scan_t: NDArray[np.float64]
    scans: list[LaserScan]
    laser: tuple[float, float, float]
    path_t: NDArray[np.float64]
    paths: list[NDArray[np.float64]]
    goal: tuple[float, float] | None
    grid: OccupancyGrid | None
    frame: str
    notes: list[str] = field(default_factory=list)
    costmap: OccupancyGrid | None = None

    @property
    def duration(self) -> float:
        return float(self.t[-1]) if self.t.size else 0.0

    def index_at(self, t: float) -> int:
        """The last odometry sample at or before ``t`` (the first one before the start)."""
        return int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 1))

    def scan_at(self, t: float) -> LaserScan | None:
        if not self.scans:
            return None
        k = int(np.searchsorted(self.scan_t, t, side="right") - 1)
        return self.scans[k] if k >= 0 else None

    def path_at(self, t: float) -> NDArray[np.float64]:
        if not self.paths:
            return np.zeros((0, 2))
        k = int(np.searchsorted(self.path_t, t, side="right") - 1)
        return self.paths[k] if k >= 0 else np.zeros((0, 2))

    def replans_at(self, t: float) -> int:
        return max(0, int(np.searchsorted(self.path_t, t, side="right")) - 1)

    def distance_to(self, i: int) -> float:
        """Driven distance [m] up to odometry sample ``i``."""
        xy = self.pose[: i + 1, :2]
        return float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) if len(xy) > 1 else 0.0


def _transform_poses(
    rows: list[tuple[int, str, str, float, float, float]],
    parent: str,
    child: str,
    t_ns: NDArray[np.int64],
    pose: NDArray[np.float64],
) -> NDArray[np.float64] | None:
    """(x, y, yaw) poses in ``child`` moved into ``parent`` by the transform in force at each
    time (the first one before it), or None without a ``parent -> child`` transform."""
    sel = [(r[0], r[3], r[4], r[5]) for r in rows if r[1] == parent and r[2] == child]
    if not sel:
        return None
    sel.sort(key=lambda r: r[0])
    tf = np.asarray([r[1:] for r in sel], dtype=np.float64)
    tf_ns = np.asarray([r[0] for r in sel], dtype=np.int64)
    i = np.clip(np.searchsorted(tf_ns, t_ns, side="right") - 1, 0, len(sel) - 1)
    c, s = np.cos(tf[i, 2]), np.sin(tf[i, 2])
    out = np.empty_like(pose)
    out[:, 0] = tf[i, 0] + c * pose[:, 0] - s * pose[:, 1]
    out[:, 1] = tf[i, 1] + s * pose[:, 0] + c * pose[:, 1]
    out[:, 2] = pose[:, 2] + tf[i, 2]
    return out


def read_playback(path: str | os.PathLike[str]) -> Playback:
    """Read a bag (ROS 1 ``.bag``, a ROS 2 folder, ``.mcap`` or ``.db3``) into a
    :class:`Playback`. Raises :class:`BagError` (unreadable bag, no odometry)."""
    p = Path(path)
    ros1 = _check_bag_path(p)
    with tempfile.TemporaryDirectory(prefix="hp-play-") as tmp:
        read_path = p
        if ros1 and p.suffix != ".bag":
            read_path = Path(tmp) / "bag.bag"
            read_path.symlink_to(p.resolve())
        bag = _Bag(p, read_path)
        try:
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                warnings.simplefilter("ignore", RuntimeWarning)
                return _read(bag)
        finally:
            bag.close()


def _read(bag: _Bag) -> Playback:
    reader = bag.reader
    try:
        start_ns = int(reader.start_time) if reader.message_count else 0
        conns = list(reader.connections)
    except Exception as exc:
        raise BagError(f"{bag.path}: not a valid bag: {exc}") from exc

    def of(topics: tuple[str, ...], types: tuple[str, ...]) -> list[Any]:
        return [c for c in conns if c.topic in topics and normalize_msgtype(c.msgtype) in types]

    odom_c = of(("/odom",), (_ODOM,))
    if not odom_c:
        present = ", ".join(sorted({c.topic for c in conns})) or "none"
        raise BagError(
            f"{bag.path}: no /odom topic of type {_ODOM}: nothing to replay "
            f"(topics in the bag: {present})"
        )
    scan_c = of(("/scan",), (_SCAN,))
    path_c = of(PATH_TOPICS, (_PATH,))
    goal_c = of(GOAL_TOPICS, (_GOAL,))
    map_c = of(("/map",), (_MAP,))
    cost_c = of(COSTMAP_TOPICS, (_MAP,))
    tf_c = of(("/tf", "/tf_static"), _TF)
    notes: list[str] = []
    odom_ns: list[int] = []
    odom: list[tuple[float, float, float, float, float]] = []
    odom_frame = base_frame = ""
    scan_ns: list[int] = []
    scans: list[LaserScan] = []
    scan_frame = ""
    path_ns: list[int] = []
    paths: list[NDArray[np.float64]] = []
    path_frame = ""
    goal: tuple[float, float] | None = None
    grid: OccupancyGrid | None = None
    costmap: OccupancyGrid | None = None
    map_frame = ""
    tf_rows: list[tuple[int, str, str, float, float, float]] = []
    topic = ""
    try:
        wanted = odom_c + scan_c + path_c + goal_c + map_c + cost_c + tf_c
        for conn, ns, msg in bag.messages(wanted):
            topic = conn.topic
            typ = normalize_msgtype(conn.msgtype)
            if typ == _ODOM:
                pp = msg.pose.pose
                tw = msg.twist.twist
                odom_ns.append(ns)
                odom.append(
                    (
                        float(pp.position.x),
                        float(pp.position.y),
                        _quat_yaw(pp.orientation),
                        float(tw.linear.x),
                        float(tw.angular.z),
                    )
                )
                if not odom_frame:
                    odom_frame = _frame(msg.header.frame_id)
                    base_frame = _frame(msg.child_frame_id)
            elif typ == _SCAN:
                scan_ns.append(ns)
                scan_frame = scan_frame or _frame(msg.header.frame_id)
                r = np.asarray(msg.ranges, dtype=np.float64)
                r = np.where(
                    np.isfinite(r) & (r >= msg.range_min) & (r <= msg.range_max), r, np.inf
                )
                scans.append(
                    LaserScan(
                        angle_min=float(msg.angle_min),
                        angle_max=float(msg.angle_max),
                        angle_increment=float(msg.angle_increment),
                        range_min=float(msg.range_min),
                        range_max=float(msg.range_max),
                        ranges=r,
                        stamp=(ns - start_ns) / 1e9,
                        frame_id=scan_frame or "base_scan",
                    )
                )
            elif typ == _PATH:
                path_ns.append(ns)
                pts = np.array(
                    [(q.pose.position.x, q.pose.position.y) for q in msg.poses], dtype=np.float64
                ).reshape(-1, 2)
                paths.append(pts)
                path_frame = _frame(msg.header.frame_id) or path_frame
            elif typ == _GOAL:
                g = (float(msg.pose.position.x), float(msg.pose.position.y))
                if all(math.isfinite(v) for v in g):
                    goal = g
            elif typ == _MAP:
                info = msg.info
                cells = np.asarray(msg.data, dtype=np.int8)
                if info.width * info.height == cells.size and cells.size and info.resolution > 0:
                    o = info.origin.position
                    og = OccupancyGrid(
                        cells.reshape(int(info.height), int(info.width)),
                        float(info.resolution),
                        (float(o.x), float(o.y), _quat_yaw(info.origin.orientation)),
                        source=f"{bag.path.name}:{topic}",
                    )
                    if topic == "/map":
                        grid = og
                        map_frame = _frame(msg.header.frame_id) or "map"
                    else:
                        costmap = og
            else:
                tf_rows.extend(_tf_rows(ns, msg))
    except BagError:
        raise
    except Exception as exc:
        raise BagError(f"{bag.path}: corrupt bag (a {topic} message): {exc}") from exc
    if not odom_ns:
        raise BagError(f"{bag.path}: /odom has no messages: nothing to replay")
    t_ns = np.asarray(odom_ns, dtype=np.int64)
    arr = np.asarray(odom, dtype=np.float64).reshape(-1, 5)
    order = np.argsort(t_ns, kind="stable")
    t_ns, arr = t_ns[order], arr[order]
    ok = np.all(np.isfinite(arr), axis=1)
    if not np.all(ok):
        notes.append(f"/odom: {int(np.sum(~ok))} messages with non-finite values ignored")
        t_ns, arr = t_ns[ok], arr[ok]
    if not t_ns.size:
        raise BagError(f"{bag.path}: /odom has no finite poses: nothing to replay")
    pose = arr[:, :3]
    frame = path_frame or map_frame or odom_frame
    if frame and odom_frame and frame != odom_frame:
        moved = _transform_poses(tf_rows, frame, odom_frame, t_ns, pose)
        if moved is None:
            notes.append(
                f"no {frame} -> {odom_frame} transform on /tf: the odometry is drawn as is"
            )
        else:
            pose = moved
    if not scans:
        notes.append("no /scan: no laser drawn")
    laser = _laser_pose(tf_rows, base_frame, scan_frame) if scans else None
    if scans and laser is None:
        notes.append(
            f"no {base_frame or 'base'} -> {scan_frame or 'laser'} transform: the "
            "laser is drawn at the robot's centre"
        )
    if goal is None and paths and len(paths[-1]):
        goal = (float(paths[-1][-1, 0]), float(paths[-1][-1, 1]))
    if grid is None:
        notes.append("no /map: drawn over the current map")
    if costmap is not None and grid is not None and not _same_cells(costmap, grid):
        notes.append(
            "the costmap is not on /map's cells (size, resolution or origin differ): not drawn"
        )
        costmap = None
    s_ns = np.asarray(scan_ns, dtype=np.int64)
    if len(scans) > MAX_SCANS:
        keep = np.unique(np.linspace(0, len(scans) - 1, MAX_SCANS).round().astype(np.int64))
        scans = [scans[int(k)] for k in keep]
        s_ns = s_ns[keep]
        notes.append(f"/scan thinned to {MAX_SCANS} scans")
    return Playback(
        source=bag.path,
        t=(t_ns - start_ns).astype(np.float64) / 1e9,
        pose=pose,
        twist=arr[:, 3:5],
        scan_t=(s_ns - start_ns).astype(np.float64) / 1e9,
        scans=scans,
        laser=laser or (0.0, 0.0, 0.0),
        path_t=(np.asarray(path_ns, dtype=np.int64) - start_ns).astype(np.float64) / 1e9,
        paths=paths,
        goal=goal,
        grid=grid,
        frame=frame,
        notes=notes,
        costmap=costmap,
    )


def _same_cells(a: OccupancyGrid, b: OccupancyGrid) -> bool:
    """Whether two grids cover the same cells (shape, resolution and origin within 1e-9 m)."""
    ga, gb = a.geometry, b.geometry
    return (
        a.data.shape == b.data.shape
        and abs(ga.resolution - gb.resolution) <= 1e-9
        and abs(ga.origin_x - gb.origin_x) <= 1e-9
        and abs(ga.origin_y - gb.origin_y) <= 1e-9
    )

"""Thin rospy adapters over :mod:`planner`: the three ROS 1 nodes of the hybrid stack.

Nothing here plans, steers or simulates: the nodes convert messages, read parameters and call
:mod:`planner.planning.astar`, :mod:`planner.world.costmap`, :mod:`planner.control.controller`,
:mod:`planner.control.kinematics`,
:mod:`planner.sim.lidar` and :mod:`planner.world.obstacles`. rospy and the message packages are
imported only inside the node classes, so the pure helpers at the top (parameter mapping,
costmap translation, geometry) load and test without ROS.

Nodes (launch names as in the exported YAML; the scripts live in
``ros/hybrid_planner_ros/nodes/``):

``astar_global`` (:class:`GlobalPlannerNode`)
    Subscribes ``map`` (latched nav_msgs/OccupancyGrid), ``move_base_simple/goal`` and
    ``goal`` (geometry_msgs/PoseStamped), ``replan`` (std_msgs/Empty) and ``scan``; reads the
    robot pose from TF (``map`` -> ``base_link``). Publishes ``global_path`` (nav_msgs/Path in
    ``map``, latched) and ``global_costmap`` (the inflated costmap as an OccupancyGrid through
    costmap_2d's translation table: 254 -> 100, 253 -> 99, 1..252 -> 1..98, 255 -> -1).
    Replans on a new goal or map at once, and on ``replan`` requests, a laser-blocked path
    (``replan_on_block``) or ``planner_frequency`` at most once per ``min_replan_interval``.
    Replans other than for a new goal plan on the map plus the latest laser points.

``apf_local`` (:class:`LocalPlannerNode`)
    Subscribes ``global_path``, ``scan``, ``odom`` and ``map`` (for the planned clearance
    behind ``adaptive_rho0``); runs one :class:`~planner.control.controller.ApfController` step per
    scan and publishes ``cmd_vel`` (geometry_msgs/Twist), the forces as
    visualization_msgs/MarkerArray arrows on ``apf/forces`` (attractive green, repulsive red,
    total blue, lookahead point yellow) and its state on ``apf/status`` (std_msgs/String:
    ``running``, ``reached``, ``stuck``, ``no_path``, ``idle``). When the stuck detector
    fires it widens the lookahead for a while and publishes ``replan``.

``sim_robot`` (:class:`SimRobotNode`)
    A Stage-like simulator of one scenario: integrates the received ``cmd_vel`` with
    :class:`~planner.control.kinematics.DiffDriveRobot` (velocity and acceleration limits; a
    command older
    than ``~cmd_timeout`` stops the robot), moves the dynamic obstacles, ray-casts the laser
    and checks collisions against the true map and the obstacles. Publishes ``clock`` (so
    ``use_sim_time`` works), ``map`` (latched), ``scan``, ``odom``, ``tf`` (``map`` ->
    ``odom`` -> ``base_link``), ``tf_static`` (``base_link`` -> ``base_scan``),
    ``sim/obstacles`` (MarkerArray) and ``sim/status`` (std_msgs/String, latched:
    ``running: ...``, ``reached: ...``, ``collision: ...``, ``timeout: ...``). It never runs
    the APF itself.

Parameters: each node reads the whole parameter tree from the exported ROS 1 YAML layout
(``{astar_global: ..., inflation_layer: ..., apf_local: ..., sim_robot: ...}`` loaded at the
launch root): its own section from its private namespace (``~weight``, ``~att_gain``, ...)
and the others by relative name (``inflation_layer/inflation_radius``,
``apf_local/robot_radius``), so a launch root ``<rosparam command="load" file=...>`` puts
every value in place and the inflation layer keeps its own namespace ``inflation_layer``
(read by ``astar_global``). Keys that are not in the tree are ignored (extras such as
``~scenario``). ``astar_global`` and ``apf_local`` poll their parameters every 0.5 s
(``rospy.get_param``) and apply changes through :func:`planner.config.params.with_values`; a
rejected value (out of range, wrong type, against a cross-field rule) is logged once and the
previous value stays. So ``rosparam set /apf_local/max_speed 0.1`` takes effect within half a
second; this polling stands in for a dynamic_reconfigure server.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.config.params import (
    NODE_GLOBAL,
    NODE_LOCAL,
    NODE_SIM,
    NODES,
    Params,
    changed_sections,
    iter_params,
    with_values,
)
from planner.errors import ParameterError, PlannerError
from planner.types import Pose2D, Twist2D, wrap_angle
from planner.world.grid import OccupancyGrid

#: Seconds between two parameter polls.
PARAM_POLL_PERIOD = 0.5

# --------------------------------------------------------------------------------------------
# Pure helpers (no ROS needed)
# --------------------------------------------------------------------------------------------


def _translation_table() -> NDArray[np.int8]:
    """costmap_2d's cost -> occupancy table (Costmap2DPublisher)."""
    lut = np.zeros(256, dtype=np.int8)
    lut[0] = 0
    for i in range(1, 253):
        lut[i] = 1 + (97 * (i - 1)) // 251
    lut[253] = 99
    lut[254] = 100
    lut[255] = -1
    return lut


COST_TRANSLATION: NDArray[np.int8] = _translation_table()


def costmap_to_occupancy(cost: NDArray[np.uint8]) -> NDArray[np.int8]:
    """Costmap values (0..255) as OccupancyGrid values for RViz's costmap colour scheme."""
    out: NDArray[np.int8] = COST_TRANSLATION[np.asarray(cost, dtype=np.uint8)]
    return out


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw`` about +z."""
    return (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rad) of a quaternion (its rotation about +z)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def compose(a: Pose2D, b: Pose2D) -> Pose2D:
    """``a * b``: pose ``b`` given in frame ``a``, expressed in ``a``'s parent frame."""
    c, s = math.cos(a.theta), math.sin(a.theta)
    return Pose2D(a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, wrap_angle(a.theta + b.theta))


def path_yaws(path: NDArray[np.float64], final_yaw: float | None = None) -> NDArray[np.float64]:
    """Heading of each path point: along the next segment (the last keeps the previous one,
    or ``final_yaw`` when given)."""
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    n = p.shape[0]
    yaws = np.zeros(n)
    if n >= 2:
        d = np.diff(p, axis=0)
        yaws[:-1] = np.arctan2(d[:, 1], d[:, 0])
        yaws[-1] = yaws[-2]
    if final_yaw is not None and n:
        yaws[-1] = final_yaw
    return yaws


def _node_keys() -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {n: {} for n in NODES}
    for info in iter_params():
        out[info.node][info.name] = info.path
    return out


NODE_KEYS: dict[str, dict[str, str]] = _node_keys()


def overrides_from_namespaces(namespaces: Mapping[str, Any]) -> dict[str, Any]:
    """``{node: {key: value}}`` as read from the parameter server -> ``{section.name: value}``.

    Keys that are not in the parameter tree (a node's extra settings) and bodies that are
    not mappings are ignored."""
    out: dict[str, Any] = {}
    for node, keys in NODE_KEYS.items():
        body = namespaces.get(node)
        if not isinstance(body, Mapping):
            continue
        for key, value in body.items():
            path = keys.get(str(key))
            if path is not None:
                out[path] = value
    return out


def apply_overrides(base: Params, values: Mapping[str, Any]) -> tuple[Params, list[str]]:
    """Apply ``{section.name: value}`` over ``base``; values that fail validation (alone or
    against the rest of the tree) are skipped and described in the returned list."""
    if not values:
        return base, []
    try:
        return with_values(base, values), []
    except ParameterError:
        pass
    out = base
    rejected: list[str] = []
    for path, value in values.items():
        try:
            out = with_values(out, {path: value})
        except ParameterError as exc:
            rejected.append(f"{path} = {value!r} rejected: {exc}")
    return out, rejected


@dataclass
class ParamUpdate:
    """What one poll of the parameter server changed."""

    params: Params
    changed: set[str] = field(default_factory=set)
    applied: dict[str, Any] = field(default_factory=dict)
    rejected: list[str] = field(default_factory=list)


class ParamWatcher:
    """Tracks the values last read from the parameter server and applies only the ones that
    changed since, so a rejected value is reported once rather than on every poll."""

    def __init__(self, base: Params) -> None:
        self.params = base
        self._seen: dict[str, Any] = {}

    def update(self, namespaces: Mapping[str, Any]) -> ParamUpdate:
        overrides = overrides_from_namespaces(namespaces)
        fresh = {k: v for k, v in overrides.items() if k not in self._seen or self._seen[k] != v}
        self._seen.update(fresh)
        if not fresh:
            return ParamUpdate(self.params)
        new, rejected = apply_overrides(self.params, fresh)
        changed = changed_sections(self.params, new)
        applied = {
            k: v for k, v in fresh.items() if not any(r.startswith(k + " ") for r in rejected)
        }
        self.params = new
        return ParamUpdate(new, changed, applied, rejected)


def grid_with_points(
    grid: OccupancyGrid,
    points: NDArray[np.float64] | None,
    *,
    keep_xy: tuple[float, float] | None = None,
) -> OccupancyGrid:
    """``grid`` with the cells under ``points`` (M, 2) marked occupied (an obstacle layer),
    except the cell at ``keep_xy`` (the robot's own cell: noise next to it must not trap the
    start)."""
    if points is None or points.shape[0] == 0:
        return grid
    data = grid.data.copy()
    geo = grid.geometry
    ix, iy = geo.world_to_grid(points)
    ok = geo.in_bounds(ix, iy)
    data[iy[ok], ix[ok]] = 100
    if keep_xy is not None:
        rx, ry = (int(v) for v in geo.world_to_grid(np.asarray(keep_xy, dtype=np.float64)))
        if bool(geo.in_bounds(rx, ry)):
            data[ry, rx] = grid.data[ry, rx]
    return OccupancyGrid(data, resolution=grid.resolution, origin=grid.origin, source=grid.source)


def _round7(v: float) -> float:
    """Undo float32 rounding of a message field (0.05000000074505806 -> 0.05)."""
    return float(f"{float(v):.7g}")


# --------------------------------------------------------------------------------------------
# Message conversion (ROS message classes are passed in or imported lazily)
# --------------------------------------------------------------------------------------------


def grid_from_msg(msg: Any) -> OccupancyGrid:
    """nav_msgs/OccupancyGrid -> :class:`OccupancyGrid` (row 0 at the origin, as both use)."""
    info = msg.info
    w, h = int(info.width), int(info.height)
    data = np.asarray(msg.data, dtype=np.int8).ravel()
    if data.size != w * h:
        raise ValueError(f"map data has {data.size} cells, expected {w} x {h}")
    o = info.origin
    q = o.orientation
    yaw = quaternion_to_yaw(q.x, q.y, q.z, q.w) if (q.x, q.y, q.z, q.w) != (0, 0, 0, 0) else 0.0
    return OccupancyGrid(
        data.reshape(h, w),
        resolution=_round7(info.resolution),
        origin=(float(o.position.x), float(o.position.y), yaw),
        source="ros:/map",
    )


def fill_grid_msg(
    msg: Any, data: NDArray[np.int8], grid: OccupancyGrid, stamp: Any, frame: str
) -> Any:
    """Fill a nav_msgs/OccupancyGrid with ``data`` (H, W) placed like ``grid``."""
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.info.map_load_time = stamp
    msg.info.resolution = grid.resolution
    msg.info.width = grid.width
    msg.info.height = grid.height
    msg.info.origin.position.x = grid.origin[0]
    msg.info.origin.position.y = grid.origin[1]
    qx, qy, qz, qw = yaw_to_quaternion(grid.origin[2])
    o = msg.info.origin.orientation
    o.x, o.y, o.z, o.w = qx, qy, qz, qw
    msg.data = np.ascontiguousarray(data, dtype=np.int8).ravel().tolist()
    return msg


def fill_pose(pose_msg: Any, x: float, y: float, yaw: float) -> Any:
    """Set a geometry_msgs/Pose from (x, y, yaw)."""
    pose_msg.position.x = float(x)
    pose_msg.position.y = float(y)
    pose_msg.position.z = 0.0
    qx, qy, qz, qw = yaw_to_quaternion(float(yaw))
    q = pose_msg.orientation
    q.x, q.y, q.z, q.w = qx, qy, qz, qw
    return pose_msg


def pose_from_msg(pose_msg: Any) -> Pose2D:
    """geometry_msgs/Pose -> :class:`Pose2D`."""
    q = pose_msg.orientation
    return Pose2D(
        float(pose_msg.position.x),
        float(pose_msg.position.y),
        quaternion_to_yaw(q.x, q.y, q.z, q.w),
    )


def pose_from_transform(tf_msg: Any) -> Pose2D:
    """geometry_msgs/TransformStamped -> :class:`Pose2D` of the child frame in the parent."""
    t = tf_msg.transform.translation
    q = tf_msg.transform.rotation
    return Pose2D(float(t.x), float(t.y), quaternion_to_yaw(q.x, q.y, q.z, q.w))


def path_from_msg(msg: Any) -> tuple[NDArray[np.float64], float | None]:
    """nav_msgs/Path -> ((N, 2) points, yaw of the last pose or None if the path is empty)."""
    pts = np.array(
        [(p.pose.position.x, p.pose.position.y) for p in msg.poses], dtype=np.float64
    ).reshape(-1, 2)
    if not msg.poses:
        return pts, None
    return pts, pose_from_msg(msg.poses[-1].pose).theta


def scan_from_msg(msg: Any) -> Any:
    """sensor_msgs/LaserScan -> :class:`planner.types.LaserScan`."""
    from planner.types import LaserScan

    return LaserScan(
        angle_min=float(msg.angle_min),
        angle_max=float(msg.angle_max),
        angle_increment=float(msg.angle_increment),
        range_min=_round7(msg.range_min),
        range_max=_round7(msg.range_max),
        ranges=np.asarray(msg.ranges, dtype=np.float64),
        stamp=msg.header.stamp.to_sec(),
        frame_id=msg.header.frame_id,
    )


# --------------------------------------------------------------------------------------------
# Shared node plumbing
# --------------------------------------------------------------------------------------------


def read_namespaces(rospy: Any, own: str) -> dict[str, Any]:
    """The four parameter sections from the server: ``own`` from ``~``, the others by relative
    name (resolved in the node's namespace)."""
    out: dict[str, Any] = {}
    for node in NODES:
        name = "~" if node == own else node
        try:
            value = rospy.get_param(name, {})
        except Exception:  # noqa: BLE001 - a lost master must not kill the poll
            value = {}
        out[node] = value if isinstance(value, Mapping) else {}
    return out


class _ParamNode:
    """Parameter reading and polling shared by the nodes."""

    own: str = NODE_GLOBAL

    def _init_params(self, rospy: Any, base: Params) -> Params:
        self._rospy = rospy
        self._watch = ParamWatcher(base)
        upd = self._watch.update(read_namespaces(rospy, self.own))
        for r in upd.rejected:
            rospy.logwarn("parameter %s", r)
        return upd.params

    def _poll(self) -> ParamUpdate:
        upd = self._watch.update(read_namespaces(self._rospy, self.own))
        for r in upd.rejected:
            self._rospy.logwarn("parameter %s (keeping the previous value)", r)
        if upd.changed:
            shown = ", ".join(f"{k.rsplit('.', 1)[-1]}={v!r}" for k, v in upd.applied.items())
            self._rospy.loginfo("parameters changed: %s", shown)
        return upd

    def _start_poll_thread(self, apply: Any) -> None:
        """Poll in wall time (a paused simulation must not stop parameter changes)."""

        def loop() -> None:
            while not self._rospy.is_shutdown():
                time.sleep(PARAM_POLL_PERIOD)
                try:
                    upd = self._poll()
                    if upd.changed:
                        apply(upd)
                except Exception as exc:  # noqa: BLE001 - keep polling whatever happens
                    self._rospy.logwarn_throttle(5.0, "parameter poll failed: %s", exc)

        threading.Thread(target=loop, name="param-poll", daemon=True).start()


class _Tf:
    """A 2-D view of TF: ``lookup(target, source)`` -> pose of ``source`` in ``target``."""

    def __init__(self) -> None:
        import tf2_ros

        self._tf2 = tf2_ros
        self.buffer = tf2_ros.Buffer()
        self.listener = tf2_ros.TransformListener(self.buffer)

    def lookup(self, target: str, source: str, stamp: Any = None, timeout: float = 0.0) -> Any:
        import rospy

        if not source or source == target:
            return Pose2D(0.0, 0.0, 0.0)
        t = stamp if stamp is not None else rospy.Time(0)
        try:
            tf = self.buffer.lookup_transform(target, source, t, rospy.Duration(timeout))
        except self._tf2.TransformException:
            if stamp is None:
                return None
            try:  # too new or too old for the buffer: take the latest
                tf = self.buffer.lookup_transform(target, source, rospy.Time(0))
            except self._tf2.TransformException:
                return None
        return pose_from_transform(tf)


# --------------------------------------------------------------------------------------------
# astar_global
# --------------------------------------------------------------------------------------------


class GlobalPlannerNode(_ParamNode):
    """The A* global planner node (see the module doc)."""

    own = NODE_GLOBAL

    def __init__(self) -> None:
        import rospy
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
        from nav_msgs.msg import Path
        from sensor_msgs.msg import LaserScan as LaserScanMsg
        from std_msgs.msg import Empty

        self.rospy = rospy
        self.Path, self.PoseStamped, self.GridMsg = Path, PoseStamped, OccupancyGridMsg
        self.params = self._init_params(rospy, Params())
        self.global_frame = str(rospy.get_param("~global_frame", "map"))
        self.robot_frame = str(rospy.get_param("~robot_base_frame", "base_link"))
        self.lock = threading.RLock()
        self.grid: OccupancyGrid | None = None
        self.planner: Any = None
        self.goal: NDArray[np.float64] | None = None
        self.goal_yaw: float | None = None
        self.tracker: Any = None
        self.hits: NDArray[np.float64] | None = None
        self.last_replan = -math.inf
        self.pending: str | None = None
        self.replans = 0
        self.tf = _Tf()
        self.path_pub = rospy.Publisher("global_path", Path, queue_size=1, latch=True)
        self.costmap_pub = rospy.Publisher(
            "global_costmap", OccupancyGridMsg, queue_size=1, latch=True
        )
        rospy.Subscriber("map", OccupancyGridMsg, self._on_map, queue_size=1)
        rospy.Subscriber("move_base_simple/goal", PoseStamped, self._on_goal, queue_size=1)
        rospy.Subscriber("goal", PoseStamped, self._on_goal, queue_size=1)
        rospy.Subscriber("replan", Empty, self._on_replan, queue_size=5)
        rospy.Subscriber("scan", LaserScanMsg, self._on_scan, queue_size=1)
        rospy.Timer(rospy.Duration(0.1), self._tick)
        self._start_poll_thread(self._apply_params)
        rospy.loginfo(
            "astar_global ready: weight %.2f, inflation %.2f m, replan interval %.1f s",
            self.params.global_planner.weight,
            self.params.costmap.inflation_radius,
            self.params.global_planner.min_replan_interval,
        )

    # ------------------------------------------------------------ inputs

    def _on_map(self, msg: Any) -> None:
        try:
            grid = grid_from_msg(msg)
        except ValueError as exc:
            self.rospy.logerr("bad map: %s", exc)
            return
        with self.lock:
            self.grid = grid
            self._rebuild()
            self.rospy.loginfo("map %d x %d at %.3f m", grid.width, grid.height, grid.resolution)
            if self.goal is not None:
                self._replan("map")

    def _rebuild(self) -> None:
        from planner.planning.astar import GlobalPlanner
        from planner.sim.simulator import build_costmap, planner_options

        assert self.grid is not None
        costmap = build_costmap(self.grid, self.params)
        self.planner = GlobalPlanner(costmap, planner_options(self.params))
        msg = fill_grid_msg(
            self.GridMsg(),
            costmap_to_occupancy(costmap.cost),
            self.grid,
            self.rospy.Time.now(),
            self.global_frame,
        )
        self.costmap_pub.publish(msg)

    def _on_goal(self, msg: Any) -> None:
        pose = pose_from_msg(msg.pose)
        frame = msg.header.frame_id.lstrip("/")
        if frame and frame != self.global_frame:
            tf = self.tf.lookup(self.global_frame, frame, timeout=0.5)
            if tf is None:
                self.rospy.logwarn("goal ignored: no transform %s -> %s", frame, self.global_frame)
                return
            pose = compose(tf, pose)
        with self.lock:
            self.goal = np.array([pose.x, pose.y])
            self.goal_yaw = pose.theta
            self.rospy.loginfo("new goal (%.2f, %.2f, %.2f rad)", pose.x, pose.y, pose.theta)
            self.tracker = None
            self._replan("goal_changed")

    def _on_replan(self, _msg: Any) -> None:
        with self.lock:
            if self.pending is None:
                self.pending = "requested"

    def _on_scan(self, msg: Any) -> None:
        sensor = self.tf.lookup(self.global_frame, msg.header.frame_id, msg.header.stamp, 0.05)
        if sensor is None:
            return
        hits = scan_from_msg(msg).points_world(sensor)
        with self.lock:
            self.hits = hits

    def _apply_params(self, upd: ParamUpdate) -> None:
        from planner.sim.simulator import planner_options

        with self.lock:
            old = self.params
            self.params = upd.params
            if self.grid is None:
                return
            if "costmap" in upd.changed or old.robot.robot_radius != upd.params.robot.robot_radius:
                self._rebuild()
            elif "global_planner" in upd.changed:
                self.planner = self.planner.with_options(planner_options(upd.params))
            else:
                return
            if self.goal is not None:
                self._replan("params")

    # ------------------------------------------------------------ planning

    def robot_pose(self) -> Pose2D | None:
        pose: Pose2D | None = self.tf.lookup(self.global_frame, self.robot_frame, timeout=0.2)
        return pose

    def _tick(self, _event: Any) -> None:
        with self.lock:
            if self.goal is None or self.planner is None:
                return
            gp = self.params.global_planner
            now = self.rospy.Time.now().to_sec()
            since = now - self.last_replan
            pose = self.tf.lookup(self.global_frame, self.robot_frame)
            if pose is not None:
                d_goal = math.hypot(pose.x - self.goal[0], pose.y - self.goal[1])
                if d_goal <= self.params.local_planner.xy_goal_tolerance:
                    self.pending = None  # arrived: nothing to replan
                    return
                if self.tracker is not None:
                    self.tracker.update((pose.x, pose.y), window=1.0)
            reason = None
            if self.pending is not None and since >= gp.min_replan_interval:
                reason = self.pending
            elif gp.planner_frequency > 0 and since >= max(
                1.0 / gp.planner_frequency, gp.min_replan_interval
            ):
                reason = "periodic"
            elif gp.replan_on_block and since >= gp.min_replan_interval and self._path_blocked():
                reason = "blocked"
            if reason is not None:
                self.pending = None
                self._replan(reason)

    def _path_blocked(self) -> bool:
        from planner.world.geometry import any_point_near_polyline

        if self.tracker is None or self.hits is None or self.hits.shape[0] == 0:
            return False
        ahead = self.tracker.remaining(self.params.global_planner.blocked_path_horizon)
        return bool(
            any_point_near_polyline(
                np.ascontiguousarray(self.hits),
                np.ascontiguousarray(ahead),
                self.params.robot.robot_radius,
            )
        )

    def _replan(self, reason: str) -> None:
        from planner.control.controller import PathTracker
        from planner.planning.astar import GlobalPlanner
        from planner.sim.simulator import build_costmap, planner_options

        if self.goal is None or self.planner is None or self.grid is None:
            return
        pose = self.robot_pose()
        if pose is None:
            self.rospy.logwarn_throttle(
                2.0, "no transform %s -> %s yet", self.global_frame, self.robot_frame
            )
            self.pending = self.pending or reason
            return
        self.last_replan = self.rospy.Time.now().to_sec()
        planner = self.planner
        if reason not in ("goal_changed", "map", "params") and self.hits is not None:
            seen = grid_with_points(self.grid, self.hits, keep_xy=(pose.x, pose.y))
            planner = GlobalPlanner(build_costmap(seen, self.params), planner_options(self.params))
        try:
            plan = planner.create_plan(pose, self.goal)
        except PlannerError as exc:
            self.rospy.logwarn("planning (%s) failed: %s: %s", reason, type(exc).__name__, exc)
            if reason == "goal_changed" or self.tracker is None:
                self._publish_path(np.zeros((0, 2)))
            return
        if reason not in ("goal_changed", "map"):
            self.replans += 1
        self.tracker = PathTracker(plan.path)
        self._publish_path(plan.path)
        self.rospy.loginfo(
            "plan (%s): %.2f m, %d points, %d expansions, %.1f ms",
            reason,
            plan.length,
            len(plan.path),
            plan.expansions,
            1e3 * plan.planning_time,
        )

    def _publish_path(self, path: NDArray[np.float64]) -> None:
        now = self.rospy.Time.now()
        msg = self.Path()
        msg.header.stamp = now
        msg.header.frame_id = self.global_frame
        yaws = path_yaws(path, self.goal_yaw)
        for (x, y), yaw in zip(path, yaws, strict=True):
            ps = self.PoseStamped()
            ps.header = msg.header
            fill_pose(ps.pose, x, y, yaw)
            msg.poses.append(ps)
        self.path_pub.publish(msg)


# --------------------------------------------------------------------------------------------
# apf_local
# --------------------------------------------------------------------------------------------


class LocalPlannerNode(_ParamNode):
    """The APF local planner node (see the module doc)."""

    own = NODE_LOCAL

    def __init__(self) -> None:
        import rospy
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
        from nav_msgs.msg import Odometry, Path
        from sensor_msgs.msg import LaserScan as LaserScanMsg
        from std_msgs.msg import Empty, String
        from visualization_msgs.msg import Marker, MarkerArray

        from planner.control.controller import ApfController, GoalChecker, StuckDetector

        self.rospy = rospy
        self.Twist, self.Empty, self.String = Twist, Empty, String
        self.Marker, self.MarkerArray = Marker, MarkerArray
        self.params = p = self._init_params(rospy, Params())
        self.global_frame = str(rospy.get_param("~global_frame", "map"))
        self.robot_frame = str(rospy.get_param("~robot_base_frame", "base_link"))
        self.use_goal_yaw = bool(rospy.get_param("~use_goal_yaw", True))
        self.force_scale = float(rospy.get_param("~force_scale", 0.25))
        self.lock = threading.RLock()
        self.controller = ApfController(p.local_planner, p.robot)
        lp, rp = p.local_planner, p.recovery
        self.goal_checker = GoalChecker(lp.xy_goal_tolerance, lp.yaw_goal_tolerance)
        self.stuck = StuckDetector(rp.stuck_speed, rp.stuck_time, rp.stuck_progress)
        self.stuck_events = 0
        self.goal: NDArray[np.float64] | None = None
        self.goal_yaw: float | None = None
        self.active = False
        self.state = "idle"
        self.odom: tuple[Pose2D, Twist2D, str] | None = None
        self.truth: NDArray[np.float64] | None = None
        self.grid: OccupancyGrid | None = None
        self.last_t: float | None = None
        self.sensor_offset: dict[str, Pose2D] = {}
        self.tf = _Tf()
        self.cmd_pub = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        self.forces_pub = rospy.Publisher("apf/forces", MarkerArray, queue_size=1)
        self.replan_pub = rospy.Publisher("replan", Empty, queue_size=1)
        self.status_pub = rospy.Publisher("apf/status", String, queue_size=1, latch=True)
        rospy.Subscriber("map", OccupancyGridMsg, self._on_map, queue_size=1)
        rospy.Subscriber("global_path", Path, self._on_path, queue_size=1)
        rospy.Subscriber("odom", Odometry, self._on_odom, queue_size=1)
        rospy.Subscriber("scan", LaserScanMsg, self._on_scan, queue_size=1)
        self._set_state("idle")
        self._start_poll_thread(self._apply_params)
        rospy.loginfo(
            "apf_local ready: att_gain %.2f, rep_gain %.2f, rho0 %.2f m, max_speed %.2f m/s",
            lp.att_gain,
            lp.rep_gain,
            lp.rho0,
            lp.max_speed,
        )

    def _set_state(self, state: str, message: str = "") -> None:
        if state != self.state or message:
            self.state = state
            self.status_pub.publish(self.String(data=f"{state}: {message}" if message else state))

    # ------------------------------------------------------------ inputs

    def _on_map(self, msg: Any) -> None:
        from planner.world.edt import distance_to_features

        try:
            grid = grid_from_msg(msg)
        except ValueError:
            return
        occ = grid.data >= self.params.costmap.lethal_threshold
        with self.lock:
            self.grid = grid
            self.truth = distance_to_features(occ, resolution=grid.resolution)

    def _clearance(self, path: NDArray[np.float64]) -> NDArray[np.float64] | None:
        if self.grid is None or self.truth is None:
            return None
        ix, iy = self.grid.world_to_grid(path)
        ix = np.clip(ix, 0, self.grid.width - 1)
        iy = np.clip(iy, 0, self.grid.height - 1)
        out: NDArray[np.float64] = self.truth[iy, ix] - 0.5 * self.grid.resolution
        return out

    def _on_path(self, msg: Any) -> None:
        path, yaw = path_from_msg(msg)
        with self.lock:
            if path.shape[0] == 0:
                self.active = False
                self.controller.reset()
                self._stop()
                self._set_state("no_path")
                return
            goal = path[-1].copy()
            goal_yaw = yaw if self.use_goal_yaw else None
            new_goal = (
                self.goal is None
                or float(np.hypot(*(goal - self.goal))) > 1e-6
                or goal_yaw != self.goal_yaw
            )
            if new_goal:
                self.goal_checker.reset()
                self.stuck.reset()
                self.stuck_events = 0
            elif not self.active and self.state == "reached":
                return  # a replan of the goal already reached
            self.goal, self.goal_yaw = goal, goal_yaw
            self.controller.set_plan(
                path, goal=goal, goal_yaw=goal_yaw, clearance=self._clearance(path)
            )
            self.active = True
            self._set_state("running")

    def _on_odom(self, msg: Any) -> None:
        pose = pose_from_msg(msg.pose.pose)
        tw = Twist2D(float(msg.twist.twist.linear.x), float(msg.twist.twist.angular.z))
        self.odom = (pose, tw, msg.header.frame_id.lstrip("/"))

    def _apply_params(self, upd: ParamUpdate) -> None:
        with self.lock:
            p = self.params = upd.params
            self.controller.set_params(p.local_planner, p.robot)
            lp, rp = p.local_planner, p.recovery
            self.goal_checker.xy_tol = lp.xy_goal_tolerance
            self.goal_checker.yaw_tol = lp.yaw_goal_tolerance
            self.stuck.speed, self.stuck.window, self.stuck.progress = (
                rp.stuck_speed,
                rp.stuck_time,
                rp.stuck_progress,
            )

    # ------------------------------------------------------------ control

    def _stop(self) -> None:
        self.cmd_pub.publish(self.Twist())

    def _sensor_pose(self, pose: Pose2D, frame: str) -> Pose2D:
        frame = frame.lstrip("/")
        off = self.sensor_offset.get(frame)
        if off is None:
            found = self.tf.lookup(self.robot_frame, frame, timeout=0.05)
            if found is None:
                return pose  # assume the sensor at the base until TF has it
            off = self.sensor_offset[frame] = found
        return compose(pose, off)

    def _on_scan(self, msg: Any) -> None:
        with self.lock:
            if not self.active or self.odom is None or self.goal is None:
                return
            odom_pose, twist, odom_frame = self.odom
            to_map = self.tf.lookup(self.global_frame, odom_frame or "odom")
            pose = compose(to_map, odom_pose) if to_map is not None else odom_pose
            scan = scan_from_msg(msg)
            t = scan.stamp
            dt = self.params.local_planner.dt if self.last_t is None else t - self.last_t
            if not 1e-4 <= dt <= 0.5:
                dt = self.params.local_planner.dt
            self.last_t = t
            if self.goal_checker.is_goal_reached(pose, self.goal, self.goal_yaw):
                self.active = False
                self._stop()
                self._set_state("reached", f"goal reached at ({pose.x:.2f}, {pose.y:.2f})")
                self.rospy.loginfo("goal reached at (%.2f, %.2f)", pose.x, pose.y)
                return
            hits = scan.points_world(self._sensor_pose(pose, scan.frame_id))
            cmd = self.controller.compute_velocity_commands(
                pose,
                twist,
                scan,
                dt=dt,
                t_now=t,
                goal_reached_xy=self.goal_checker.xy_reached,
                obstacle_points=hits,
                beam_increment=scan.angle_increment,
            )
            out = self.Twist()
            out.linear.x = cmd.twist.v
            out.angular.z = cmd.twist.w
            self.cmd_pub.publish(out)
            self._publish_forces(pose, cmd, msg.header.stamp)
            rp = self.params.recovery
            if rp.stuck_detection and self.stuck.update(t, pose, twist.v):
                self.stuck_events += 1
                if self.stuck_events >= rp.max_stuck_replans:
                    self.active = False
                    self._stop()
                    self._set_state("stuck", f"gave up after {self.stuck_events} stuck events")
                    return
                self.controller.boost_lookahead(
                    t, rp.stuck_time, rp.escape_lookahead_gain, rp.escape_rep_scale
                )
                self.replan_pub.publish(self.Empty())
                self.rospy.logwarn(
                    "stuck at (%.2f, %.2f): replan requested (%d)",
                    pose.x,
                    pose.y,
                    self.stuck_events,
                )

    def _publish_forces(self, pose: Pose2D, cmd: Any, stamp: Any) -> None:
        from geometry_msgs.msg import Point

        arr = self.MarkerArray()
        colours = ((0.1, 0.8, 0.2), (0.9, 0.15, 0.1), (0.15, 0.35, 1.0))
        vectors = (cmd.forces.attractive, cmd.forces.repulsive, cmd.forces.total)
        names = ("attractive", "repulsive", "total")
        for k, (name, vec, rgb) in enumerate(zip(names, vectors, colours, strict=True)):
            m = self.Marker()
            m.header.stamp = stamp
            m.header.frame_id = self.global_frame
            m.ns = f"apf/{name}"
            m.id = k
            m.type = self.Marker.ARROW
            m.action = self.Marker.ADD
            m.pose.orientation.w = 1.0
            end = (pose.x + self.force_scale * vec[0], pose.y + self.force_scale * vec[1])
            m.points = [Point(pose.x, pose.y, 0.05), Point(end[0], end[1], 0.05)]
            m.scale.x, m.scale.y, m.scale.z = 0.03, 0.07, 0.08
            m.color.r, m.color.g, m.color.b, m.color.a = (*rgb, 1.0)
            arr.markers.append(m)
        la = self.Marker()
        la.header.stamp = stamp
        la.header.frame_id = self.global_frame
        la.ns = "apf/lookahead"
        la.id = 3
        la.type = self.Marker.SPHERE
        la.action = self.Marker.ADD
        fill_pose(la.pose, float(cmd.lookahead_point[0]), float(cmd.lookahead_point[1]), 0.0)
        la.scale.x = la.scale.y = la.scale.z = 0.08
        la.color.r, la.color.g, la.color.b, la.color.a = 1.0, 0.85, 0.1, 1.0
        arr.markers.append(la)
        self.forces_pub.publish(arr)


# --------------------------------------------------------------------------------------------
# sim_robot
# --------------------------------------------------------------------------------------------


def static_clearance(
    occupied: NDArray[np.bool_],
    grid: OccupancyGrid,
    truth: NDArray[np.float64],
    xy: tuple[float, float],
    window: float,
) -> float:
    """Distance (m) from a point to the nearest occupied cell (as a square): exact within
    ``window``, a lower bound from the centre-distance field beyond; 0 outside the map."""
    from planner.world.geometry import distance_to_cells

    geo = grid.geometry
    res = geo.resolution
    fx = (xy[0] - geo.origin_x) / res
    fy = (xy[1] - geo.origin_y) / res
    cx, cy = math.floor(fx), math.floor(fy)
    if not (0 <= cx < geo.width and 0 <= cy < geo.height):
        return 0.0
    d = float(distance_to_cells(occupied, fx, fy, math.ceil(window / res) + 1)) * res
    if d <= window:
        return d
    return max(window, float(truth[cy, cx]) - res)


class SimRobotNode(_ParamNode):
    """The simulated robot (see the module doc)."""

    own = NODE_SIM

    def __init__(self) -> None:
        import rospy
        from geometry_msgs.msg import PoseStamped, TransformStamped, Twist
        from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import LaserScan as LaserScanMsg
        from std_msgs.msg import String
        from tf2_msgs.msg import TFMessage
        from visualization_msgs.msg import Marker, MarkerArray

        from planner.control.kinematics import DiffDriveRobot
        from planner.sim.lidar import skip_field
        from planner.sim.scenario import load_scenario
        from planner.sim.simulator import laser_config, robot_limits
        from planner.world.edt import distance_to_features
        from planner.world.obstacles import DynamicObstacles

        self.rospy = rospy
        self.msgs = {
            "PoseStamped": PoseStamped,
            "TransformStamped": TransformStamped,
            "Odometry": Odometry,
            "Clock": Clock,
            "LaserScan": LaserScanMsg,
            "String": String,
            "TFMessage": TFMessage,
            "Marker": Marker,
            "MarkerArray": MarkerArray,
        }
        scenario = str(rospy.get_param("~scenario", ""))
        if not scenario:
            raise ValueError("sim_robot needs the private parameter ~scenario (a scenario YAML)")
        self.scenario = sc = load_scenario(scenario)
        self.params = p = self._init_params(rospy, sc.params)
        self.rtf = float(rospy.get_param("~real_time_factor", 1.0))
        if not (math.isfinite(self.rtf) and self.rtf > 0):
            raise ValueError(f"~real_time_factor must be positive, got {self.rtf!r}")
        self.cmd_timeout = float(rospy.get_param("~cmd_timeout", 0.5))
        self.publish_goal = bool(rospy.get_param("~publish_goal", False))
        self.frames = {
            "map": str(rospy.get_param("~global_frame", "map")),
            "odom": str(rospy.get_param("~odom_frame", "odom")),
            "base": str(rospy.get_param("~base_frame", "base_link")),
            "scan": str(rospy.get_param("~scan_frame", "base_scan")),
        }
        self.grid = sc.map.grid
        self.occupied = self.grid.data >= p.costmap.lethal_threshold
        self.truth = distance_to_features(self.occupied, resolution=self.grid.resolution)
        self.skip = skip_field(self.occupied)
        self.obstacles = DynamicObstacles(sc.obstacles)
        self.laser = laser_config(p)
        self.robot = DiffDriveRobot(sc.start, limits=robot_limits(p))
        self.rng = np.random.default_rng(p.simulation.seed)
        self.dt = p.local_planner.dt
        self.t = 0.0
        self.k = 0
        self.cmd = Twist2D()
        self.cmd_t = -math.inf
        self.cmd_lock = threading.Lock()
        self.goal: tuple[float, float] | None = None
        self.status = ""
        self.collided = False
        self.reached_reported = False
        self.pubs = {
            "clock": rospy.Publisher("clock", Clock, queue_size=10),
            "map": rospy.Publisher("map", OccupancyGridMsg, queue_size=1, latch=True),
            "odom": rospy.Publisher("odom", Odometry, queue_size=5),
            "tf": rospy.Publisher("tf", TFMessage, queue_size=10),
            "tf_static": rospy.Publisher("tf_static", TFMessage, queue_size=1, latch=True),
            "scan": rospy.Publisher("scan", LaserScanMsg, queue_size=5),
            "status": rospy.Publisher("sim/status", String, queue_size=5, latch=True),
            "obstacles": rospy.Publisher("sim/obstacles", MarkerArray, queue_size=1),
            "goal": rospy.Publisher("goal", PoseStamped, queue_size=1, latch=True),
        }
        rospy.Subscriber("cmd_vel", Twist, self._on_cmd, queue_size=1)
        rospy.Subscriber("goal", PoseStamped, self._on_goal, queue_size=1)
        rospy.Subscriber("move_base_simple/goal", PoseStamped, self._on_goal, queue_size=1)
        rospy.loginfo(
            "sim_robot: scenario %s, start (%.2f, %.2f), %d dynamic obstacles, dt %.3f s, "
            "real-time factor %.2f",
            sc.name,
            sc.start.x,
            sc.start.y,
            len(self.obstacles),
            self.dt,
            self.rtf,
        )

    # ------------------------------------------------------------ inputs

    def _on_cmd(self, msg: Any) -> None:
        with self.cmd_lock:
            self.cmd = Twist2D(float(msg.linear.x), float(msg.angular.z))
            self.cmd_t = self.t

    def _on_goal(self, msg: Any) -> None:
        self.goal = (float(msg.pose.position.x), float(msg.pose.position.y))
        self.reached_reported = False

    # ------------------------------------------------------------ outputs

    def _stamp(self) -> Any:
        return self.rospy.Time.from_sec(self.t)

    def _set_status(self, status: str, message: str) -> None:
        text = f"{status}: {message}"
        if status != self.status:
            self.rospy.loginfo("sim status %s", text)
        self.status = status
        self.pubs["status"].publish(self.msgs["String"](data=text))

    def _transform(self, parent: str, child: str, pose: Pose2D, stamp: Any) -> Any:
        tf = self.msgs["TransformStamped"]()
        tf.header.stamp = stamp
        tf.header.frame_id = parent
        tf.child_frame_id = child
        tf.transform.translation.x = pose.x
        tf.transform.translation.y = pose.y
        qx, qy, qz, qw = yaw_to_quaternion(pose.theta)
        r = tf.transform.rotation
        r.x, r.y, r.z, r.w = qx, qy, qz, qw
        return tf

    def _publish_static(self) -> None:
        from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg

        stamp = self._stamp()
        f = self.frames
        self.pubs["map"].publish(
            fill_grid_msg(OccupancyGridMsg(), self.grid.data, self.grid, stamp, f["map"])
        )
        off = Pose2D(self.laser.offset_x, 0.0, 0.0)
        self.pubs["tf_static"].publish(
            self.msgs["TFMessage"]([self._transform(f["base"], f["scan"], off, stamp)])
        )

    def _publish_state(self, scan: Any) -> None:
        stamp = self._stamp()
        f = self.frames
        pose, tw = self.robot.pose, self.robot.twist
        self.pubs["tf"].publish(
            self.msgs["TFMessage"](
                [
                    self._transform(f["map"], f["odom"], Pose2D(0.0, 0.0, 0.0), stamp),
                    self._transform(f["odom"], f["base"], pose, stamp),
                ]
            )
        )
        od = self.msgs["Odometry"]()
        od.header.stamp = stamp
        od.header.frame_id = f["odom"]
        od.child_frame_id = f["base"]
        fill_pose(od.pose.pose, pose.x, pose.y, pose.theta)
        od.twist.twist.linear.x = tw.v
        od.twist.twist.angular.z = tw.w
        self.pubs["odom"].publish(od)
        sm = self.msgs["LaserScan"]()
        sm.header.stamp = stamp
        sm.header.frame_id = f["scan"]
        sm.angle_min = scan.angle_min
        sm.angle_max = scan.angle_max
        sm.angle_increment = scan.angle_increment
        sm.time_increment = 0.0
        sm.scan_time = self.dt
        sm.range_min = scan.range_min
        sm.range_max = scan.range_max
        sm.ranges = scan.ranges.tolist()
        self.pubs["scan"].publish(sm)

    def _publish_obstacles(self) -> None:
        if not len(self.obstacles):
            return
        marker_cls = self.msgs["Marker"]
        arr = self.msgs["MarkerArray"]()
        xy = self.obstacles.positions(self.t)
        for k, ((x, y), r) in enumerate(zip(xy, self.obstacles.radii, strict=True)):
            m = marker_cls()
            m.header.stamp = self._stamp()
            m.header.frame_id = self.frames["map"]
            m.ns = "sim/obstacles"
            m.id = k
            m.type = marker_cls.CYLINDER
            m.action = marker_cls.ADD
            fill_pose(m.pose, float(x), float(y), 0.0)
            m.scale.x = m.scale.y = 2.0 * float(r)
            m.scale.z = 0.3
            m.color.r, m.color.g, m.color.b, m.color.a = 0.95, 0.55, 0.1, 0.9
            arr.markers.append(m)
        self.pubs["obstacles"].publish(arr)

    # ------------------------------------------------------------ the loop

    def clearance(self) -> float:
        """Clearance (m) of the robot's disc to the true map and the obstacles now."""
        pose = self.robot.pose
        r = self.params.robot.robot_radius
        c = static_clearance(self.occupied, self.grid, self.truth, (pose.x, pose.y), r + 0.5) - r
        if len(self.obstacles):
            d = np.hypot(*(self.obstacles.positions(self.t) - np.array([pose.x, pose.y])).T)
            c = min(c, float(np.min(d - self.obstacles.radii)) - r)
        return float(c)

    def scan(self) -> Any:
        from planner.sim.lidar import simulate_scan

        return simulate_scan(
            self.occupied,
            self.grid.geometry,
            self.robot.pose,
            self.laser,
            obstacles_xy=self.obstacles.positions(self.t),
            obstacles_r=self.obstacles.radii,
            rng=self.rng,
            stamp=self.t,
            distance_cells=self.skip,
        )

    def step(self) -> None:
        """One period: apply the latest command, move, then sense and publish."""
        with self.cmd_lock:
            fresh = self.t - self.cmd_t <= self.cmd_timeout + 1e-9
            cmd = self.cmd if fresh and not self.collided else Twist2D()
        if not self.collided:
            self.robot.step(cmd, self.dt)
        else:
            self.robot.twist = Twist2D()
        self.k += 1
        self.t = self.k * self.dt
        self.pubs["clock"].publish(self.msgs["Clock"](clock=self._stamp()))
        pose = self.robot.pose
        if not self.collided and self.clearance() < 0.0:
            self.collided = True
            self.robot.twist = Twist2D()
            self._set_status(
                "collision", f"robot at ({pose.x:.3f}, {pose.y:.3f}) hit at t={self.t:.2f} s"
            )
        if (
            not self.collided
            and self.goal is not None
            and not self.reached_reported
            and math.hypot(pose.x - self.goal[0], pose.y - self.goal[1])
            <= self.params.local_planner.xy_goal_tolerance
        ):
            self.reached_reported = True
            self._set_status(
                "reached", f"robot at ({pose.x:.3f}, {pose.y:.3f}) at t={self.t:.2f} s"
            )
        if (
            not self.collided
            and self.t >= self.params.simulation.time_limit
            and (self.status not in ("timeout", "reached"))
        ):
            self._set_status("timeout", f"time limit {self.params.simulation.time_limit:g} s")
        self._publish_state(self.scan())
        if self.k % max(1, round(0.2 / self.dt)) == 0:
            self._publish_obstacles()

    def spin(self) -> None:
        """Run in (scaled) wall time until shutdown."""
        rospy = self.rospy
        self.pubs["clock"].publish(self.msgs["Clock"](clock=self._stamp()))
        self._publish_static()
        self._publish_state(self.scan())
        self._set_status("running", f"scenario {self.scenario.name}")
        if self.publish_goal:
            g = self.scenario.goal
            self._publish_goal(g[0], g[1], g[2] if len(g) > 2 else 0.0)
        period = self.dt / self.rtf
        t0 = time.monotonic()
        last_status = 0.0
        while not rospy.is_shutdown():
            self.step()
            if self.t - last_status >= 1.0 and self.status == "running":
                last_status = self.t
                self._set_status("running", f"t={self.t:.1f} s")
            delay = t0 + self.k * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -1.0:  # fell far behind (the machine is busy): do not catch up
                t0 = time.monotonic() - self.k * period

    def _publish_goal(self, x: float, y: float, yaw: float) -> None:
        ps = self.msgs["PoseStamped"]()
        ps.header.stamp = self._stamp()
        ps.header.frame_id = self.frames["map"]
        fill_pose(ps.pose, x, y, yaw)
        self.goal = (x, y)
        self.pubs["goal"].publish(ps)


# --------------------------------------------------------------------------------------------
# Entry points (the scripts in ros/hybrid_planner_ros/nodes/ call these)
# --------------------------------------------------------------------------------------------


def _run(default_name: str, build: Any, argv: Sequence[str] | None) -> int:
    import sys

    import rospy

    rospy.myargv(list(sys.argv if argv is None else argv))
    rospy.init_node(default_name)
    try:
        node = build()
    except (ValueError, OSError) as exc:
        rospy.logfatal("%s: %s", default_name, exc)
        return 1
    if hasattr(node, "spin"):
        node.spin()
    else:
        rospy.spin()
    return 0


def main_global_planner(argv: Sequence[str] | None = None) -> int:
    return _run("astar_global_planner", GlobalPlannerNode, argv)


def main_local_planner(argv: Sequence[str] | None = None) -> int:
    return _run("apf_local_planner", LocalPlannerNode, argv)


def main_sim_robot(argv: Sequence[str] | None = None) -> int:
    return _run("sim_robot", SimRobotNode, argv)


__all__ = [
    "COST_TRANSLATION",
    "GlobalPlannerNode",
    "LocalPlannerNode",
    "ParamWatcher",
    "SimRobotNode",
    "apply_overrides",
    "costmap_to_occupancy",
    "grid_from_msg",
    "main_global_planner",
    "main_local_planner",
    "main_sim_robot",
    "overrides_from_namespaces",
]

"""ROS message <-> planner conversions, with no ROS needed to import (messages are passed in).

costmap_2d's cost -> occupancy translation (for RViz's costmap colour scheme), yaw <->
quaternion, 2-D pose composition, path headings, and nav_msgs/OccupancyGrid, Path,
geometry_msgs/Pose, TransformStamped and sensor_msgs/LaserScan to and from the planner's
types. Fields that ROS stores as float32 (resolution, scan ranges) are rounded back to 7
significant digits so that 0.05 stays 0.05.

Example (not run)::

    # map_msg: a nav_msgs/OccupancyGrid received from /map
    grid = grid_from_msg(map_msg)                 # nav_msgs/OccupancyGrid -> OccupancyGrid
    occ = costmap_to_occupancy(costmap.cost)      # 0..255 -> -1..100
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.types import LaserScan, Pose2D, wrap_angle
from planner.world.cost_translation import COST_TRANSLATION as COST_TRANSLATION
from planner.world.cost_translation import costmap_to_occupancy as costmap_to_occupancy
from planner.world.grid import OccupancyGrid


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


def _round7(v: float) -> float:
    """Undo float32 rounding of a message field (0.05000000074505806 -> 0.05)."""
    return float(f"{float(v):.7g}")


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


def fill_marker(
    msg: Any,
    *,
    stamp: Any,
    frame: str,
    ns: str,
    marker_id: int,
    marker_type: int,
    scale: tuple[float, float, float],
    rgba: tuple[float, float, float, float],
    xy: tuple[float, float] = (0.0, 0.0),
) -> Any:
    """Fill a visualization_msgs/Marker (action ADD) at ``xy`` (m, yaw 0) in ``frame``:
    ``scale`` (x, y, z) m and colour ``rgba`` in 0..1; returns ``msg``."""
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.ns = ns
    msg.id = int(marker_id)
    msg.type = marker_type
    msg.action = 0  # visualization_msgs/Marker.ADD
    fill_pose(msg.pose, xy[0], xy[1], 0.0)
    msg.scale.x, msg.scale.y, msg.scale.z = (float(v) for v in scale)
    msg.color.r, msg.color.g, msg.color.b, msg.color.a = (float(v) for v in rgba)
    return msg


def fill_polygon_stamped(
    msg: Any, points: NDArray[np.float64], stamp: Any, frame: str, point_cls: Any
) -> Any:
    """Fill a geometry_msgs/PolygonStamped with ``points`` (N, 2), m, in ``frame``
    (``point_cls`` is geometry_msgs/Point32)."""
    msg.header.stamp = stamp
    msg.header.frame_id = frame
    msg.polygon.points = [point_cls(float(x), float(y), 0.0) for x, y in points]
    return msg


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


def scan_from_msg(msg: Any) -> LaserScan:
    """sensor_msgs/LaserScan -> :class:`planner.types.LaserScan`."""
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

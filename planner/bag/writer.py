"""The rosbags writer behind :class:`planner.bag.record.BagRecorder`: the recorded topics and
their types, bag time, and the messages built and serialised for ROS 1 or ROS 2.

``rosbags`` is imported lazily inside :class:`_Backend`, so importing this module does not
need it. What each topic carries and when is described in :mod:`planner.bag.record`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from planner.bag.msgdefs import ros1_definition

#: Simulated ``t = 0`` in bag time (ns since the Unix epoch).
EPOCH_NS = 1_700_000_000 * 1_000_000_000

FRAME_MAP = "map"
FRAME_ODOM = "odom"
FRAME_BASE = "base_link"
FRAME_SCAN = "base_scan"

#: Topic -> message type (ROS 2 spelling; the ROS 1 writer stores ``pkg/Name``).
TOPICS: dict[str, str] = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/global_path": "nav_msgs/msg/Path",
    "/goal": "geometry_msgs/msg/PoseStamped",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/odom": "nav_msgs/msg/Odometry",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/map": "nav_msgs/msg/OccupancyGrid",
    "/global_costmap": "nav_msgs/msg/OccupancyGrid",
}
#: Topics written only when asked for (``BagRecorder(global_costmap=True)``).
OPTIONAL_TOPICS = frozenset({"/global_costmap"})
#: Latched topics (ROS 1 ``latching=1``, ROS 2 transient-local durability).
LATCHED = frozenset({"/tf_static", "/map", "/global_costmap"})
#: The ROS 1 caller id written into each connection header.
CALLERID = "/hybrid_planner"
_ROS1_TFMESSAGE = "geometry_msgs/TransformStamped[] transforms\n"


def _yaw_quaternion(theta: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``theta`` about +z."""
    return (0.0, 0.0, math.sin(0.5 * theta), math.cos(0.5 * theta))


def _stamp_ns(t: float) -> int:
    return EPOCH_NS + int(round(t * 1e9))


class _Backend:
    """One open rosbags writer plus the message classes of its typestore."""

    def __init__(
        self, staged: Path, storage: str, *, optional: frozenset[str] = frozenset()
    ) -> None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        self.ros1 = storage == "ros1"
        self.writer: Any
        if self.ros1:
            from rosbags.rosbag1 import Writer as Writer1

            ts = get_typestore(Stores.ROS1_NOETIC)
            if "tf2_msgs/msg/TFMessage" not in ts.types:
                ts.register(get_types_from_msg(_ROS1_TFMESSAGE, "tf2_msgs/msg/TFMessage"))
            self.writer = Writer1(staged)
        else:
            from rosbags.rosbag2 import StoragePlugin
            from rosbags.rosbag2 import Writer as Writer2

            ts = get_typestore(Stores.ROS2_HUMBLE)
            plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
            self.writer = Writer2(staged, version=8, storage_plugin=plugin)
        self.ts = ts
        self.T = ts.types
        self.topics = [t for t in TOPICS if t not in OPTIONAL_TOPICS or t in optional]
        self.seq: dict[str, int] = dict.fromkeys(self.topics, 0)
        self.writer.open()
        self.conns: dict[str, Any] = {}
        try:
            self._add_connections()
        except BaseException:
            self.writer.abort()
            raise

    def _add_connections(self) -> None:
        ts = self.ts
        for topic in self.topics:
            msgtype = TOPICS[topic]
            latched = topic in LATCHED
            if self.ros1:
                msgdef, md5 = ts.generate_msgdef(msgtype)
                installed = ros1_definition(msgtype)
                if installed is not None and installed[1] == md5:
                    msgdef = installed[0]  # genmsg's full text, as `rosbag record` writes it
                self.conns[topic] = self.writer.add_connection(
                    topic,
                    msgtype,
                    msgdef=msgdef,
                    md5sum=md5,
                    callerid=CALLERID,
                    latching=1 if latched else None,
                )
            else:
                self.conns[topic] = self.writer.add_connection(
                    topic, msgtype, typestore=ts, offered_qos_profiles=[_qos(latched)]
                )

    # ------------------------------------------------------------------ message building

    def time(self, ns: int) -> Any:
        return self.T["builtin_interfaces/msg/Time"](
            sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
        )

    def header(self, ns: int, frame: str, topic: str | None = None) -> Any:
        Header = self.T["std_msgs/msg/Header"]
        if self.ros1:
            seq = 0
            if topic is not None:
                seq = self.seq[topic]
                self.seq[topic] += 1
            return Header(seq=seq, stamp=self.time(ns), frame_id=frame)
        return Header(stamp=self.time(ns), frame_id=frame)

    def vector3(self, x: float, y: float, z: float) -> Any:
        return self.T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def quaternion(self, theta: float) -> Any:
        qx, qy, qz, qw = _yaw_quaternion(theta)
        return self.T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw)

    def pose(self, x: float, y: float, theta: float) -> Any:
        point = self.T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0)
        return self.T["geometry_msgs/msg/Pose"](position=point, orientation=self.quaternion(theta))

    def pose_stamped(
        self, ns: int, frame: str, x: float, y: float, theta: float, topic: str | None = None
    ) -> Any:
        return self.T["geometry_msgs/msg/PoseStamped"](
            header=self.header(ns, frame, topic), pose=self.pose(x, y, theta)
        )

    def twist(self, v: float, w: float) -> Any:
        return self.T["geometry_msgs/msg/Twist"](
            linear=self.vector3(v, 0.0, 0.0), angular=self.vector3(0.0, 0.0, w)
        )

    def transform(
        self, ns: int, parent: str, child: str, x: float, y: float, z: float, theta: float
    ) -> Any:
        tf = self.T["geometry_msgs/msg/Transform"](
            translation=self.vector3(x, y, z), rotation=self.quaternion(theta)
        )
        return self.T["geometry_msgs/msg/TransformStamped"](
            header=self.header(ns, parent), child_frame_id=child, transform=tf
        )

    def tf_message(self, transforms: list[Any]) -> Any:
        return self.T["tf2_msgs/msg/TFMessage"](transforms=transforms)

    # ------------------------------------------------------------------ writing

    def write(self, topic: str, ns: int, msg: Any) -> None:
        msgtype = TOPICS[topic]
        if self.ros1:
            data = self.ts.serialize_ros1(msg, msgtype)
        else:
            data = self.ts.serialize_cdr(msg, msgtype)
        self.writer.write(self.conns[topic], ns, data)

    def close(self) -> None:
        self.writer.close()

    def abort(self) -> None:
        self.writer.abort()


def _qos(latched: bool) -> Any:
    """The offered QoS of a topic: reliable, keep-last; transient-local for ``/tf_static``."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    zero = QosTime(0, 0)
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=1 if latched else 10,
        reliability=QosReliability.RELIABLE,
        durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        deadline=zero,
        lifespan=zero,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=zero,
        avoid_ros_namespace_conventions=False,
    )


__all__ = [
    "CALLERID",
    "EPOCH_NS",
    "FRAME_BASE",
    "FRAME_MAP",
    "FRAME_ODOM",
    "FRAME_SCAN",
    "LATCHED",
    "TOPICS",
]

"""A 2-D view of TF for the nodes (tf2_ros is imported when a node builds one).

Example (not run)::

    # inside a node (rospy.init_node done)
    tf = Tf()
    pose = tf.lookup("map", "base_link", timeout=0.2)   # Pose2D or None
"""

from __future__ import annotations

from typing import Any

from planner.ros1.conversions import pose_from_transform
from planner.types import Pose2D


class Tf:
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

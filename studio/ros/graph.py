"""The ROS 1 side of the studio's ROS mode, beside :class:`planner.ros1.bridge.RosBridge`: the
master's address, the nodes' parameters on the parameter server, ``/global_costmap`` values
back to costmap values, and an optional tf2 lookup (map -> odometry / laser frame).

Only :class:`Tf` imports rospy (when made); the rest runs without ROS.
"""

from __future__ import annotations

import contextlib
import math
import os
import socket
from collections.abc import Mapping
from typing import Any
from urllib.parse import urlsplit

import numpy as np
from numpy.typing import NDArray

from planner.config.params import NODES, ROBOT_NODES, Params
from planner.ros1.conversions import COST_TRANSLATION, pose_from_transform
from planner.ros1.params import apply_overrides, overrides_from_namespaces
from planner.types import Pose2D

#: Parameter nodes with live controls: the robot's file, which ``astar_global`` and
#: ``apf_local`` poll (not the simulated robot's ``simulation`` block).
ROS_NODES = ROBOT_NODES
DEFAULT_MASTER_URI = "http://localhost:11311"
DEFAULT_FORCE_SCALE = 0.25  # apf_local's ~force_scale: marker metres per force unit


def _occupancy_to_cost_lut() -> NDArray[np.uint8]:
    """Inverse of costmap_2d's cost -> occupancy table, indexed by the occupancy value as
    uint8 (-1 -> 255): 0 free, 1..98 -> the middle of their cost band, 99 inscribed (253),
    100 lethal (254), negative unknown (255), 101..127 lethal."""
    lut = np.zeros(256, dtype=np.uint8)
    costs = np.arange(1, 253)
    occ = COST_TRANSLATION[1:253].astype(np.int64)
    for v in range(1, 99):
        band = costs[occ == v]
        lut[v] = int(round(float(band.mean()))) if band.size else min(252, 1 + (v - 1) * 251 // 97)
    lut[99] = 253
    lut[100:128] = 254
    lut[128:256] = 255
    return lut


_OCC_TO_COST = _occupancy_to_cost_lut()


def occupancy_to_cost(data: NDArray[Any]) -> NDArray[np.uint8]:
    """A ``/global_costmap`` OccupancyGrid's values (0..100, -1) -> costmap values (0..255) for
    :func:`studio.layers.costmap_rgba`."""
    out: NDArray[np.uint8] = _OCC_TO_COST[np.asarray(data).astype(np.int8).view(np.uint8)]
    return out


def master_uri() -> str:
    return os.environ.get("ROS_MASTER_URI") or DEFAULT_MASTER_URI


def read_node_params(rospy: Any) -> dict[str, Any]:
    """The four node namespaces from the parameter server (``/astar_global``, ...)."""
    out: dict[str, Any] = {}
    for node in NODES:
        value = rospy.get_param(f"/{node}", {})
        out[node] = dict(value) if isinstance(value, Mapping) else {}
    return out


def params_from_namespaces(
    namespaces: Mapping[str, Any], base: Params
) -> tuple[Params, list[str], float]:
    """``{node: {key: value}}`` from the server over ``base`` -> (params, rejected values,
    apf_local's force_scale)."""
    params, rejected = apply_overrides(base, overrides_from_namespaces(namespaces))
    local = namespaces.get("apf_local")
    scale = DEFAULT_FORCE_SCALE
    if isinstance(local, Mapping):
        try:
            s = float(local.get("force_scale", DEFAULT_FORCE_SCALE))
            if math.isfinite(s) and s > 0:
                scale = s
        except (TypeError, ValueError):
            pass
    return params, rejected, scale


def master_reachable(master_uri: str, timeout: float = 1.0) -> bool:
    """True if something accepts TCP connections at the master URI's host and port."""
    try:
        url = urlsplit(master_uri)
        address = (url.hostname or "localhost", url.port or 11311)
        with socket.create_connection(address, timeout=timeout):
            return True
    except (OSError, ValueError):
        return False


# ============================================================================================
# TF (optional: map -> odom and map -> sensor frame)


class Tf:
    """A tf2 buffer and listener; :meth:`pose` is the latest ``source`` pose in ``target``."""

    def __init__(self) -> None:
        import rospy
        import tf2_ros

        self._rospy = rospy
        self._tf2 = tf2_ros
        self.buffer = tf2_ros.Buffer(cache_time=rospy.Duration(10.0))
        self.listener = tf2_ros.TransformListener(self.buffer)

    def restart(self) -> None:
        """Re-register the subscriptions (after the master came back)."""
        self.close()
        self.buffer.clear()
        self.listener = self._tf2.TransformListener(self.buffer)

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.listener.unregister()

    def pose(self, target: str, source: str) -> Pose2D | None:
        t, s = target.lstrip("/"), source.lstrip("/")
        if not s or t == s:
            return Pose2D(0.0, 0.0, 0.0)
        try:
            stamp = self._rospy.Time(0)
            if not self.buffer.can_transform(t, s, stamp):
                return None
            return pose_from_transform(self.buffer.lookup_transform_core(t, s, stamp))
        except Exception:  # any tf2 failure: no transform
            return None

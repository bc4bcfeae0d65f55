"""A UI-agnostic bridge to a live ROS 1 graph: the latest of each topic as plain numpy data.

Runs in any interpreter that imports rospy (``.venv-ros/bin/python``, see
``scripts/setup_ros.sh``). It joins the graph as an anonymous node, subscribes the stack's
topics and keeps only the latest message of each, converted to the project's types; a UI
polls :meth:`RosBridge.latest` (or one of the typed getters) at its own rate, and sends a goal
or changes node parameters through :meth:`RosBridge.send_goal` / :meth:`RosBridge.set_params`.

=================== ============================== ==========================================
topic               type                           kept as
=================== ============================== ==========================================
``/map``            nav_msgs/OccupancyGrid         :class:`planner.world.grid.OccupancyGrid`
``/global_costmap`` nav_msgs/OccupancyGrid         :class:`GridView` (values 0..100, -1)
``/global_costmap/  nav_msgs/OccupancyGrid         :class:`GridView`: astar_global's laser
obstacle_layer``                                   obstacle layer alone (100 marked, 0
                                                   free, -1 unknown)
``/sim/world``      nav_msgs/OccupancyGrid         :class:`planner.world.grid.OccupancyGrid`:
                                                   the simulated world (sim_robot, when it
                                                   differs from the map)
``/global_path``    nav_msgs/Path                  (N, 2) float64 array
``/odom``           nav_msgs/Odometry              :class:`OdomView` (pose, twist, stamp)
``/scan``           sensor_msgs/LaserScan          :class:`planner.types.LaserScan`
``/apf/forces``     visualization_msgs/MarkerArray :class:`ForcesView` (vectors, lookahead)
``/sim/status``     std_msgs/String                str
``/apf/status``     std_msgs/String                str
=================== ============================== ==========================================

Connection state (:attr:`RosBridge.state`): ``"connecting"`` until the master answers,
``"connected"`` while it does, ``"disconnected"`` when it stops answering (checked every
``check_period`` seconds); on the way back it re-registers every subscription
(``"connected"`` again). rospy can join one graph per process, so a process has at most one
bridge; ``rospy.init_node`` is called on :meth:`start`.

Example (not run)::

    # needs a ROS master and the ROS interpreter
    bridge = RosBridge().start()
    bridge.send_goal(3.3, -1.8)
    snap = bridge.latest()             # BridgeSnapshot, every field None until received
    bridge.set_params({"apf_local.max_speed": 0.15})
    bridge.stop()
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.config.params import param_info
from planner.ros1.conversions import grid_from_msg, path_from_msg, pose_from_msg, scan_from_msg
from planner.types import Pose2D, Twist2D
from planner.world.grid import OccupancyGrid

STATES = ("idle", "connecting", "connected", "disconnected", "stopped")


@dataclass(frozen=True, eq=False)
class GridView:
    """An OccupancyGrid-valued topic (``/global_costmap``): values as published."""

    grid: OccupancyGrid
    stamp: float


@dataclass(frozen=True)
class OdomView:
    pose: Pose2D
    twist: Twist2D
    stamp: float
    frame_id: str


@dataclass(frozen=True, eq=False)
class ForcesView:
    """The APF force arrows of ``/apf/forces`` (world frame vectors, in marker units)."""

    origin: NDArray[np.float64]  # (2,)
    attractive: NDArray[np.float64]  # (2,)
    repulsive: NDArray[np.float64]  # (2,)
    total: NDArray[np.float64]  # (2,)
    lookahead: NDArray[np.float64] | None
    stamp: float


@dataclass(frozen=True, eq=False)
class BridgeSnapshot:
    """The latest value of each topic (None until one arrives) and the connection state."""

    state: str
    map: OccupancyGrid | None = None
    costmap: GridView | None = None
    #: astar_global's obstacle layer alone (``/global_costmap/obstacle_layer``)
    obstacle_layer: GridView | None = None
    #: the simulated world, ground truth (``/sim/world``, sim_robot only)
    world: OccupancyGrid | None = None
    path: NDArray[np.float64] | None = None
    odom: OdomView | None = None
    scan: Any = None  # planner.types.LaserScan
    forces: ForcesView | None = None
    sim_status: str | None = None
    apf_status: str | None = None
    versions: dict[str, int] = field(default_factory=dict)


def _forces_from_msg(msg: Any) -> ForcesView | None:
    vec: dict[str, NDArray[np.float64]] = {}
    origin = None
    lookahead = None
    stamp = 0.0
    for m in msg.markers:
        name = m.ns.rsplit("/", 1)[-1]
        stamp = m.header.stamp.to_sec()
        if name == "lookahead":
            lookahead = np.array([m.pose.position.x, m.pose.position.y])
        elif len(m.points) == 2:
            a, b = m.points
            origin = np.array([a.x, a.y])
            vec[name] = np.array([b.x - a.x, b.y - a.y])
    if origin is None:
        return None
    z = np.zeros(2)
    return ForcesView(
        origin,
        vec.get("attractive", z),
        vec.get("repulsive", z),
        vec.get("total", z),
        lookahead,
        stamp,
    )


class RosBridge:
    """See the module doc. Topic names may be remapped with ``topics``."""

    TOPICS: dict[str, str] = {
        "map": "/map",
        "costmap": "/global_costmap",
        "obstacle_layer": "/global_costmap/obstacle_layer",
        "world": "/sim/world",
        "path": "/global_path",
        "odom": "/odom",
        "scan": "/scan",
        "forces": "/apf/forces",
        "sim_status": "/sim/status",
        "apf_status": "/apf/status",
        "goal": "/move_base_simple/goal",
    }

    def __init__(
        self,
        *,
        topics: Mapping[str, str] | None = None,
        node_name: str = "hybrid_planner_bridge",
        check_period: float = 1.0,
        global_frame: str = "map",
    ) -> None:
        self.topics = {**self.TOPICS, **(topics or {})}
        self.node_name = node_name
        self.check_period = check_period
        self.global_frame = global_frame
        self._lock = threading.Lock()
        self._latest: dict[str, Any] = {}
        self._versions: dict[str, int] = {}
        self._state = "idle"
        self._subs: list[Any] = []
        self._goal_pub: Any = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._rospy: Any = None

    # ------------------------------------------------------------ lifecycle

    @property
    def state(self) -> str:
        return self._state

    def start(self, *, init_node: bool = True) -> RosBridge:
        """Join the graph (``rospy.init_node`` unless the process already did) and start the
        connection monitor. Returns immediately; watch :attr:`state`."""
        import rospy

        self._rospy = rospy
        if init_node and not rospy.core.is_initialized():
            rospy.init_node(self.node_name, anonymous=True, disable_signals=True)
        self._state = "connecting"
        self._thread = threading.Thread(target=self._monitor, name="ros-bridge", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Unsubscribe and stop the monitor (the rospy node lives as long as the process)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._unsubscribe()
        self._state = "stopped"

    def wait_connected(self, timeout: float = 10.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self._state == "connected":
                return True
            time.sleep(0.05)
        return self._state == "connected"

    def _master_ok(self) -> bool:
        import rosgraph

        try:
            return bool(rosgraph.Master(self._rospy.get_name()).is_online())
        except Exception:  # noqa: BLE001 - any failure means "not reachable"
            return False

    def _monitor(self) -> None:
        while not self._stop.is_set():
            ok = self._master_ok()
            if ok and self._state != "connected":
                self._unsubscribe()
                self._subscribe()
                self._state = "connected"
            elif not ok and self._state == "connected":
                self._state = "disconnected"
            self._stop.wait(self.check_period)

    def _subscribe(self) -> None:
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
        from nav_msgs.msg import Odometry, Path
        from sensor_msgs.msg import LaserScan
        from std_msgs.msg import String
        from visualization_msgs.msg import MarkerArray

        rospy = self._rospy
        t = self.topics
        spec = (
            ("map", OccupancyGridMsg, grid_from_msg),
            ("costmap", OccupancyGridMsg, self._costmap),
            ("obstacle_layer", OccupancyGridMsg, self._costmap),
            ("world", OccupancyGridMsg, grid_from_msg),
            ("path", Path, lambda m: path_from_msg(m)[0]),
            ("odom", Odometry, self._odom),
            ("scan", LaserScan, scan_from_msg),
            ("forces", MarkerArray, _forces_from_msg),
            ("sim_status", String, lambda m: str(m.data)),
            ("apf_status", String, lambda m: str(m.data)),
        )
        for key, cls, conv in spec:
            self._subs.append(
                rospy.Subscriber(t[key], cls, self._store, callback_args=(key, conv), queue_size=1)
            )
        self._goal_pub = rospy.Publisher(t["goal"], PoseStamped, queue_size=1, latch=True)

    def _unsubscribe(self) -> None:
        for s in self._subs:
            try:
                s.unregister()
            except Exception:  # noqa: BLE001 - best effort on a lost master
                pass
        self._subs = []
        if self._goal_pub is not None:
            try:
                self._goal_pub.unregister()
            except Exception:  # noqa: BLE001
                pass
            self._goal_pub = None

    # ------------------------------------------------------------ data

    @staticmethod
    def _costmap(msg: Any) -> GridView:
        return GridView(grid_from_msg(msg), msg.header.stamp.to_sec())

    @staticmethod
    def _odom(msg: Any) -> OdomView:
        tw = msg.twist.twist
        return OdomView(
            pose_from_msg(msg.pose.pose),
            Twist2D(float(tw.linear.x), float(tw.angular.z)),
            msg.header.stamp.to_sec(),
            msg.header.frame_id,
        )

    def _store(self, msg: Any, args: tuple[str, Any]) -> None:
        key, conv = args
        try:
            value = conv(msg)
        except (ValueError, TypeError, AttributeError):
            return
        with self._lock:
            self._latest[key] = value
            self._versions[key] = self._versions.get(key, 0) + 1

    def latest(self) -> BridgeSnapshot:
        """The latest value of every topic (a consistent copy)."""
        with self._lock:
            d = dict(self._latest)
            v = dict(self._versions)
        return BridgeSnapshot(state=self._state, versions=v, **d)

    def version(self, key: str) -> int:
        """How many messages of ``key`` (``map``, ``path``, ...) arrived so far."""
        with self._lock:
            return self._versions.get(key, 0)

    # ------------------------------------------------------------ commands

    def send_goal(self, x: float, y: float, yaw: float = 0.0) -> None:
        """Publish a goal on ``/move_base_simple/goal`` (as RViz's "2D Nav Goal")."""
        from geometry_msgs.msg import PoseStamped

        from planner.ros1.conversions import fill_pose

        if self._goal_pub is None:
            raise RuntimeError(f"not connected to a ROS master (state {self._state})")
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            raise ValueError(f"goal must be finite, got ({x}, {y}, {yaw})")
        ps = PoseStamped()
        ps.header.stamp = self._rospy.Time.now()
        ps.header.frame_id = self.global_frame
        fill_pose(ps.pose, x, y, yaw)
        self._goal_pub.publish(ps)

    def set_params(
        self,
        values: Mapping[str, Any],
        *,
        node_names: Mapping[str, str] | None = None,
        timeout: float = 5.0,
    ) -> dict[str, str]:
        """Set ``{section.name: value}`` through each parameter's dynamic_reconfigure server
        (``/apf_local``, ``/astar_global``, ``/inflation_layer``, ``/simulation``; the node
        applies the change at once). Values are checked here first (type and bounds).
        Returns ``{section.name: server/key}``.

        Raises:
            ParameterError: a value the tree refuses, or one the node refused (its log has
                the tree's message).
            RuntimeError: no server answers within ``timeout`` seconds.
        """
        from planner.config.params import checked_value
        from planner.errors import ParameterError

        names = dict(node_names or {})
        by_server: dict[str, dict[str, Any]] = {}
        done: dict[str, str] = {}
        for path, value in values.items():
            info = param_info(path)
            v = checked_value(info, value)
            server = "/" + names.get(info.node, info.node).strip("/")
            by_server.setdefault(server, {})[info.name] = v
            done[path] = f"{server}/{info.name}"
        for server, changes in by_server.items():
            result = self._reconfigure_client(server, timeout).update_configuration(changes)
            refused = [k for k, v in changes.items() if result.get(k) != v]
            if refused:
                raise ParameterError(
                    f"{server} refused {', '.join(refused)} (the node logs the reason)"
                )
        return done

    def _reconfigure_client(self, server: str, timeout: float) -> Any:
        import dynamic_reconfigure.client

        clients = self.__dict__.setdefault("_reconf_clients", {})
        client = clients.get(server)
        if client is None:
            try:
                client = dynamic_reconfigure.client.Client(server, timeout=timeout)
            except Exception as exc:  # rospy.ROSException: no server within the timeout
                raise RuntimeError(f"no dynamic_reconfigure server {server}: {exc}") from None
            clients[server] = client
        return client


__all__ = [
    "BridgeSnapshot",
    "ForcesView",
    "GridView",
    "OdomView",
    "RosBridge",
    "STATES",
]

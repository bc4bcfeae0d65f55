"""``apf_local``: the driving half of the navigation core as a ROS 1 node.

Subscribes ``global_path``, ``scan``, ``odom`` and ``map`` (for the planned clearance behind
``adaptive_rho0``). With ``obstacle_layer.use_obstacle_layer`` it keeps the same obstacle
layer as ``astar_global`` from ``/scan`` (the same core,
:meth:`~planner.navigation.global_navigator.GlobalNavigator.observe`), and each new plan's
clearance is taken on the combined static + obstacle layers
(:meth:`~planner.navigation.global_navigator.GlobalNavigator.plan_clearance`), exactly as
the simulator's controller does; without the layer, on the static map.

Per scan it asks :class:`~planner.navigation.local_navigator.LocalNavigator` whether the goal
is reached, whether the robot is stuck (it then starts an escape and publishes ``replan``)
and whether the progress checker sees movement, then publishes its command on ``cmd_vel``
(geometry_msgs/Twist), the forces as visualization_msgs/MarkerArray arrows on ``apf/forces``
(attractive green, repulsive red, total blue, lookahead point yellow, and the repulsion range
``rho0`` in force as a flat red disc, namespace ``apf/rho0``) and its state on
``apf/status`` (std_msgs/String: ``running``, ``reached``, ``stuck``, ``no_path``,
``idle``). The order of those checks is the simulator's.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from planner.config.params import NODE_LOCAL, Params
from planner.navigation.clearance import StaticClearance
from planner.navigation.events import EventSink
from planner.navigation.global_navigator import GlobalNavigator
from planner.navigation.local_navigator import LocalNavigator
from planner.ros1.conversions import (
    compose,
    fill_marker,
    grid_from_msg,
    path_from_msg,
    pose_from_msg,
    scan_from_msg,
)
from planner.ros1.params import ParamNode, ParamUpdate
from planner.ros1.reconfigure import start_reconfigure
from planner.ros1.tf import Tf
from planner.types import Pose2D, Twist2D
from planner.world.grid import OccupancyGrid


class LocalPlannerNode(ParamNode):
    """The APF local planner node (see the module doc)."""

    own = NODE_LOCAL
    hosted = {NODE_LOCAL: "~"}

    @staticmethod
    def make_navigator(params: Params, on_event: EventSink) -> LocalNavigator:
        """The navigation core this node runs (one place, so tests drive the same one)."""
        return LocalNavigator(params, on_event=on_event)

    @staticmethod
    def make_layers(grid: OccupancyGrid, params: Params) -> GlobalNavigator:
        """The costmap layers this node keeps (static + the obstacle layer from ``/scan``):
        the core astar_global runs, used here only for
        :meth:`~planner.navigation.global_navigator.GlobalNavigator.observe` and
        :meth:`~planner.navigation.global_navigator.GlobalNavigator.plan_clearance`."""
        return GlobalNavigator(grid, params)

    def __init__(self) -> None:
        import rospy
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
        from nav_msgs.msg import Odometry, Path
        from sensor_msgs.msg import LaserScan as LaserScanMsg
        from std_msgs.msg import Empty, String
        from visualization_msgs.msg import Marker, MarkerArray

        self.rospy = rospy
        self.Twist, self.Empty, self.String = Twist, Empty, String
        self.Marker, self.MarkerArray = Marker, MarkerArray
        self.params = p = self._init_params(rospy, Params())
        self.global_frame = str(rospy.get_param("~global_frame", "map"))
        self.robot_frame = str(rospy.get_param("~robot_base_frame", "base_link"))
        self.use_goal_yaw = bool(rospy.get_param("~use_goal_yaw", True))
        self.force_scale = float(rospy.get_param("~force_scale", 0.25))
        self.lock = threading.RLock()
        self.local = self.make_navigator(p, self._log_event)
        self.active = False
        self.state = "idle"
        self.odom: tuple[Pose2D, Twist2D, str] | None = None
        self.grid: OccupancyGrid | None = None
        #: the known map's clearance (the collision prediction's map term)
        self.static_clearance: StaticClearance | None = None
        #: the costmap layers, kept only while ``use_obstacle_layer`` is on (else the plan's
        #: clearance is the static map's)
        self.layers: GlobalNavigator | None = None
        self.last_t: float | None = None
        self.sensor_offset: dict[str, Pose2D] = {}
        self.tf = Tf()
        self.cmd_pub = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        self.forces_pub = rospy.Publisher("apf/forces", MarkerArray, queue_size=1)
        self.replan_pub = rospy.Publisher("replan", Empty, queue_size=1)
        self.status_pub = rospy.Publisher("apf/status", String, queue_size=1, latch=True)
        rospy.Subscriber("map", OccupancyGridMsg, self._on_map, queue_size=1)
        rospy.Subscriber("global_path", Path, self._on_path, queue_size=1)
        rospy.Subscriber("odom", Odometry, self._on_odom, queue_size=1)
        rospy.Subscriber("scan", LaserScanMsg, self._on_scan, queue_size=1)
        self._set_state("idle")
        self._reconfigure = start_reconfigure(self, self._apply_params)
        lp = p.local_planner
        rospy.loginfo(
            "apf_local ready: att_gain %.2f, rep_gain %.2f, rho0 %.2f m, max_speed %.2f m/s",
            lp.att_gain,
            lp.rep_gain,
            lp.rho0,
            lp.max_speed,
        )

    def _log_event(self, kind: str, reason: str, message: str) -> None:
        log = self.rospy.logwarn if kind in ("stuck", "no_progress") else self.rospy.loginfo
        log("%s%s: %s", kind, f" ({reason})" if reason else "", message)

    def _set_state(self, state: str, message: str = "") -> None:
        if state != self.state or message:
            self.state = state
            self.status_pub.publish(self.String(data=f"{state}: {message}" if message else state))

    # ------------------------------------------------------------ inputs

    def _on_map(self, msg: Any) -> None:
        try:
            grid = grid_from_msg(msg)
        except ValueError:
            return
        clearance = StaticClearance(grid, lethal_threshold=self.params.costmap.lethal_threshold)
        fresh = None
        if self.layers is None and self.params.obstacle_layer.use_obstacle_layer:
            fresh = self.make_layers(grid, self.params)  # outside the lock: it inflates
        with self.lock:
            self.grid = grid
            self.local.clearance = clearance
            self.static_clearance = clearance
            # decided again under the lock: the parameters may have changed meanwhile
            if not self.params.obstacle_layer.use_obstacle_layer:
                self.layers = None
            elif self.layers is not None:
                self.layers.set_map(grid)  # keeps what the layer saw (as astar_global)
            else:
                self.layers = fresh if fresh is not None else self.make_layers(grid, self.params)

    def _on_path(self, msg: Any) -> None:
        path, yaw = path_from_msg(msg)
        with self.lock:
            if path.shape[0] == 0:
                self.active = False
                self.local.controller.reset()
                self._stop()
                self._set_state("no_path")
                return
            goal = path[-1].copy()
            goal_yaw = yaw if self.use_goal_yaw else None
            old = self.local.goal
            if (
                old is None
                or float(np.hypot(*(goal - old))) > 1e-6
                or goal_yaw != self.local.goal_yaw
            ):
                self.local.set_goal(goal, goal_yaw)
            elif not self.active and self.state == "reached":
                return  # a replan of the goal already reached
            known = (
                None
                if self.layers is None
                else self.layers.plan_clearance(static=self.static_clearance)
            )
            if known is not None:  # the plan's clearance on the combined layers
                self.local.clearance = known
            self.local.set_plan(path)
            self.active = True
            self._set_state("running")

    def _on_odom(self, msg: Any) -> None:
        pose = pose_from_msg(msg.pose.pose)
        tw = Twist2D(float(msg.twist.twist.linear.x), float(msg.twist.twist.angular.z))
        self.odom = (pose, tw, msg.header.frame_id.lstrip("/"))

    def _apply_params(self, upd: ParamUpdate) -> None:
        with self.lock:
            old, self.params = self.params, upd.params
            self.local.set_params(upd.params)
            lethal = upd.params.costmap.lethal_threshold
            use = upd.params.obstacle_layer.use_obstacle_layer
            layer_off = self.layers is not None and not use
            if layer_off:
                self.layers = None  # the layer is only kept while it is on
            elif self.layers is not None:
                self.layers.set_params(upd.params)
            elif use and self.grid is not None:
                self.layers = self.make_layers(self.grid, upd.params)
            if self.grid is not None and (old.costmap.lethal_threshold != lethal or layer_off):
                self.local.clearance = StaticClearance(self.grid, lethal_threshold=lethal)
                self.static_clearance = self.local.clearance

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
            if self.odom is None:
                return
            odom_pose, twist, odom_frame = self.odom
            to_map = self.tf.lookup(self.global_frame, odom_frame or "odom")
            pose = compose(to_map, odom_pose) if to_map is not None else odom_pose
            scan = scan_from_msg(msg)
            sensor = self._sensor_pose(pose, scan.frame_id)
            if self.layers is not None:  # the obstacle layer keeps what /scan sees
                self.layers.observe(scan, sensor, pose)
            if not self.active or self.local.goal is None:
                return
            t = scan.stamp
            # the measured period, or (first scan, a jump) 1 / controller_frequency
            dt = None if self.last_t is None else t - self.last_t
            if dt is not None and not 1e-4 <= dt <= 0.5:
                dt = None
            self.last_t = t
            if self.local.goal_reached(pose):
                self.active = False
                self._stop()
                self._set_state("reached", f"goal reached at ({pose.x:.2f}, {pose.y:.2f})")
                return
            stuck = self.local.check_stuck(t, pose, twist.v)
            if stuck == "gave_up":
                self.active = False
                self._stop()
                self._set_state("stuck", f"gave up after {self.local.stuck_events} stuck events")
                return
            if stuck == "stuck":
                self.replan_pub.publish(self.Empty())
            self.local.check_progress(t, pose)
            hits = scan.points_world(sensor)
            cmd = self.local.compute(pose, twist, scan, hits=hits, t=t, dt=dt)
            out = self.Twist()
            out.linear.x = cmd.twist.v
            out.angular.z = cmd.twist.w
            self.cmd_pub.publish(out)
            self._publish_forces(pose, cmd, msg.header.stamp)

    def _publish_forces(self, pose: Pose2D, cmd: Any, stamp: Any) -> None:
        from geometry_msgs.msg import Point

        arr = self.MarkerArray()
        colours = ((0.1, 0.8, 0.2), (0.9, 0.15, 0.1), (0.15, 0.35, 1.0))
        vectors = (cmd.forces.attractive, cmd.forces.repulsive, cmd.forces.total)
        names = ("attractive", "repulsive", "total")
        frame, marker = self.global_frame, self.Marker
        for k, (name, vec, rgb) in enumerate(zip(names, vectors, colours, strict=True)):
            m = fill_marker(
                marker(),
                stamp=stamp,
                frame=frame,
                ns=f"apf/{name}",
                marker_id=k,
                marker_type=marker.ARROW,
                scale=(0.03, 0.07, 0.08),
                rgba=(*rgb, 1.0),
            )
            end = (pose.x + self.force_scale * vec[0], pose.y + self.force_scale * vec[1])
            m.points = [Point(pose.x, pose.y, 0.05), Point(end[0], end[1], 0.05)]
            arr.markers.append(m)
        look = (float(cmd.lookahead_point[0]), float(cmd.lookahead_point[1]))
        arr.markers.append(
            fill_marker(
                marker(),
                stamp=stamp,
                frame=frame,
                ns="apf/lookahead",
                marker_id=3,
                marker_type=marker.SPHERE,
                scale=(0.08, 0.08, 0.08),
                rgba=(1.0, 0.85, 0.1, 1.0),
                xy=look,
            )
        )
        if cmd.field is not None:  # the repulsion range in force (adaptive_rho0)
            d = 2.0 * float(cmd.field.rho0)
            arr.markers.append(
                fill_marker(
                    marker(),
                    stamp=stamp,
                    frame=frame,
                    ns="apf/rho0",
                    marker_id=4,
                    marker_type=marker.CYLINDER,
                    scale=(d, d, 0.01),
                    rgba=(0.9, 0.15, 0.1, 0.15),
                    xy=(pose.x, pose.y),
                )
            )
        self.forces_pub.publish(arr)

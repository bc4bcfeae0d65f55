"""``astar_global``: the planning half of the navigation core as a ROS 1 node.

Subscribes ``map`` (latched nav_msgs/OccupancyGrid), ``move_base_simple/goal`` and ``goal``
(geometry_msgs/PoseStamped), ``replan`` (std_msgs/Empty: the local planner is stuck),
``apf/status`` (the local planner's state) and ``scan``; reads the robot pose from TF (``map``
-> ``base_link``). Publishes ``global_path`` (nav_msgs/Path in ``map``, latched),
``global_costmap`` (the inflated costmap as an OccupancyGrid through costmap_2d's translation
table) and ``footprint`` (geometry_msgs/PolygonStamped: the padded footprint the costmap is
inflated for, placed at the robot's pose in ``map``, 10 Hz, as move_base's costmap publishes
its ``footprint``; a disc footprint as a polygon). Serves move_base's ROS API (the
``move_base`` action, ``move_base/status``, ``move_base/make_plan``,
``move_base/clear_costmaps``: :mod:`planner.ros1.move_base`); topic goals go through the
action as in move_base. Every decision (when to replan, on what, traps
marked where the robot got stuck) is
:class:`~planner.navigation.global_navigator.GlobalNavigator`'s, exactly as in the simulator.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.config.params import NODE_GLOBAL, NODE_INFLATION, NODE_OBSTACLE, Params
from planner.errors import PlannerError
from planner.navigation.events import EventSink
from planner.navigation.global_navigator import GlobalNavigator, PlanOutcome
from planner.navigation.setup import robot_footprint
from planner.ros1.conversions import (
    compose,
    costmap_to_occupancy,
    fill_grid_msg,
    fill_polygon_stamped,
    fill_pose,
    grid_from_msg,
    path_yaws,
    pose_from_msg,
    scan_from_msg,
)
from planner.ros1.move_base import MoveBaseServer, plan_with_tolerance, within
from planner.ros1.params import ParamNode, ParamUpdate
from planner.ros1.reconfigure import start_reconfigure
from planner.ros1.tf import Tf
from planner.types import Pose2D
from planner.world.grid import OccupancyGrid


class GlobalPlannerNode(ParamNode):
    """The A* global planner node (see the module doc)."""

    own = NODE_GLOBAL
    hosted = {NODE_GLOBAL: "~", NODE_INFLATION: "inflation_layer", NODE_OBSTACLE: "obstacle_layer"}

    @staticmethod
    def make_navigator(grid: OccupancyGrid, params: Params, on_event: EventSink) -> GlobalNavigator:
        """The navigation core this node runs (one place, so tests drive the same one)."""
        return GlobalNavigator(grid, params, on_event=on_event)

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
        self.nav: GlobalNavigator | None = None
        self.goal: tuple[NDArray[np.float64], float | None] | None = None
        self.hits: NDArray[np.float64] | None = None
        self._costmap_sent = -1
        self._layer_pub_t = 0.0
        #: the action goal's state: the planning error of its first plan, the local
        #: planner's last status and when it came (monotonic s), when the goal started
        self.goal_error: str | None = None
        self.apf_status: tuple[str, float] = ("", -math.inf)
        self.goal_started = math.inf
        self.tf = Tf()
        self.path_pub = rospy.Publisher("global_path", Path, queue_size=1, latch=True)
        self.costmap_pub = rospy.Publisher(
            "global_costmap", OccupancyGridMsg, queue_size=1, latch=True
        )
        #: the laser obstacle layer alone (for the studio's purple overlay), with the costmap
        self.layer_pub = rospy.Publisher(
            "global_costmap/obstacle_layer", OccupancyGridMsg, queue_size=1, latch=True
        )
        from geometry_msgs.msg import Point32, PolygonStamped

        self.Point32, self.PolygonStamped = Point32, PolygonStamped
        self.footprint_pub = rospy.Publisher("footprint", PolygonStamped, queue_size=1)
        self.footprint = robot_footprint(self.params)
        # the action server before the subscriptions: a latched goal can arrive the moment
        # "goal" is subscribed, and _on_goal hands it to the server
        self.move_base = MoveBaseServer(self, global_frame=self.global_frame)
        rospy.Subscriber("map", OccupancyGridMsg, self._on_map, queue_size=1)
        rospy.Subscriber("move_base_simple/goal", PoseStamped, self._on_goal, queue_size=1)
        rospy.Subscriber("goal", PoseStamped, self._on_goal, queue_size=1)
        rospy.Subscriber("replan", Empty, self._on_replan, queue_size=5)
        rospy.Subscriber("scan", LaserScanMsg, self._on_scan, queue_size=1)
        from std_msgs.msg import String

        rospy.Subscriber("apf/status", String, self._on_apf_status, queue_size=5)
        self._advertise_services()
        rospy.Timer(rospy.Duration(0.1), self._tick)
        self._reconfigure = start_reconfigure(self, self._apply_params)
        rospy.loginfo(
            "astar_global ready: weight %.2f, inflation %.2f m, replan interval %.1f s",
            self.params.global_planner.weight,
            self.params.costmap.inflation_radius,
            self.params.global_planner.min_replan_interval,
        )

    def _log_event(self, kind: str, reason: str, message: str) -> None:
        log = self.rospy.logwarn if kind in ("replan_failed", "escape") else self.rospy.loginfo
        log("%s%s: %s", kind, f" ({reason})" if reason else "", message)

    # ------------------------------------------------------------ inputs

    def _on_map(self, msg: Any) -> None:
        try:
            grid = grid_from_msg(msg)
        except ValueError as exc:
            self.rospy.logerr("bad map: %s", exc)
            return
        with self.lock:
            if self.nav is None:
                self.nav = self.make_navigator(grid, self.params, self._log_event)
                if self.goal is not None:
                    self.nav.set_goal(*self.goal)
            else:
                self.nav.set_map(grid)
            self.rospy.loginfo("map %d x %d at %.3f m", grid.width, grid.height, grid.resolution)
            self._publish_costmap()
            self._update()

    def _on_goal(self, msg: Any) -> None:
        """A topic goal: through the action server, as move_base does."""
        self.move_base.send_topic_goal(msg)

    def to_global(self, msg: Any) -> Pose2D | None:
        """A geometry_msgs/PoseStamped in the global frame (None: no transform)."""
        pose = pose_from_msg(msg.pose)
        frame = msg.header.frame_id.lstrip("/")
        if frame and frame != self.global_frame:
            tf = self.tf.lookup(self.global_frame, frame, timeout=0.5)
            if tf is None:
                return None
            pose = compose(tf, pose)
        return pose

    # ------------------------------------------------------------ the action's goal

    def start_goal(self, msg: Any) -> str | None:
        """Adopt an action goal (PoseStamped); returns why it cannot be, or None."""
        pose = self.to_global(msg)
        if pose is None:
            frame = msg.header.frame_id
            return f"no transform from the goal's frame {frame!r} to {self.global_frame!r}"
        if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.theta)):
            return f"the goal is not finite: ({pose.x}, {pose.y}, {pose.theta})"
        with self.lock:
            self.goal = (np.array([pose.x, pose.y]), pose.theta)
            self.goal_error = None
            self.goal_started = time.monotonic()
            self.rospy.loginfo("new goal (%.2f, %.2f, %.2f rad)", pose.x, pose.y, pose.theta)
            if self.nav is not None:
                self.nav.set_goal(*self.goal, t=self.rospy.Time.now().to_sec())
                self._update()
        return None

    def cancel_goal(self) -> None:
        """Stop: no goal, an empty path (the local planner stops the robot)."""
        with self.lock:
            self.goal = None
            self.goal_started = math.inf
            if self.nav is not None:
                self.nav.clear_goal()
            self._publish_path(np.zeros((0, 2)))

    def goal_outcome(self) -> tuple[str, str]:
        """``("active" | "succeeded" | "aborted", text)`` of the current goal."""
        with self.lock:
            if self.goal is None:
                return "aborted", "no goal"
            if self.goal_error is not None:
                return "aborted", self.goal_error
            text, when = self.apf_status
            state = text.split(":", 1)[0]
            if state == "stuck" and when >= self.goal_started:
                return "aborted", f"the local planner gave up ({text})"
            if state == "reached":
                pose = self.robot_pose(timeout=0.0)
                tol = self.params.local_planner.xy_goal_tolerance + 1e-3
                g = self.goal[0]
                if pose is not None and within(pose, (float(g[0]), float(g[1])), tol):
                    return "succeeded", f"goal reached at ({pose.x:.3f}, {pose.y:.3f})"
            return "active", ""

    def _on_apf_status(self, msg: Any) -> None:
        with self.lock:
            self.apf_status = (str(msg.data), time.monotonic())

    def _on_replan(self, _msg: Any) -> None:
        with self.lock:
            if self.nav is None:
                return
            pose = self.robot_pose(timeout=0.0)
            self.nav.report_stuck(self.nav.track(pose) if pose is not None else None, self.hits)

    def _on_scan(self, msg: Any) -> None:
        sensor = self.tf.lookup(self.global_frame, msg.header.frame_id, msg.header.stamp, 0.05)
        if sensor is None:
            return
        scan = scan_from_msg(msg)
        hits = scan.points_world(sensor)
        robot = self.tf.lookup(self.global_frame, self.robot_frame, msg.header.stamp, 0.05)
        with self.lock:
            self.hits = hits
            if self.nav is not None:  # the obstacle layer keeps what /scan sees
                self.nav.observe(scan, sensor, robot if robot is not None else sensor)

    def _apply_params(self, upd: ParamUpdate) -> None:
        with self.lock:
            self.params = upd.params
            self.footprint = robot_footprint(upd.params)
            if self.nav is None:
                return
            self.nav.set_params(upd.params)
            self._publish_costmap()
            self._update()

    # ------------------------------------------------------------ planning

    def robot_pose(self, timeout: float = 0.2) -> Pose2D | None:
        pose: Pose2D | None = self.tf.lookup(self.global_frame, self.robot_frame, timeout=timeout)
        return pose

    def _tick(self, _event: Any) -> None:
        with self.lock:
            self._update()
            self._publish_footprint()
            # the obstacle layer changes the costmap with every scan: publish it at 1 Hz
            # (Nav2's publish_frequency)
            now = time.monotonic()
            if self.nav is not None and self.nav.layered is not None and now >= self._layer_pub_t:
                self._layer_pub_t = now + 1.0
                self._publish_costmap()

    def _publish_footprint(self) -> None:
        """The padded footprint at the robot's pose (nothing before the pose is known)."""
        pose = self.robot_pose(timeout=0.0)
        if pose is None:
            return
        msg = fill_polygon_stamped(
            self.PolygonStamped(),
            self.footprint.at(pose, padded=True),
            self.rospy.Time.now(),
            self.global_frame,
            self.Point32,
        )
        self.footprint_pub.publish(msg)

    def _update(self) -> None:
        """Plan if the navigator says it is time (called under the lock)."""
        nav = self.nav
        if nav is None or nav.goal is None:
            return
        pose = self.robot_pose(timeout=0.0)
        if pose is None:
            if nav.policy.pending is not None:
                self.rospy.logwarn_throttle(
                    2.0, "no transform %s -> %s yet", self.global_frame, self.robot_frame
                )
            return
        if math.hypot(pose.x - nav.goal[0], pose.y - nav.goal[1]) <= (
            self.params.local_planner.xy_goal_tolerance
        ):
            nav.policy.pending = None  # arrived: nothing to replan
            return
        out = nav.update(self.rospy.Time.now().to_sec(), pose, self.hits, progress=nav.track(pose))
        if out is not None:
            self._publish_outcome(out)

    def _publish_outcome(self, out: PlanOutcome) -> None:
        if out.plan is not None:
            self._publish_path(out.plan.path)
            self.rospy.loginfo(
                "plan (%s): %.2f m, %d points, %d expansions, %.1f ms",
                out.reason,
                out.plan.length,
                len(out.plan.path),
                out.plan.expansions,
                1e3 * out.plan.planning_time,
            )
            return
        err = out.error
        self.rospy.logwarn("planning (%s) failed: %s: %s", out.reason, type(err).__name__, err)
        if out.reason == "goal_changed":
            self.goal_error = f"Failed to find a valid plan: {type(err).__name__}: {err}"
        if out.reason == "goal_changed" or self.nav is None or self.nav.plan is None:
            self._publish_path(np.zeros((0, 2)))

    def _publish_costmap(self) -> None:
        nav = self.nav
        if nav is None or nav.costmap_version == self._costmap_sent:
            return
        self._costmap_sent = nav.costmap_version
        msg = fill_grid_msg(
            self.GridMsg(),
            costmap_to_occupancy(nav.costmap.cost),
            nav.grid,
            self.rospy.Time.now(),
            self.global_frame,
        )
        self.costmap_pub.publish(msg)
        if nav.layered is not None:  # 100 marked, 0 free, -1 unknown (costmap_2d's table)
            layer = fill_grid_msg(
                self.GridMsg(),
                costmap_to_occupancy(nav.layered.layer.data),
                nav.grid,
                msg.header.stamp,
                self.global_frame,
            )
            self.layer_pub.publish(layer)

    def _path_msg(self, path: NDArray[np.float64], goal_yaw: float | None) -> Any:
        msg = self.Path()
        msg.header.stamp = self.rospy.Time.now()
        msg.header.frame_id = self.global_frame
        for (x, y), yaw in zip(path, path_yaws(path, goal_yaw), strict=True):
            ps = self.PoseStamped()
            ps.header = msg.header
            fill_pose(ps.pose, x, y, yaw)
            msg.poses.append(ps)
        return msg

    def _publish_path(self, path: NDArray[np.float64]) -> None:
        goal_yaw = self.nav.goal_yaw if self.nav is not None else None
        self.path_pub.publish(self._path_msg(path, goal_yaw))

    # ------------------------------------------------------------ services

    def _advertise_services(self) -> None:
        from nav_msgs.srv import GetPlan, GetPlanResponse
        from std_srvs.srv import Empty as EmptySrv
        from std_srvs.srv import EmptyResponse

        self._plan_response, self._empty_response = GetPlanResponse, EmptyResponse
        self.rospy.Service("move_base/make_plan", GetPlan, self._make_plan)
        self.rospy.Service("move_base/clear_costmaps", EmptySrv, self._clear_costmaps)

    def _make_plan(self, req: Any) -> Any:
        """nav_msgs/GetPlan: a plan on the current costmap, the robot does not move."""
        resp = self._plan_response()
        resp.plan.header.frame_id = self.global_frame
        resp.plan.header.stamp = self.rospy.Time.now()
        if req.start.header.frame_id:
            start = self.to_global(req.start)
        else:
            start = self.robot_pose(timeout=0.2)
        goal = self.to_global(req.goal)
        with self.lock:
            nav = self.nav
            if nav is None or start is None or goal is None:
                why = "no map yet" if nav is None else "no transform for the start or the goal"
                self.rospy.logwarn("make_plan: %s", why)
                return resp
            try:
                plan = plan_with_tolerance(nav, start, goal, float(req.tolerance))
            except PlannerError as exc:
                self.rospy.logwarn("make_plan failed: %s: %s", type(exc).__name__, exc)
                return resp
            resp.plan = self._path_msg(plan.path, goal.theta)
        return resp

    def _clear_costmaps(self, _req: Any) -> Any:
        with self.lock:
            self.hits = None
            if self.nav is not None:
                self.nav.clear_observations()
                self._update()
        self.rospy.loginfo("costmaps cleared (laser points and marked traps forgotten)")
        return self._empty_response()

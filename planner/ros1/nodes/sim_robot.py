"""``sim_robot``: a Stage-like simulated robot for one scenario, as a ROS 1 node.

Integrates the received ``cmd_vel`` with :class:`~planner.control.kinematics.DiffDriveRobot`
(velocity and acceleration limits; a command older than ``~cmd_timeout`` stops the robot),
moves the dynamic obstacles, ray-casts the laser and checks collisions against the world
(the scenario's ``world:`` with its ``unmapped_obstacles``; the simulator's
:class:`~planner.navigation.clearance.StaticClearance`) and the obstacles.

Publishes ``clock`` (so ``use_sim_time`` works), ``map`` and ``map_metadata`` (latched: the
map the robot knows, the scenario's ``map:``, all free or unknown for ``map: none``; stamped
after the first step so the stamp is a valid sim time; the ``static_map`` service
(nav_msgs/GetMap) returns the same map), ``sim/world`` (latched, only when the world differs
from the map: the ground truth the laser sees, for the studio's world overlay), ``scan``,
``odom``, ``tf`` (``map`` -> ``odom`` -> ``base_link``), ``tf_static`` (``base_link`` ->
``base_scan``), ``sim/obstacles`` (MarkerArray) and ``sim/status`` (std_msgs/String,
latched: ``running: ...``, ``reached: ...``, ``collision: ...``, ``timeout: ...``).

The time limit counts from each goal and is the simulator's per-goal, plan-scaled one
(:func:`~planner.sim.simulator.goal_time_limit`: ``max(time_limit, time_limit_factor x L /
v_max)`` with ``L`` the length of the goal's first plan, read from ``global_path``; the
floor ``time_limit`` alone until that plan comes). Goals given in another frame (``odom``,
``base_link``, anything TF knows) are transformed to ``map``. It never runs the APF itself.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any

import numpy as np

from planner.config.params import NODE_SIM
from planner.control.kinematics import DiffDriveRobot
from planner.navigation.clearance import StaticClearance
from planner.navigation.setup import robot_footprint, robot_limits
from planner.ros1.conversions import fill_grid_msg, fill_marker, fill_pose, yaw_to_quaternion
from planner.ros1.params import ParamNode
from planner.ros1.reconfigure import start_reconfigure
from planner.sim.lidar import RayCaster, simulate_scan
from planner.sim.scenario import load_scenario
from planner.sim.simulator import goal_time_limit, goal_time_limit_reason, laser_config, path_length
from planner.types import Pose2D, Twist2D
from planner.world.obstacles import DynamicObstacles


class SimRobotNode(ParamNode):
    """The simulated robot (see the module doc)."""

    #: The ROS node's private namespace (``~scenario``, ...); the tree's simulation block is
    #: read from ``/simulation`` by relative name, like the other nodes' blocks.
    own = "sim_robot"
    hosted = {NODE_SIM: "simulation"}

    def __init__(self) -> None:
        import rospy
        from geometry_msgs.msg import PoseStamped, TransformStamped, Twist
        from nav_msgs.msg import MapMetaData, Odometry
        from nav_msgs.msg import OccupancyGrid as OccupancyGridMsg
        from nav_msgs.srv import GetMap, GetMapResponse
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import LaserScan as LaserScanMsg
        from std_msgs.msg import String
        from tf2_msgs.msg import TFMessage
        from visualization_msgs.msg import Marker, MarkerArray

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
        #: the map the robot knows (published on ``map``); the world (``world:``, the
        #: unmapped obstacles) is what the laser sees and the robot collides with
        self.grid = sc.known_grid(p)
        self.world = sc.world_grid()
        self.static = StaticClearance(self.world, lethal_threshold=p.costmap.lethal_threshold)
        self.caster = RayCaster(self.static.occupied)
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
        #: simulated time the current goal came (the time limit counts from it)
        self.goal_t = 0.0
        #: length (m) of the current goal's first plan (None: no plan yet)
        self.goal_plan_length: float | None = None
        #: (N, 2) the planner's last path (None: none yet or empty)
        self._last_path: Any = None
        self.tf: Any = None
        self.map_msg: Any = None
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
            "map_metadata": rospy.Publisher("map_metadata", MapMetaData, queue_size=1, latch=True),
            # the ground truth (world: + unmapped_obstacles) when it is not the map: for the
            # studio's world overlay; a robot never sees it
            "world": rospy.Publisher("sim/world", OccupancyGridMsg, queue_size=1, latch=True),
        }
        self._reconfigure = start_reconfigure(self, self._apply_params)
        rospy.Subscriber("cmd_vel", Twist, self._on_cmd, queue_size=1)
        rospy.Service("static_map", GetMap, lambda _req: GetMapResponse(map=self.map_msg))
        rospy.Subscriber("goal", PoseStamped, self._on_goal, queue_size=1)
        rospy.Subscriber("move_base_simple/goal", PoseStamped, self._on_goal, queue_size=1)
        from nav_msgs.msg import Path

        rospy.Subscriber("global_path", Path, self._on_path, queue_size=1)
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

    def _apply_params(self, upd: Any) -> None:
        """A live parameter change (dynamic_reconfigure): the time limit, laser model and the
        goal tolerance apply from the next step."""
        self.params = upd.params
        self.laser = laser_config(upd.params)

    # ------------------------------------------------------------ inputs

    def _on_cmd(self, msg: Any) -> None:
        with self.cmd_lock:
            self.cmd = Twist2D(float(msg.linear.x), float(msg.angular.z))
            self.cmd_t = self.t

    def _on_goal(self, msg: Any) -> None:
        """A goal (PoseStamped in any frame TF knows): the reached check and the time limit
        (counted from now) apply to it."""
        pose = self._goal_in_map(msg)
        if pose is None:
            self.rospy.logwarn(
                "sim_robot: goal ignored, no transform from %r to %r",
                msg.header.frame_id,
                self.frames["map"],
            )
            return
        self.goal = (pose.x, pose.y)
        self.goal_t = self.t
        self.goal_plan_length = None
        self.reached_reported = False
        last = self._last_path
        if last is not None:  # the planner heard the goal first and its plan came first
            self.goal_plan_length = self._plan_length_for(last, self.goal)
        if self.status in ("reached", "timeout"):
            self._set_status("running", f"new goal ({pose.x:.2f}, {pose.y:.2f})")

    def _on_path(self, msg: Any) -> None:
        """The planner's path: the current goal's first plan (ending near the goal) sets the
        goal's time limit, as in the simulator; replans do not change it."""
        from planner.ros1.conversions import path_from_msg

        path, _yaw = path_from_msg(msg)
        self._last_path = path if path.shape[0] else None
        goal = self.goal
        if goal is None or self.goal_plan_length is not None or path.shape[0] == 0:
            return
        self.goal_plan_length = self._plan_length_for(path, goal)

    def _plan_length_for(self, path: Any, goal: tuple[float, float]) -> float | None:
        """The length (m) of ``path`` (N, 2) if it ends at ``goal`` (within the planner's
        tolerance and two cells), else None (a late path of the previous goal)."""
        tol = self.params.global_planner.tolerance + 2.0 * self.grid.resolution + 0.05
        if math.hypot(float(path[-1, 0]) - goal[0], float(path[-1, 1]) - goal[1]) > tol:
            return None
        return path_length(path)

    @property
    def time_limit(self) -> float:
        """The current goal's time limit, s (see the module doc)."""
        return goal_time_limit(self.params, self.goal_plan_length)

    def _goal_in_map(self, msg: Any) -> Pose2D | None:
        from planner.ros1.conversions import compose, pose_from_msg

        pose = pose_from_msg(msg.pose)
        frame = msg.header.frame_id.lstrip("/")
        f = self.frames
        if frame in ("", f["map"], f["odom"]):  # map -> odom is the identity here
            return pose
        if frame == f["base"]:
            return compose(self.robot.pose, pose)
        if self.tf is None:
            from planner.ros1.tf import Tf

            self.tf = Tf()
        tf = self.tf.lookup(f["map"], frame, timeout=0.5)
        return None if tf is None else compose(tf, pose)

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
        self.map_msg = fill_grid_msg(OccupancyGridMsg(), self.grid.data, self.grid, stamp, f["map"])
        self.pubs["map"].publish(self.map_msg)
        self.pubs["map_metadata"].publish(self.map_msg.info)
        if self.scenario.differs:
            world = fill_grid_msg(OccupancyGridMsg(), self.world.data, self.world, stamp, f["map"])
            self.pubs["world"].publish(world)
        off = Pose2D(self.laser.offset_x, self.laser.offset_y, self.laser.offset_yaw)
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
        stamp = self._stamp()
        for k, ((x, y), r) in enumerate(zip(xy, self.obstacles.radii, strict=True)):
            d = 2.0 * float(r)
            arr.markers.append(
                fill_marker(
                    marker_cls(),
                    stamp=stamp,
                    frame=self.frames["map"],
                    ns="sim/obstacles",
                    marker_id=k,
                    marker_type=marker_cls.CYLINDER,
                    scale=(d, d, 0.3),
                    rgba=(0.95, 0.55, 0.1, 0.9),
                    xy=(float(x), float(y)),
                )
            )
        self.pubs["obstacles"].publish(arr)

    # ------------------------------------------------------------ the loop

    def clearance(self) -> float:
        """Clearance (m) of the robot's body (its footprint, unpadded) to the true map and
        the obstacles now: from its surface, negative on overlap."""
        pose = self.robot.pose
        fp = robot_footprint(self.params)
        c = self.static.of_footprint(fp, pose)
        if len(self.obstacles):
            d = fp.clearance_to_discs(pose, self.obstacles.positions(self.t), self.obstacles.radii)
            c = min(c, d)
        return float(c)

    def scan(self) -> Any:
        return simulate_scan(
            self.static.occupied,
            self.world.geometry,
            self.robot.pose,
            self.laser,
            obstacles_xy=self.obstacles.positions(self.t),
            obstacles_r=self.obstacles.radii,
            rng=self.rng,
            stamp=self.t,
            caster=self.caster,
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
        limit = self.time_limit
        if (
            not self.collided
            and self.t - self.goal_t >= limit
            and (self.status not in ("timeout", "reached"))
        ):
            why = goal_time_limit_reason(self.params, self.goal_plan_length)
            self._set_status(
                "timeout",
                f"time limit {limit:.3f} s since the goal at t={self.goal_t:.3f} s "
                f"({why}; t={self.t:.3f} s)",
            )
        self._publish_state(self.scan())
        if self.k % max(1, round(0.2 / self.dt)) == 0:
            self._publish_obstacles()

    def spin(self) -> None:
        """Run in (scaled) wall time until shutdown."""
        rospy = self.rospy
        # one step first: /clock is then past 0 (time 0 means "no time" under use_sim_time),
        # and /map, /map_metadata and /tf_static carry a valid stamp
        self.step()
        self._publish_static()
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
        self.goal_t = self.t
        self.goal_plan_length = None
        self.pubs["goal"].publish(ps)

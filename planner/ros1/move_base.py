"""move_base's ROS API over the ``astar_global`` / ``apf_local`` pair.

What a ROS 1 user's script, smach state or fleet tool expects from ``move_base``:

* the ``move_base`` action (move_base_msgs/MoveBaseAction, actionlib's single-goal policy):
  a goal is planned at once; a new goal preempts the active one (its status becomes
  PREEMPTED, the robot goes straight on to the new goal); a cancel stops the robot
  (PREEMPTED, an empty path makes ``apf_local`` stop); feedback every
  :data:`FEEDBACK_PERIOD` s carries the robot's pose (``base_position``, from TF in the
  global frame); the goal SUCCEEDS when ``apf_local`` reports ``reached`` with the robot
  within ``xy_goal_tolerance`` of it, and is ABORTED with the reason as the status text when
  no plan can be made to it (goal in an obstacle, off the map, unreachable:
  ``"Failed to find a valid plan: GoalOccupied: ..."``) or the local planner gives up;
* ``move_base/status`` (actionlib_msgs/GoalStatusArray), published by the action server;
* ``move_base_simple/goal`` (and the stack's ``goal`` topic): as in move_base, a pose there
  becomes an action goal (published on ``move_base/goal``), so it shows in the status too;
* ``move_base/make_plan`` (nav_msgs/GetPlan): a plan from ``start`` (the robot when its
  ``frame_id`` is empty) to ``goal`` on the current costmap, without moving the robot; when
  the goal cell cannot be planned to, the nearest plannable cell within ``tolerance`` (m) is
  used, and an empty path means no plan;
* ``move_base/clear_costmaps`` (std_srvs/Empty): forget what the laser and the recovery
  marked (traps) and plan again on the map.

The node side (goal handling, planning, TF) is :class:`~planner.ros1.nodes.global_planner.
GlobalPlannerNode`; this module only runs the action's state machine over it.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from planner.errors import PlannerError
from planner.types import Pose2D
from planner.world.costmap import INSCRIBED_INFLATED_OBSTACLE

if TYPE_CHECKING:
    from planner.navigation.global_navigator import GlobalNavigator
    from planner.planning.astar import Plan

#: Seconds between two feedback messages (and two checks of the goal's outcome).
FEEDBACK_PERIOD = 0.1
#: make_plan tries at most this many cells within the tolerance, nearest first.
MAX_TOLERANCE_TRIES = 16
#: Seconds a topic goal waits for the goal topic's connection to the server (see
#: :meth:`MoveBaseServer.send_topic_goal`).
SELF_CONNECT_TIMEOUT = 5.0


class GoalHost(Protocol):
    """What the action needs from the node that plans (GlobalPlannerNode)."""

    def start_goal(self, msg: Any) -> str | None: ...  # error text or None
    def cancel_goal(self) -> None: ...
    def goal_outcome(self) -> tuple[str, str]: ...  # ("active"|"succeeded"|"aborted", text)
    def robot_pose(self, timeout: float = 0.2) -> Pose2D | None: ...


class MoveBaseServer:
    """The ``move_base`` action server and its topic bridge (see the module doc)."""

    def __init__(self, host: GoalHost, *, global_frame: str) -> None:
        import actionlib
        import rospy
        from actionlib.goal_id_generator import GoalIDGenerator
        from move_base_msgs.msg import (
            MoveBaseAction,
            MoveBaseActionGoal,
            MoveBaseFeedback,
            MoveBaseResult,
        )

        self.rospy = rospy
        self.host = host
        self.global_frame = global_frame
        self.Feedback, self.Result, self.ActionGoal = (
            MoveBaseFeedback,
            MoveBaseResult,
            MoveBaseActionGoal,
        )
        self._ids = GoalIDGenerator(rospy.get_name())
        self.server = actionlib.SimpleActionServer(
            "move_base", MoveBaseAction, execute_cb=self._execute, auto_start=False
        )
        self.goal_pub = rospy.Publisher("move_base/goal", MoveBaseActionGoal, queue_size=5)
        self.server.start()

    def send_topic_goal(self, pose_stamped: Any) -> None:
        """A goal from a topic (RViz's 2D Nav Goal): make it an action goal, as move_base.

        The server hears its own goal topic over a connection rospy sets up after the
        publisher is made, so a latched goal that comes at start-up waits (at most
        :data:`SELF_CONNECT_TIMEOUT`) for a subscriber on ``move_base/goal``; any subscriber
        counts (rospy cannot tell the server's own from, e.g., ``rostopic echo``). The goal is
        stamped after that wait, so it is never older than a goal sent meanwhile."""
        deadline = time.monotonic() + SELF_CONNECT_TIMEOUT
        while self.goal_pub.get_num_connections() == 0 and not self.rospy.is_shutdown():
            if time.monotonic() > deadline:
                self.rospy.logwarn(
                    "move_base: the goal topic is not connected to the action server after "
                    "%.0f s; publishing anyway",
                    SELF_CONNECT_TIMEOUT,
                )
                break
            time.sleep(0.01)
        goal = self.ActionGoal()
        now = self.rospy.Time.now()
        goal.header.stamp = now
        goal.goal_id = self._ids.generate_ID()
        goal.goal_id.stamp = now
        goal.goal.target_pose = pose_stamped
        self.goal_pub.publish(goal)

    def _feedback(self) -> None:
        pose = self.host.robot_pose(timeout=0.0)
        if pose is None:
            return
        fb = self.Feedback()
        fb.base_position.header.stamp = self.rospy.Time.now()
        fb.base_position.header.frame_id = self.global_frame
        from planner.ros1.conversions import fill_pose

        fill_pose(fb.base_position.pose, pose.x, pose.y, pose.theta)
        self.server.publish_feedback(fb)

    def _execute(self, goal: Any) -> None:
        """One goal, from acceptance to a terminal state (actionlib's execute thread)."""
        rospy, server = self.rospy, self.server
        error = self.host.start_goal(goal.target_pose)
        if error is not None:
            rospy.logwarn("move_base goal aborted: %s", error)
            server.set_aborted(self.Result(), text=error)
            return
        while True:
            if rospy.is_shutdown():
                server.set_aborted(self.Result(), text="the node is shutting down")
                return
            if server.is_preempt_requested():
                if server.is_new_goal_available():
                    # the next goal replaces this one: do not stop the robot in between
                    server.set_preempted(self.Result(), text="preempted by a new goal")
                else:
                    self.host.cancel_goal()
                    server.set_preempted(self.Result(), text="canceled")
                    rospy.loginfo("move_base goal canceled")
                return
            state, text = self.host.goal_outcome()
            if state == "succeeded":
                rospy.loginfo("move_base goal succeeded: %s", text)
                server.set_succeeded(self.Result(), text=text)
                return
            if state == "aborted":
                rospy.logwarn("move_base goal aborted: %s", text)
                self.host.cancel_goal()
                server.set_aborted(self.Result(), text=text)
                return
            self._feedback()
            time.sleep(FEEDBACK_PERIOD)


def within(pose: Pose2D, goal: tuple[float, float], tolerance: float) -> bool:
    """Whether ``pose`` is within ``tolerance`` (m) of ``goal`` (x, y)."""
    return math.hypot(pose.x - goal[0], pose.y - goal[1]) <= tolerance


def plan_with_tolerance(
    nav: GlobalNavigator, start: Pose2D, goal: Pose2D, tolerance: float
) -> Plan:
    """A plan from ``start`` to ``goal`` on ``nav``'s costmap (its goal is not touched); if
    none exists, to the nearest free cells within ``tolerance`` (m) of the goal, nearest first
    (at most :data:`MAX_TOLERANCE_TRIES`), as move_base's ``make_plan`` does.

    Raises:
        PlannerError: the last planning error when no cell works.
    """
    try:
        return nav.planner.create_plan(start, (goal.x, goal.y))
    except PlannerError as exc:
        if not (math.isfinite(tolerance) and tolerance > 0.0):
            raise
        first = exc
    cm = nav.costmap
    geo = cm.geometry
    ix, iy = geo.world_to_grid(np.array([goal.x, goal.y]))
    r = int(math.ceil(tolerance / geo.resolution))
    mx, my = np.meshgrid(
        np.arange(int(ix) - r, int(ix) + r + 1), np.arange(int(iy) - r, int(iy) + r + 1)
    )
    gx, gy = mx.ravel(), my.ravel()
    inside = geo.in_bounds(gx, gy)
    gx, gy = gx[inside], gy[inside]
    free = cm.cost[gy, gx] < INSCRIBED_INFLATED_OBSTACLE
    centres = geo.grid_to_world(gx[free], gy[free])
    d = np.hypot(centres[:, 0] - goal.x, centres[:, 1] - goal.y)
    order = np.argsort(d[d <= tolerance], kind="stable")
    for c in centres[d <= tolerance][order][:MAX_TOLERANCE_TRIES]:
        try:
            return nav.planner.create_plan(start, (float(c[0]), float(c[1])))
        except PlannerError:
            continue
    raise first

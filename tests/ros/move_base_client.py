"""A ROS user's move_base script, run by the system python (/usr/bin/python3) with Debian's
actionlib and move_base_msgs only (no import of this project).

Drives the stack the usual way (actionlib.SimpleActionClient('move_base', MoveBaseAction)):
make_plan, an unreachable goal, a goal canceled on the way, a goal preempted by a new one
which then succeeds, a goal on /move_base_simple/goal seen in /move_base/status, a cancel-all
on /move_base/cancel, clear_costmaps. Writes what it saw as JSON (the test asserts on it).
"""

from __future__ import annotations

import argparse
import json
import math
import threading
import time


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--goal", required=True, help="x,y,yaw: reachable")
    ap.add_argument("--far", required=True, help="x,y: reachable, the goal that is canceled")
    ap.add_argument("--unreachable", required=True, help="x,y")
    ap.add_argument("--timeout", type=float, default=90.0, help="wall seconds for the goal")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    gx, gy, gyaw = (float(v) for v in args.goal.split(","))
    fx, fy = (float(v) for v in args.far.split(","))
    ux, uy = (float(v) for v in args.unreachable.split(","))

    import actionlib
    import rosgraph
    import rospy
    from actionlib_msgs.msg import GoalID, GoalStatus, GoalStatusArray
    from geometry_msgs.msg import PoseStamped
    from move_base_msgs.msg import MoveBaseAction, MoveBaseActionResult, MoveBaseGoal
    from nav_msgs.srv import GetPlan, GetPlanRequest
    from std_srvs.srv import Empty

    master = rosgraph.Master("/move_base_client_setup")
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        try:
            if master.hasParam("/use_sim_time"):
                break
        except OSError:
            pass
        time.sleep(0.1)
    rospy.init_node("move_base_user", anonymous=True, disable_signals=True)
    out: dict = {"stages": [], "results": [], "statuses": []}
    lock = threading.Lock()

    def save() -> None:
        with lock:
            text = json.dumps(out)
        with open(args.out + ".tmp", "w") as f:
            f.write(text)
        import os

        os.replace(args.out + ".tmp", args.out)

    def on_result(m: MoveBaseActionResult) -> None:
        with lock:
            out["results"].append((m.status.goal_id.id, m.status.status, m.status.text))

    def on_status(m: GoalStatusArray) -> None:
        with lock:
            out["statuses"].append([(s.goal_id.id, s.status) for s in m.status_list])

    rospy.Subscriber("/move_base/result", MoveBaseActionResult, on_result)
    rospy.Subscriber("/move_base/status", GoalStatusArray, on_status)
    client = actionlib.SimpleActionClient("move_base", MoveBaseAction)
    if not client.wait_for_server(rospy.Duration(60.0)):
        out["error"] = "no move_base action server"
        save()
        return 1
    out["stages"].append("server")

    def target(x: float, y: float, yaw: float = 0.0, frame: str = "map") -> MoveBaseGoal:
        g = MoveBaseGoal()
        g.target_pose.header.frame_id = frame
        g.target_pose.header.stamp = rospy.Time.now()
        g.target_pose.pose.position.x = x
        g.target_pose.pose.position.y = y
        g.target_pose.pose.orientation.z = math.sin(0.5 * yaw)
        g.target_pose.pose.orientation.w = math.cos(0.5 * yaw)
        return g

    feedback: list = []

    def on_feedback(fb) -> None:
        p = fb.base_position
        with lock:
            feedback.append(
                (time.monotonic(), p.header.frame_id, p.pose.position.x, p.pose.position.y)
            )

    def wait_result(timeout: float) -> tuple[int, str]:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            st = client.get_state()
            if st not in (GoalStatus.PENDING, GoalStatus.ACTIVE, GoalStatus.PREEMPTING):
                return st, client.get_goal_status_text()
            time.sleep(0.05)
        return client.get_state(), "timeout"

    # 0. The map as map_server serves it: /map and /map_metadata latched, static_map.
    from nav_msgs.msg import MapMetaData, OccupancyGrid
    from nav_msgs.srv import GetMap

    # (a busy machine can take a while to start sim_robot: generous timeouts)
    grid = rospy.wait_for_message("/map", OccupancyGrid, timeout=90.0)
    meta = rospy.wait_for_message("/map_metadata", MapMetaData, timeout=30.0)
    rospy.wait_for_service("/static_map", 30.0)
    served = rospy.ServiceProxy("/static_map", GetMap)().map
    out["map"] = {
        "stamp": grid.header.stamp.to_sec(),
        "size": [grid.info.width, grid.info.height],
        "meta_size": [meta.width, meta.height],
        "meta_resolution": meta.resolution,
        "served_size": [served.info.width, served.info.height],
        "served_same": list(served.data) == list(grid.data),
    }

    # 1. make_plan: the robot's pose as start (empty frame), does not move the robot.
    rospy.wait_for_service("/move_base/make_plan", 20.0)
    make_plan = rospy.ServiceProxy("/move_base/make_plan", GetPlan)
    req = GetPlanRequest()
    req.goal = target(gx, gy).target_pose
    req.tolerance = 0.0
    plan = make_plan(req).plan
    out["make_plan"] = {
        "n": len(plan.poses),
        "frame": plan.header.frame_id,
        "last": [plan.poses[-1].pose.position.x, plan.poses[-1].pose.position.y]
        if plan.poses
        else None,
    }
    req.goal = target(ux, uy).target_pose
    out["make_plan_unreachable"] = len(make_plan(req).plan.poses)
    out["stages"].append("make_plan")
    save()

    # 2. An unreachable goal is aborted with the reason.
    client.send_goal(target(ux, uy))
    st, text = wait_result(20.0)
    out["unreachable"] = {"state": st, "text": text}
    out["stages"].append("unreachable")
    save()

    # 3. A goal canceled on the way: PREEMPTED, and the robot stops.
    client.send_goal(target(fx, fy), feedback_cb=on_feedback)
    # on its way: 15 feedbacks and 0.3 m from the first (a cold start may JIT-compile a
    # kernel before the robot moves, while move_base's feedback already runs)
    end = time.monotonic() + 60.0
    while time.monotonic() < end:
        with lock:
            n, first, last = len(feedback), feedback[:1], feedback[-1:]
        if n >= 15 and math.dist(first[0][2:], last[0][2:]) > 0.3:
            break
        time.sleep(0.05)
    moved_from = feedback[0][2:] if feedback else None
    time.sleep(0.5)
    client.cancel_goal()
    st, text = wait_result(10.0)
    with lock:
        at_cancel = feedback[-1][2:] if feedback else None
        n_at_cancel = len(feedback)
    time.sleep(3.0)
    with lock:
        fb_after = len(feedback)
    out["cancel"] = {
        "state": st,
        "text": text,
        "feedback": n_at_cancel,
        "frame": feedback[0][1] if feedback else None,
        "moved_from": moved_from,
        "at_cancel": at_cancel,
        "feedback_after_cancel": fb_after - n_at_cancel,
    }
    # where the robot is a while after the cancel (make_plan's start is the robot)
    req.goal = target(gx, gy).target_pose
    p1 = make_plan(req).plan
    time.sleep(2.0)
    p2 = make_plan(req).plan
    out["cancel"]["still"] = [
        [p.poses[0].pose.position.x, p.poses[0].pose.position.y] if p.poses else None
        for p in (p1, p2)
    ]
    out["stages"].append("cancel")
    save()

    # 4. A goal preempted by a new one; the new one succeeds.
    client.send_goal(target(fx, fy))
    # preempt it once it is ACTIVE (a goal still PENDING would be RECALLED, not PREEMPTED)
    end = time.monotonic() + 30.0
    while time.monotonic() < end and client.get_state() != GoalStatus.ACTIVE:
        time.sleep(0.05)
    time.sleep(1.0)
    first_id = client.gh.comm_state_machine.action_goal.goal_id.id if client.gh else ""
    feedback.clear()
    client.send_goal(target(gx, gy, gyaw), feedback_cb=on_feedback)
    st, text = wait_result(args.timeout)
    with lock:
        first = [r for r in out["results"] if r[0] == first_id]
    out["preempt"] = {"first_id": first_id, "first": first}
    out["success"] = {
        "state": st,
        "text": text,
        "last_feedback": feedback[-1][2:] if feedback else None,
        "feedback": len(feedback),
    }
    out["stages"].append("success")
    save()

    # 5. A goal on /move_base_simple/goal becomes an action goal (seen in the status).
    pub = rospy.Publisher("/move_base_simple/goal", PoseStamped, queue_size=1, latch=True)
    n_before = len(out["statuses"])
    pub.publish(target(fx, fy).target_pose)
    end = time.monotonic() + 10.0
    seen_active = False
    while time.monotonic() < end and not seen_active:
        with lock:
            seen_active = any(
                s == GoalStatus.ACTIVE for arr in out["statuses"][n_before:] for _i, s in arr
            )
        time.sleep(0.05)
    out["simple_goal_active"] = seen_active
    with lock:
        out["statuses"] = out["statuses"][-20:]
    # 6. Cancel everything (an empty GoalID), as `rostopic pub /move_base/cancel` does.
    cancel = rospy.Publisher("/move_base/cancel", GoalID, queue_size=1, latch=True)
    time.sleep(0.5)
    n_res = len(out["results"])
    cancel.publish(GoalID())
    end = time.monotonic() + 10.0
    while time.monotonic() < end and len(out["results"]) <= n_res:
        time.sleep(0.05)
    with lock:
        out["cancel_all"] = out["results"][n_res:]
    # 7. clear_costmaps answers.
    rospy.wait_for_service("/move_base/clear_costmaps", 5.0)
    rospy.ServiceProxy("/move_base/clear_costmaps", Empty)()
    out["stages"].append("clear")
    save()

    # 8. sim_robot: a goal in base_link (0.5 m behind the robot) is judged in map; the time
    # limit counts from each goal and scales with its plan (set through dynamic_reconfigure).
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String

    sim_status: list = []
    rospy.Subscriber("/sim/status", String, lambda m: sim_status.append(m.data))
    # the cancel above brakes the robot: sample its pose once it stands still, or the goal
    # (transformed when it arrives) is 0.5 m behind a later pose than the one sampled
    end = time.monotonic() + 30.0
    still = 0
    while still < 3 and time.monotonic() < end:
        od = rospy.wait_for_message("/odom", Odometry, timeout=30.0)
        tw = od.twist.twist
        moving = abs(tw.linear.x) > 1e-3 or abs(tw.linear.y) > 1e-3 or abs(tw.angular.z) > 1e-3
        still = 0 if moving else still + 1
    q = od.pose.pose.orientation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    px, py = od.pose.pose.position.x, od.pose.pose.position.y
    expect = (px - 0.5 * math.cos(yaw), py - 0.5 * math.sin(yaw))
    time.sleep(0.5)
    del sim_status[:]
    behind = target(-0.5, 0.0, 0.0, frame="base_link").target_pose
    pub.publish(behind)
    end = time.monotonic() + 60.0
    while time.monotonic() < end and not any(x.startswith("reached") for x in sim_status):
        time.sleep(0.1)
    out["frame_goal"] = {"expect": list(expect), "status": list(sim_status[-3:])}
    import dynamic_reconfigure.client

    sim_conf = dynamic_reconfigure.client.Client("/simulation", timeout=30.0)
    # the per-goal limit: max(time_limit, time_limit_factor x first plan length / v_max)
    # (a 3 s floor: the goal's first plan crosses four ROS processes before sim_robot scales
    # the limit with it; 0.5 x the ~2.7 m plan / 0.25 m/s is still above it)
    sim_conf.update_configuration({"time_limit": 3.0, "time_limit_factor": 0.5})
    del sim_status[:]
    from rosgraph_msgs.msg import Clock

    out["goal_timeout_t0"] = rospy.wait_for_message("/clock", Clock, timeout=10.0).clock.to_sec()
    pub.publish(target(2.3, 2.0).target_pose)
    end = time.monotonic() + 60.0
    while time.monotonic() < end and not any(x.startswith("timeout") for x in sim_status):
        time.sleep(0.1)
    out["goal_timeout"] = list(sim_status[-3:])
    cancel.publish(GoalID())
    out["stages"].append("done")
    save()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

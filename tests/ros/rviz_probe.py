"""A ROS client for the RViz test (run with the ROS interpreter, .venv-ros/bin/python).

Follows /odom, /sim/status and /move_base_simple/goal (what RViz's "2D Nav Goal" tool
publishes) and rewrites a small JSON file with the latest state every 0.1 s, so the test can
poll it: the robot's pose and speed, every goal seen, the statuses since each goal.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import threading
import time


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--timeout", type=float, default=120.0, help="wall seconds")
    args = ap.parse_args()

    import rosgraph
    import rospy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String

    master = rosgraph.Master("/hybrid_planner_rviz_probe_setup")
    t_end = time.monotonic() + args.timeout
    while time.monotonic() < t_end:
        try:
            if master.hasParam("/use_sim_time"):
                break
        except OSError:
            pass
        time.sleep(0.1)
    rospy.init_node("hybrid_planner_rviz_probe", anonymous=True, disable_signals=True)
    lock = threading.Lock()
    state: dict = {"odom": None, "max_speed": 0.0, "goals": [], "sim_status": []}

    def on_odom(m: Odometry) -> None:
        p = m.pose.pose
        yaw = 2.0 * math.atan2(p.orientation.z, p.orientation.w)
        v = m.twist.twist.linear.x
        with lock:
            state["odom"] = [m.header.stamp.to_sec(), p.position.x, p.position.y, yaw, v]
            state["max_speed"] = max(state["max_speed"], abs(v))

    def on_goal(m: PoseStamped) -> None:
        q = m.pose.orientation
        with lock:
            state["goals"].append(
                {
                    "t": rospy.Time.now().to_sec(),
                    "frame": m.header.frame_id,
                    "x": m.pose.position.x,
                    "y": m.pose.position.y,
                    "yaw": 2.0 * math.atan2(q.z, q.w),
                }
            )

    def on_sim(m: String) -> None:
        with lock:
            state["sim_status"].append([rospy.Time.now().to_sec(), m.data])

    rospy.Subscriber("/odom", Odometry, on_odom, queue_size=10)
    rospy.Subscriber("/move_base_simple/goal", PoseStamped, on_goal, queue_size=10)
    rospy.Subscriber("/sim/status", String, on_sim, queue_size=10)
    tmp = args.out + ".tmp"
    while time.monotonic() < t_end:
        with lock:
            text = json.dumps(state)
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, args.out)
        time.sleep(0.1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

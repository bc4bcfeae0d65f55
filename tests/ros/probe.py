"""A ROS client for the integration test (run with the ROS interpreter, .venv-ros/bin/python).

Waits for the stack (the planner's latched /global_costmap, /odom, a goal subscriber), sends a
goal on /move_base_simple/goal as RViz does, records /odom, /sim/status and /apf/status,
lowers ``max_speed`` through ``/apf_local``'s dynamic_reconfigure server once the robot
drives at speed and restores it a while later, and stops at a terminal sim status (or the
timeout). Writes what it saw as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
import time


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--goal", required=True, help="x,y,yaw")
    ap.add_argument("--slow-speed", type=float, default=0.1)
    ap.add_argument("--trigger-speed", type=float, default=0.2)
    ap.add_argument("--slow-for", type=float, default=3.0, help="simulated seconds")
    ap.add_argument("--timeout", type=float, default=60.0, help="wall seconds")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    gx, gy, gyaw = (float(v) for v in args.goal.split(","))

    import rosgraph
    import rospy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import OccupancyGrid, Odometry, Path
    from std_msgs.msg import String

    # /use_sim_time is read at init_node: wait until roslaunch has set it.
    master = rosgraph.Master("/hybrid_planner_probe_setup")
    t_wait = time.monotonic() + args.timeout
    while time.monotonic() < t_wait:
        try:
            if master.hasParam("/use_sim_time"):
                break
        except OSError:
            pass
        time.sleep(0.1)
    rospy.init_node("hybrid_planner_probe", anonymous=True, disable_signals=True)
    lock = threading.Lock()
    out: dict = {
        "odom": [],
        "sim_status": [],
        "apf_status": [],
        "paths": 0,
        "costmap": None,
        "footprint": None,
        "events": {},
    }

    def on_odom(m: Odometry) -> None:
        with lock:
            out["odom"].append(
                (
                    m.header.stamp.to_sec(),
                    m.pose.pose.position.x,
                    m.pose.pose.position.y,
                    m.twist.twist.linear.x,
                )
            )

    def on_sim(m: String) -> None:
        with lock:
            out["sim_status"].append((rospy.Time.now().to_sec(), m.data))

    def on_apf(m: String) -> None:
        with lock:
            out["apf_status"].append((rospy.Time.now().to_sec(), m.data))

    def on_path(m: Path) -> None:
        with lock:
            out["paths"] += 1
            out["path_len"] = len(m.poses)

    def on_costmap(m: OccupancyGrid) -> None:
        vals = set(m.data)
        with lock:
            out["costmap"] = {
                "width": m.info.width,
                "height": m.info.height,
                "frame": m.header.frame_id,
                "min": min(vals),
                "max": max(vals),
                "has_99": 99 in vals,
                "has_100": 100 in vals,
            }

    rospy.Subscriber("/odom", Odometry, on_odom, queue_size=50)
    rospy.Subscriber("/sim/status", String, on_sim, queue_size=10)
    rospy.Subscriber("/apf/status", String, on_apf, queue_size=10)
    rospy.Subscriber("/global_path", Path, on_path, queue_size=10)
    rospy.Subscriber("/global_costmap", OccupancyGrid, on_costmap, queue_size=1)
    from geometry_msgs.msg import PolygonStamped

    def on_footprint(m: PolygonStamped) -> None:
        with lock:
            out["footprint"] = {
                "frame": m.header.frame_id,
                "points": [(p.x, p.y) for p in m.polygon.points],
            }

    rospy.Subscriber("/footprint", PolygonStamped, on_footprint, queue_size=1)
    goal_pub = rospy.Publisher("/move_base_simple/goal", PoseStamped, queue_size=1, latch=True)

    t0 = time.monotonic()
    deadline = t0 + args.timeout

    def wall() -> float:
        return time.monotonic() - t0

    # ---- wait for the stack
    while time.monotonic() < deadline:
        with lock:
            ready = out["costmap"] is not None and bool(out["odom"])
        if ready and goal_pub.get_num_connections() > 0:
            break
        time.sleep(0.05)
    else:
        out["error"] = "the stack did not come up"
        return finish(out, args.out)
    out["events"]["ready_wall"] = wall()
    ps = PoseStamped()
    ps.header.stamp = rospy.Time.now()
    ps.header.frame_id = "map"
    ps.pose.position.x, ps.pose.position.y = gx, gy
    ps.pose.orientation.z, ps.pose.orientation.w = math.sin(gyaw / 2), math.cos(gyaw / 2)
    goal_pub.publish(ps)
    out["events"]["goal_sent"] = rospy.Time.now().to_sec()
    out["events"]["goal_sent_wall"] = wall()
    import dynamic_reconfigure.client

    reconf = dynamic_reconfigure.client.Client("/apf_local", timeout=30.0)
    original = reconf.get_configuration(timeout=10.0)["max_speed"]
    out["events"]["max_speed_original"] = original
    phase = "wait_speed"
    while time.monotonic() < deadline:
        time.sleep(0.05)
        now = rospy.Time.now().to_sec()
        with lock:
            v = out["odom"][-1][3] if out["odom"] else 0.0
            statuses = [s for _, s in out["sim_status"]]
        if phase == "wait_speed" and v >= args.trigger_speed:
            reconf.update_configuration({"max_speed": args.slow_speed})
            out["events"]["slow_set"] = now
            phase = "slow"
        elif phase == "slow" and now >= out["events"]["slow_set"] + args.slow_for:
            reconf.update_configuration({"max_speed": original})
            out["events"]["speed_restored"] = now
            phase = "drive"
        if any(s.startswith(("reached", "collision")) for s in statuses) and phase == "drive":
            break
        if any(s.startswith("collision") for s in statuses):
            break
    out["events"]["end"] = rospy.Time.now().to_sec()
    out["events"]["end_wall"] = wall()
    # the last /apf/status: the local planner sees the arrival on its next scan, later than
    # the simulator under load
    t_end = time.monotonic() + 3.0
    while time.monotonic() < t_end:
        with lock:
            if any(st.startswith(("reached", "stuck")) for _, st in out["apf_status"]):
                break
        time.sleep(0.05)
    return finish(out, args.out)


def finish(out: dict, path: str) -> int:
    with open(path, "w", encoding="utf-8") as f:
        json.dump(out, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""A ROS client for the apf_local obstacle-layer test (run with the ROS interpreter): feeds a
standalone ``apf_local`` an all-free ``/map``, a fixed ``/odom`` and a ``/scan`` that sees a
wall the map does not have (0.35 m to the robot's left), sends a straight ``/global_path``
along the wall (again every second, each one re-taking the plan's clearance), and records
the repulsion range the node applies (the ``apf/rho0`` marker on ``apf/forces``); writes
JSON."""

from __future__ import annotations

import argparse
import json
import math
import threading
import time

WALL = 0.35  # m to the left of the robot
ROBOT = (1.0, 2.01)  # off the cell edges: the wall hits land in row 47 (2.35..2.40 m)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--timeout", type=float, default=70.0, help="wall seconds")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()

    import rospy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import OccupancyGrid, Odometry, Path
    from sensor_msgs.msg import LaserScan
    from visualization_msgs.msg import MarkerArray

    rospy.init_node("hybrid_planner_apf_layers_probe", anonymous=True, disable_signals=True)
    lock = threading.Lock()
    out: dict = {"rho0": [], "paths": 0}

    def on_forces(m: MarkerArray) -> None:
        for mk in m.markers:
            if mk.ns == "apf/rho0":
                with lock:
                    out["rho0"].append((out["paths"], 0.5 * float(mk.scale.x)))

    rospy.Subscriber("/apf/forces", MarkerArray, on_forces, queue_size=20)
    from std_msgs.msg import String

    out["status"] = []
    rospy.Subscriber("/apf/status", String, lambda m: out["status"].append(m.data))
    map_pub = rospy.Publisher("/map", OccupancyGrid, queue_size=1, latch=True)
    odom_pub = rospy.Publisher("/odom", Odometry, queue_size=5)
    scan_pub = rospy.Publisher("/scan", LaserScan, queue_size=5)
    path_pub = rospy.Publisher("/global_path", Path, queue_size=1, latch=True)

    grid = OccupancyGrid()
    grid.header.frame_id = "map"
    grid.info.resolution = 0.05
    grid.info.width, grid.info.height = 160, 80
    grid.info.origin.orientation.w = 1.0
    grid.data = [0] * (160 * 80)
    map_pub.publish(grid)

    n = 360
    inc = 2.0 * math.pi / n
    ranges = []
    for i in range(n):
        a = -math.pi + i * inc
        s = math.sin(a)
        r = WALL / s if s > 0.05 else math.inf
        ranges.append(r if r < 3.5 else math.inf)

    def publish_state() -> None:
        now = rospy.Time.now()
        od = Odometry()
        od.header.stamp = now
        od.header.frame_id = "odom"
        od.child_frame_id = "base_link"
        od.pose.pose.position.x, od.pose.pose.position.y = ROBOT
        od.pose.pose.orientation.w = 1.0
        odom_pub.publish(od)
        sc = LaserScan()
        sc.header.stamp = now
        sc.header.frame_id = "base_link"
        sc.angle_min, sc.angle_increment = -math.pi, inc
        sc.angle_max = -math.pi + (n - 1) * inc
        sc.range_min, sc.range_max = 0.12, 3.5
        sc.ranges = ranges
        scan_pub.publish(sc)

    def publish_path() -> None:
        p = Path()
        p.header.stamp = rospy.Time.now()
        p.header.frame_id = "map"
        for k in range(41):
            ps = PoseStamped()
            ps.header.frame_id = "map"
            ps.pose.position.x = ROBOT[0] + 0.05 * k
            ps.pose.position.y = ROBOT[1]
            ps.pose.orientation.w = 1.0
            p.poses.append(ps)
        path_pub.publish(p)
        with lock:
            out["paths"] += 1

    end = time.monotonic() + args.timeout
    while time.monotonic() < end and scan_pub.get_num_connections() == 0:
        time.sleep(0.1)
    out["connected"] = scan_pub.get_num_connections() > 0
    t_next_path = time.monotonic() + 2.0

    def settled() -> bool:
        """Ten samples taken three plans after the node's first marker (the node may start
        slowly: a cold numba cache)."""
        with lock:
            if not out["rho0"]:
                return False
            k0 = out["rho0"][0][0]
            return sum(1 for k, _r in out["rho0"] if k >= k0 + 3) >= 10

    while time.monotonic() < end and not settled():
        publish_state()
        if time.monotonic() >= t_next_path:
            publish_path()
            t_next_path = time.monotonic() + 1.0
        time.sleep(0.1)
    with lock:
        data = dict(out)
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(data, f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

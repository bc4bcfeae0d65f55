"""A ROS client for the world != map test (run with the ROS interpreter): records what
``/map`` says at a point (the map the robot knows), what ``/global_costmap`` says there over
time (the obstacle layer), what ``/sim/world`` (the ground truth) and
``/global_costmap/obstacle_layer`` (the layer alone) say there, and ``/sim/status`` until a
terminal status or the timeout; writes JSON."""

from __future__ import annotations

import argparse
import json
import threading
import time


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--at", required=True, help="x,y of the point to watch")
    ap.add_argument("--timeout", type=float, default=60.0, help="wall seconds")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    px, py = (float(v) for v in args.at.split(","))

    import rosgraph
    import rospy
    from nav_msgs.msg import OccupancyGrid
    from std_msgs.msg import String

    master = rosgraph.Master("/hybrid_planner_world_probe_setup")
    t_wait = time.monotonic() + args.timeout
    while time.monotonic() < t_wait:
        try:
            if master.hasParam("/use_sim_time"):
                break
        except OSError:
            pass
        time.sleep(0.1)
    rospy.init_node("hybrid_planner_world_probe", anonymous=True, disable_signals=True)
    lock = threading.Lock()
    out: dict = {
        "map_value": None,
        "world_value": None,
        "costmap_values": [],
        "layer_values": [],
        "sim_status": [],
    }

    def cell(m: OccupancyGrid) -> int | None:
        info = m.info
        ix = int((px - info.origin.position.x) / info.resolution)
        iy = int((py - info.origin.position.y) / info.resolution)
        if 0 <= ix < info.width and 0 <= iy < info.height:
            return int(m.data[iy * info.width + ix])
        return None

    def on_map(m: OccupancyGrid) -> None:
        with lock:
            out["map_value"] = cell(m)

    def on_costmap(m: OccupancyGrid) -> None:
        with lock:
            out["costmap_values"].append(cell(m))

    def on_world(m: OccupancyGrid) -> None:
        with lock:
            out["world_value"] = cell(m)

    def on_layer(m: OccupancyGrid) -> None:
        with lock:
            out["layer_values"].append(cell(m))

    def on_status(m: String) -> None:
        with lock:
            out["sim_status"].append(m.data)

    rospy.Subscriber("map", OccupancyGrid, on_map, queue_size=1)
    rospy.Subscriber("global_costmap", OccupancyGrid, on_costmap, queue_size=5)
    rospy.Subscriber("sim/status", String, on_status, queue_size=10)
    rospy.Subscriber("sim/world", OccupancyGrid, on_world, queue_size=1)
    rospy.Subscriber("global_costmap/obstacle_layer", OccupancyGrid, on_layer, queue_size=5)
    end = time.monotonic() + args.timeout
    while time.monotonic() < end:
        with lock:
            last = out["sim_status"][-1] if out["sim_status"] else ""
        if last.split(":")[0] in ("reached", "collision", "timeout", "stuck"):
            break
        time.sleep(0.2)
    with lock:
        text = json.dumps(out)
    with open(args.out, "w", encoding="utf-8") as f:
        f.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Drives the ROS studio (studio.ros_app.RosStudio) against the live stack, in-process.

Run with the ROS interpreter (.venv-ros/bin/python) and the test's ROS environment. It starts
the studio on a free port, sends a goal the way a click does, waits until the path handle
shows the planner's /global_path, moves sliders the way a browser does (``handle.value = v``
runs the callbacks synchronously) and reads the parameters back from the server. Then it
follows the master: the test kills roscore, brings one back and launches the nodes again.

Writes ``OUT`` as JSON in stages: ``data``, ``disconnected``, ``reconnected``, ``updated``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import yaml


def _wait(pred: Callable[[], Any], timeout: float, interval: float = 0.05) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = pred()
        if value:
            return value
        time.sleep(interval)
    return pred()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--goal", required=True, help="x,y")
    ap.add_argument("--export-dir", required=True)
    ap.add_argument("--timeout", type=float, default=80.0)
    args = ap.parse_args()
    gx, gy = (float(v) for v in args.goal.split(","))
    deadline = time.monotonic() + args.timeout

    def left() -> float:
        return max(0.5, deadline - time.monotonic())

    out: dict[str, Any] = {"stages": []}

    def write(stage: str) -> None:
        out["stages"].append(stage)
        tmp = args.out + ".tmp"
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(out, f)
        os.replace(tmp, args.out)

    from studio.ros_app import RosStudio

    studio = RosStudio(port=0, check_period=0.3, export_dir=args.export_dir)
    studio.start()
    try:
        out["url"] = studio.url
        out["connected"] = bool(studio.bridge.wait_connected(timeout=min(20.0, left())))
        if not out["connected"]:
            out["error"] = f"bridge state {studio.bridge.state}"
            write("data")
            return 1

        # an independent subscriber to compare the shown path with what the planner published
        import rospy
        from nav_msgs.msg import Path

        published: list[list[list[float]]] = []
        lock = threading.Lock()

        def on_path(m: Any) -> None:
            pts = [[p.pose.position.x, p.pose.position.y] for p in m.poses]
            with lock:
                published.append(pts)

        sub = rospy.Subscriber("/global_path", Path, on_path, queue_size=10)

        # the planner has the map once it published its costmap: send the goal as a click does
        out["costmap_before_goal"] = bool(
            _wait(lambda: studio.bridge.latest().costmap is not None, min(30.0, left()))
        )
        out["params_seeded"] = bool(_wait(lambda: studio.params_seeded, min(10.0, left())))
        out["seeded_weight"] = studio.params.global_planner.weight
        out["server_weight"] = rospy.get_param("/astar_global/weight", None)
        out["seeded_max_speed"] = studio.params.local_planner.max_speed
        out["slider_max_speed_before"] = studio.param_controls["apf_local.max_speed"].handle.value
        out["goal_sent"] = studio.send_goal((gx, gy))

        def shown_matches() -> bool:
            shown = studio.shown_path
            if shown.shape[0] == 0:
                return False
            with lock:
                pubs = list(published)
            return any(
                len(p) == shown.shape[0] and np.allclose(np.asarray(p), shown, atol=1e-9)
                for p in pubs
            )

        out["path_matches"] = bool(_wait(shown_matches, min(30.0, left())))

        def drawn() -> tuple[Any, Any, bool]:
            # the segments, then the shown path (the view writes them in the other order): a
            # replan between the two reads gives a mismatch, and the next try a match
            seg = np.asarray(studio.scene.path.points)
            shown = studio.shown_path
            ok = bool(
                seg.shape[0] == max(0, shown.shape[0] - 1)
                and np.allclose(seg[:, 0, :2], shown[:-1], atol=1e-5)
                and np.allclose(seg[:, 1, :2], shown[1:], atol=1e-5)
            )
            return seg, shown, ok

        last: dict[str, Any] = {}

        def drawn_matches() -> bool:
            last["drawn"] = drawn()
            return last["drawn"][2]

        _wait(drawn_matches, min(10.0, left()))
        seg, shown, ok = last["drawn"]
        out["shown_path"] = shown.tolist()
        out["path_segments"] = int(seg.shape[0])
        # the drawn segments are the path's polyline
        out["segments_match"] = ok
        with lock:
            out["published_count"] = len(published)
        # /map (latched, from sim_robot) may connect after /global_costmap under load
        out["map_shown"] = bool(
            _wait(
                lambda: studio.bridge.latest().map is not None and studio.scene.map_image.visible,
                min(20.0, left()),
            )
        )
        snap = studio.bridge.latest()
        out["map_shape"] = list(snap.map.data.shape) if snap.map is not None else None
        out["costmap_shown"] = bool(studio.scene.has_costmap)
        # the robot drives: odometry, trajectory, laser hits, forces
        _wait(lambda: len(studio.trajectory) >= 5, min(15.0, left()))
        # the nodes start up beside the studio on a two-core machine: give the streams a few
        # seconds to reach their steady rates before sampling them
        _wait(
            lambda: (
                studio.rates.rate("odom") > 5.0
                and np.asarray(studio.scene.laser_hits.points).shape[0] > 50
            ),
            min(10.0, left()),
        )
        out["trajectory_points"] = len(studio.trajectory)
        pose = studio.robot_pose
        out["robot_pose"] = None if pose is None else [pose.x, pose.y, pose.theta]
        out["laser_hits"] = int(np.asarray(studio.scene.laser_hits.points).shape[0])
        out["forces_visible"] = bool(studio.scene.forces.visible)
        out["rates"] = {k: studio.rates.rate(k) for k in ("odom", "scan", "forces")}

        # sliders -> the nodes' parameters
        ctl = studio.param_controls["apf_local.max_speed"]
        ctl.handle.value = 0.15
        out["param_after_slider"] = rospy.get_param("/apf_local/max_speed")
        studio.param_controls["inflation_layer.inflation_radius"].handle.value = 0.6
        out["inflation_after_slider"] = rospy.get_param("/inflation_layer/inflation_radius")
        ctl.handle.value = 99.0  # out of bounds
        out["param_after_bad"] = rospy.get_param("/apf_local/max_speed")
        out["slider_after_bad"] = ctl.handle.value
        ctl.handle.value = 1.5  # within bounds, above robot.max_vel_x (cross-field rule)
        out["param_after_cross"] = rospy.get_param("/apf_local/max_speed")
        out["slider_after_cross"] = ctl.handle.value
        out["messages"] = list(studio.messages)
        _name, data = studio.export_params("ros1")
        doc = yaml.safe_load(data)
        out["export_max_speed"] = doc["apf_local"]["max_speed"]
        out["export_inflation"] = doc["inflation_layer"]["inflation_radius"]
        out["export_saved"] = str(studio.last_saved) if studio.last_saved else None
        out["status_connected"] = studio.status_text()
        out["state_history"] = list(studio.state_history)
        sub.unregister()
        write("data")

        # the test kills roscore
        _wait(lambda: studio.state == "disconnected", min(20.0, left()))
        out["state_after_kill"] = studio.state
        time.sleep(2 * 0.5)  # one status refresh
        out["status_disconnected"] = studio.status_text()
        out["set_while_disconnected"] = studio.set_param("apf_local.max_speed", 0.2)
        write("disconnected")

        # the test starts a new roscore on the same port
        _wait(lambda: studio.state == "connected", min(25.0, left()))
        out["state_after_restart"] = studio.state
        time.sleep(0.6)
        out["status_reconnected"] = studio.status_text()
        path_version = studio.bridge.version("path")
        write("reconnected")

        # the test launches the nodes again: the display follows the new graph
        def updated() -> bool:
            return (
                studio.bridge.version("path") > path_version
                and studio.shown_path.shape[0] > 0
                and abs(studio.params.local_planner.max_speed - 0.25) < 1e-9
            )

        out["updated"] = bool(_wait(updated, min(40.0, left())))
        out["updated_path"] = studio.shown_path.tolist()
        out["updated_slider_max_speed"] = studio.param_controls["apf_local.max_speed"].handle.value
        out["state_history"] = list(studio.state_history)
        write("updated")
    except Exception as exc:  # report, do not hang the test
        out["error"] = f"{type(exc).__name__}: {exc}"
        write("error")
        return 1
    finally:
        studio.stop()
        rospy_mod = sys.modules.get("rospy")
        if rospy_mod is not None:
            rospy_mod.signal_shutdown("probe done")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Drives planner.ros1.bridge against the live stack (run with the ROS interpreter).

Writes ``OUT`` as JSON in stages: ``data`` once every topic has arrived (shapes and values),
then ``disconnected`` when the master goes away, then ``reconnected`` when a master is back.
"""

from __future__ import annotations

import argparse
import json
import sys
import time


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--timeout", type=float, default=60.0)
    args = ap.parse_args()

    from planner.ros1.bridge import RosBridge

    out: dict = {"stages": []}

    def write() -> None:
        with open(args.out + ".tmp", "w", encoding="utf-8") as f:
            json.dump(out, f)
        import os

        os.replace(args.out + ".tmp", args.out)

    bridge = RosBridge(check_period=0.3).start()
    deadline = time.monotonic() + args.timeout
    out["connected"] = bridge.wait_connected(timeout=20.0)
    keys = ("map", "costmap", "path", "odom", "scan", "forces", "sim_status")
    while time.monotonic() < deadline:
        snap = bridge.latest()
        if (
            all(getattr(snap, k) is not None for k in keys)
            and snap.path is not None
            and len(snap.path)
        ):
            break
        time.sleep(0.1)
    snap = bridge.latest()
    out["missing"] = [k for k in keys if getattr(snap, k) is None]
    if snap.map is not None:
        out["map_shape"] = list(snap.map.data.shape)
        out["map_resolution"] = snap.map.resolution
    if snap.costmap is not None:
        out["costmap_max"] = int(snap.costmap.grid.data.max())
    if snap.path is not None:
        out["path_shape"] = list(snap.path.shape)
    if snap.scan is not None:
        out["scan_beams"] = len(snap.scan)
    if snap.odom is not None:
        out["odom_frame"] = snap.odom.frame_id
    if snap.forces is not None:
        out["forces_total"] = snap.forces.total.tolist()
        out["has_lookahead"] = snap.forces.lookahead is not None
    import rospy

    names = bridge.set_params({"apf_local.movement_time_allowance": 11.0})
    out["set_names"] = names
    out["set_value"] = rospy.get_param(names["apf_local.movement_time_allowance"])
    try:
        bridge.set_params({"apf_local.max_speed": 99.0})
        out["bad_value_rejected"] = False
    except ValueError:
        out["bad_value_rejected"] = True
    out["stages"].append("data")
    write()
    while time.monotonic() < deadline and bridge.state != "disconnected":
        time.sleep(0.05)
    out["stages"].append(bridge.state)
    write()
    while time.monotonic() < deadline and bridge.state != "connected":
        time.sleep(0.05)
    out["stages"].append("reconnected" if bridge.state == "connected" else bridge.state)
    write()
    bridge.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())

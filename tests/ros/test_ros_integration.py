"""The ROS 1 stack end to end: a private roscore, `hybrid-planner ros launch` on a bundled
scenario, a goal from a client, a real `rosbag record`, and a live parameter change.

One launch serves the whole module (the ``run`` fixture); the tests assert on what it saw.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planner.ros1.launch import RECORD_TOPICS, REPO_ROOT, ros_tool, stop_process
from planner.sim.scenario import load_scenario

SCENARIO = REPO_ROOT / "maps" / "scenarios" / "wall_goal.yaml"
GOAL = (5.3, 2.0, 0.0)
SLOW = 0.1
WALL_TIMEOUT = 75.0


@pytest.fixture(scope="module")
def run(ros_graph: Any) -> dict[str, Any]:
    g = ros_graph
    procs = g.procs
    bag = g.tmp / "run.bag"
    recorder = procs.start(
        "rosbag",
        [ros_tool("rosbag") or "/usr/bin/rosbag", "record", "-O", str(bag), *RECORD_TOPICS],
    )
    t0 = time.monotonic()
    launch = procs.start(
        "launch",
        [
            sys.executable,
            "-m",
            "planner.cli.ros",
            "launch",
            str(SCENARIO),
            "--no-goal",
        ],
    )
    out = g.tmp / "probe.json"
    probe = procs.start(
        "probe",
        [
            str(g.python),
            str(Path(__file__).with_name("probe.py")),
            "--goal",
            ",".join(str(v) for v in GOAL),
            "--slow-speed",
            str(SLOW),
            "--timeout",
            str(WALL_TIMEOUT - 10),
            "--out",
            str(out),
        ],
    )
    bridge_out = g.tmp / "bridge.json"
    bridge = procs.start(
        "bridge",
        [
            str(g.python),
            str(Path(__file__).with_name("bridge_probe.py")),
            "--out",
            str(bridge_out),
            "--timeout",
            str(WALL_TIMEOUT),
        ],
    )
    try:
        probe.wait(timeout=WALL_TIMEOUT)
    except subprocess.TimeoutExpired:
        pass
    wall = time.monotonic() - t0
    stop_process(probe, grace=2.0)
    stop_process(recorder, grace=10.0)  # SIGINT: rosbag closes the bag
    launch_status = stop_process(launch, grace=15.0)
    launch_log = procs.log("launch")
    # The bridge: lose the master, then bring one back on the same port.
    bridge_data = _bridge_stages(g, bridge, bridge_out)
    assert out.exists(), f"probe wrote nothing\n{procs.log('probe')[-3000:]}\n{launch_log[-3000:]}"
    data = json.loads(out.read_text())
    data.update(
        bag=str(bag),
        wall=wall,
        launch_log=launch_log,
        launch_status=launch_status,
        tmp=str(g.tmp),
        bridge=bridge_data,
    )
    assert "error" not in data, f"{data['error']}\n{launch_log[-4000:]}"
    return data


def _wait_for_stage(path: Path, stage: str, proc: subprocess.Popen[Any], timeout: float) -> dict:
    deadline = time.monotonic() + timeout
    data: dict[str, Any] = {}
    while time.monotonic() < deadline:
        if path.exists():
            data = json.loads(path.read_text())
            if stage in data["stages"]:
                return data
        if proc.poll() is not None and path.exists():
            return json.loads(path.read_text())
        time.sleep(0.1)
    return data


def _bridge_stages(g: Any, bridge: subprocess.Popen[Any], out: Path) -> dict[str, Any]:
    data = _wait_for_stage(out, "data", bridge, 10.0)
    if "data" not in data.get("stages", []):
        stop_process(bridge, grace=2.0)
        return data
    stop_process(g.core, grace=5.0)
    data = _wait_for_stage(out, "disconnected", bridge, 10.0)
    g.core = g.procs.start(
        "roscore2", [ros_tool("roscore") or "/usr/bin/roscore", "-p", str(g.port)]
    )
    data = _wait_for_stage(out, "reconnected", bridge, 20.0)
    stop_process(bridge, grace=2.0)
    return data


def _status(data: dict[str, Any], prefix: str) -> list[tuple[float, str]]:
    return [(t, s) for t, s in data["sim_status"] if s.startswith(prefix)]


def test_robot_reaches_the_goal_without_collision(run: dict[str, Any]) -> None:
    odom = run["odom"]
    assert odom, run["launch_log"][-3000:]
    assert not _status(run, "collision"), _status(run, "collision")
    reached = _status(run, "reached")
    assert reached, f"not reached; statuses {run['sim_status'][-5:]}\n{run['launch_log'][-3000:]}"
    t, x, y, _v = odom[-1]
    sc = load_scenario(SCENARIO)
    tol = sc.params.local_planner.xy_goal_tolerance
    assert math.hypot(x - GOAL[0], y - GOAL[1]) <= tol + 0.02, (x, y)
    t_goal = reached[0][0] - run["events"]["goal_sent"]
    assert 0 < t_goal < sc.params.simulation.time_limit
    # The local planner reports the arrival too.
    assert any(s.startswith("reached") for _t, s in run["apf_status"]), run["apf_status"]
    # Figures for the report (pytest -s shows them).
    print(
        f"\nROS run: goal reached {t_goal:.2f} s (sim) after the goal was sent, "
        f"wall {run['wall']:.1f} s for the whole test run, stack ready after "
        f"{run['events']['ready_wall']:.1f} s"
    )


def test_the_planner_publishes_the_footprint_at_the_robot(run: dict[str, Any]) -> None:
    fp = run["footprint"]
    assert fp is not None and fp["frame"] == "map"
    pts = np.asarray(fp["points"])
    assert pts.shape == (32, 2)  # the disc of robot_radius, as a polygon
    t, x, y, _v = run["odom"][-1]
    r = load_scenario(SCENARIO).params.robot.robot_radius
    # around the robot (published 10 Hz while it moves: within a step or so of the last odom)
    centre = pts.mean(axis=0)
    assert np.allclose(np.hypot(*(pts - centre).T), r, atol=1e-5)
    assert math.hypot(pts[:, 0].mean() - x, pts[:, 1].mean() - y) < 0.1


def test_global_costmap_uses_the_costmap_2d_translation(run: dict[str, Any]) -> None:
    cm = run["costmap"]
    assert cm["frame"] == "map"
    assert cm["min"] >= -1 and cm["max"] == 100
    assert cm["has_99"] and cm["has_100"]
    assert run["paths"] >= 1


def test_live_max_speed_change_slows_the_robot(run: dict[str, Any]) -> None:
    ev = run["events"]
    assert "slow_set" in ev and "speed_restored" in ev, ev
    odom = run["odom"]
    before = [v for t, _x, _y, v in odom if t <= ev["slow_set"]]
    # The low-pass filter needs a moment after the change: skip 1.5 s.
    during = [v for t, _x, _y, v in odom if ev["slow_set"] + 1.5 <= t <= ev["speed_restored"]]
    after = [v for t, _x, _y, v in odom if t > ev["speed_restored"] + 1.5]
    assert max(before) >= 0.19
    assert during, "no odometry while slowed down"
    assert max(during) <= SLOW + 0.01, max(during)
    assert max(after) >= 0.2, "the original max_speed was not restored"
    assert "parameters changed: max_speed=0.1" in run["launch_log"]
    print(
        f"\nmax_speed {ev['max_speed_original']} -> {SLOW}: top speed {max(before):.3f} m/s "
        f"before, {max(during):.3f} m/s while slowed, {max(after):.3f} m/s after restoring"
    )


def _analyze_with_project(bag: str, out: Path) -> dict[str, Any] | None:
    """``hybrid-planner bag analyze`` (planner/cli/bag.py); None if that is not available."""
    code = textwrap.dedent(
        """
        import argparse, sys
        try:
            from planner.cli.bag import add_cli
            from planner.cli.common import run_command
        except ImportError as exc:
            print("unavailable:", exc); sys.exit(3)
        ap = argparse.ArgumentParser(prog="hybrid-planner")
        add_cli(ap.add_subparsers(dest="command", required=True))
        args = ap.parse_args(sys.argv[1:])
        sys.exit(run_command(args))
        """
    )
    r = subprocess.run(
        [sys.executable, "-c", code, "bag", "analyze", bag, "--json", str(out), "--no-png"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO_ROOT,
    )
    if r.returncode == 3:
        return None
    assert r.returncode == 0, r.stdout + r.stderr
    result: dict[str, Any] = json.loads(out.read_text())
    return result


def test_rosbag_record_and_bag_analyze(run: dict[str, Any], ros_graph: Any) -> None:
    bag = Path(run["bag"])
    assert bag.exists(), f"rosbag left no bag: {sorted(p.name for p in bag.parent.iterdir())}"
    # The real rosbag API (ROS interpreter): topics and the final position.
    check = textwrap.dedent(
        """
        import json, sys, rosbag
        with rosbag.Bag(sys.argv[1]) as b:
            info = b.get_type_and_topic_info().topics
            last = None
            for _t, m, _ts in b.read_messages(topics=["/odom"]):
                last = (m.pose.pose.position.x, m.pose.pose.position.y)
            n_path = sum(1 for _ in b.read_messages(topics=["/global_path"]))
        print(json.dumps({"topics": {k: v.message_count for k, v in info.items()},
                          "last": last, "paths": n_path}))
        """
    )
    r = subprocess.run(
        [str(ros_graph.python), "-c", check, str(bag)],
        capture_output=True,
        text=True,
        timeout=60,
        env=ros_graph.env,
    )
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout.strip().splitlines()[-1])
    for topic in ("/odom", "/scan", "/global_path", "/cmd_vel", "/tf", "/move_base_simple/goal"):
        assert info["topics"].get(topic, 0) > 0, (topic, info["topics"])
    assert math.hypot(info["last"][0] - GOAL[0], info["last"][1] - GOAL[1]) < 0.15
    analysis = _analyze_with_project(str(bag), Path(run["tmp"]) / "analysis.json")
    if analysis is None:
        pytest.skip("planner.cli.bag (hybrid-planner bag analyze) is not available")
    assert analysis["path_points"] == run["path_len"]
    assert 4.0 < analysis["distance"] < 5.5
    assert analysis["time_to_goal"] is not None and 10.0 < analysis["time_to_goal"] < 60.0
    assert analysis["min_obstacle_distance"] > 0.1
    assert analysis["replans"] >= 0
    print(
        f"\nbag analyze: {analysis['path_points']} path points, distance "
        f"{analysis['distance']:.2f} m, time to goal {analysis['time_to_goal']:.2f} s, "
        f"min obstacle distance {analysis['min_obstacle_distance']:.3f} m, "
        f"replans {analysis['replans']}"
    )


def test_launch_stops_cleanly(run: dict[str, Any]) -> None:
    assert "killing on exit" in run["launch_log"] or "done" in run["launch_log"]
    assert run["launch_status"] in (0, None, -2, 130), run["launch_status"]


def test_bridge_sees_the_stack_and_the_master_state(run: dict[str, Any]) -> None:
    b = run["bridge"]
    assert b.get("connected"), b
    assert b["missing"] == [], b
    assert b["map_shape"] == [80, 120] and b["map_resolution"] == 0.05
    assert b["costmap_max"] == 100
    assert b["path_shape"][1] == 2 and b["path_shape"][0] > 10
    assert b["scan_beams"] == 360
    assert b["odom_frame"] == "odom"
    assert len(b["forces_total"]) == 2 and b["has_lookahead"]
    assert b["set_names"] == {
        "apf_local.movement_time_allowance": "/apf_local/movement_time_allowance"
    }
    assert b["set_value"] == 11.0
    assert b["bad_value_rejected"]
    assert b["stages"] == ["data", "disconnected", "reconnected"], b["stages"]

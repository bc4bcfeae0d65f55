"""The ROS adapters' pure parts, without ROS: parameter mapping and live updates, the costmap
translation table, geometry helpers, the launch files and the process cleanup."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from planner.config.params import NODES, Params, default_params, to_nested, to_yaml
from planner.navigation.observed import observed_grid
from planner.ros1.conversions import (
    COST_TRANSLATION,
    compose,
    costmap_to_occupancy,
    grid_from_msg,
    path_yaws,
    quaternion_to_yaw,
    yaw_to_quaternion,
)
from planner.ros1.launch import (
    LAUNCH_FILE,
    PACKAGE_DIR,
    RosLaunchError,
    _alive,
    master_alive,
    master_uri_port,
    parse_sets,
    process_tree,
    resolve_scenario,
    stop_process,
    write_params_file,
)
from planner.ros1.params import ParamWatcher, apply_overrides, overrides_from_namespaces
from planner.types import Pose2D
from planner.world.grid import OccupancyGrid


def test_costmap_translation_matches_costmap_2d() -> None:
    assert COST_TRANSLATION[0] == 0
    assert COST_TRANSLATION[1] == 1
    assert COST_TRANSLATION[252] == 98
    assert COST_TRANSLATION[253] == 99
    assert COST_TRANSLATION[254] == 100
    assert COST_TRANSLATION[255] == -1
    mid = COST_TRANSLATION[1:253].astype(int)
    assert np.all(np.diff(mid) >= 0) and mid.min() == 1 and mid.max() == 98
    cost = np.array([[0, 128, 253], [254, 255, 1]], dtype=np.uint8)
    out = costmap_to_occupancy(cost)
    assert out.dtype == np.int8
    assert out.tolist() == [[0, 1 + 97 * 127 // 251, 99], [100, -1, 1]]


def test_overrides_from_namespaces_maps_every_node_and_ignores_extras() -> None:
    ns = to_nested(default_params())  # the robot's nodes and the simulation block
    assert "simulation" in ns
    # the simulated robot's own private extras live under its launch name, not in the tree
    ns["sim_robot"] = {"scenario": "/x.yaml", "real_time_factor": 2.0}
    ns["apf_local"] = {**ns["apf_local"], "force_scale": 0.3}
    ov = overrides_from_namespaces(ns)
    assert ov["apf_local.att_gain"] == 1.5
    assert ov["inflation_layer.inflation_radius"] == 0.55
    assert ov["apf_local.controller_frequency"] == 20.0
    assert ov["simulation.seed"] == 0
    assert ov["apf_local.robot_radius"] == 0.105
    assert not any("scenario" in k or "force_scale" in k for k in ov)
    assert len(ov) == sum(len(b) for b in to_nested(default_params()).values())
    assert overrides_from_namespaces({"apf_local": "not a mapping"}) == {}


def test_apply_overrides_skips_rejected_values() -> None:
    p, rejected = apply_overrides(Params(), {"apf_local.att_gain": 2.0, "apf_local.max_speed": 5.0})
    assert p.local_planner.att_gain == 2.0
    assert p.local_planner.max_speed == Params().local_planner.max_speed
    assert len(rejected) == 1 and rejected[0].startswith("apf_local.max_speed = 5.0")
    # A cross-field rule: max_speed above the robot's max_vel_x.
    p, rejected = apply_overrides(Params(), {"apf_local.max_speed": 0.5})
    assert rejected and "max_vel_x" in rejected[0]


def test_param_watcher_applies_changes_once() -> None:
    w = ParamWatcher(Params())
    ns = to_nested(default_params())
    first = w.update(ns)
    assert first.changed == set() and not first.rejected
    ns["apf_local"] = {**ns["apf_local"], "max_speed": 0.1}
    upd = w.update(ns)
    assert upd.changed == {"local_planner"}
    assert upd.applied == {"apf_local.max_speed": 0.1}
    assert w.params.local_planner.max_speed == 0.1
    assert w.update(ns).changed == set()  # nothing new
    ns["apf_local"] = {**ns["apf_local"], "rho0": "wide"}
    bad = w.update(ns)
    assert bad.rejected and not bad.changed
    assert w.update(ns).rejected == []  # reported once
    ns["inflation_layer"] = {**ns["inflation_layer"], "inflation_radius": 0.8}
    assert w.update(ns).changed == {"costmap"}


def test_geometry_helpers() -> None:
    for yaw in (0.0, 0.5, -2.0, math.pi - 1e-9):
        assert quaternion_to_yaw(*yaw_to_quaternion(yaw)) == pytest.approx(yaw)
    a = Pose2D(1.0, 2.0, math.pi / 2)
    b = compose(a, Pose2D(1.0, 0.0, 0.0))
    assert (b.x, b.y, b.theta) == pytest.approx((1.0, 3.0, math.pi / 2))
    yaws = path_yaws(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]), final_yaw=0.3)
    assert yaws.tolist() == pytest.approx([0.0, math.pi / 2, 0.3])
    assert path_yaws(np.array([[0.0, 0.0], [0.0, 1.0]])).tolist() == pytest.approx(
        [math.pi / 2, math.pi / 2]
    )


def test_observed_grid_keeps_the_robot_cell() -> None:
    grid = OccupancyGrid(np.zeros((10, 10), np.int8), resolution=0.1)
    pts = np.array([[0.55, 0.55], [0.15, 0.25], [5.0, 5.0]])
    out = observed_grid(grid, pts, keep_xy=(0.15, 0.25))
    assert out.data[5, 5] == 100
    assert out.data[2, 1] == 0  # the robot's cell
    assert int((out.data == 100).sum()) == 1
    assert observed_grid(grid, np.zeros((0, 2))) is grid


def test_grid_from_msg_round_trip() -> None:
    data = np.zeros((3, 4), np.int8)
    data[1, 2] = 100
    data[0, 0] = -1
    q = yaw_to_quaternion(0.0)
    msg = SimpleNamespace(
        info=SimpleNamespace(
            width=4,
            height=3,
            resolution=np.float32(0.05).item(),
            origin=SimpleNamespace(
                position=SimpleNamespace(x=-1.0, y=2.0, z=0.0),
                orientation=SimpleNamespace(x=q[0], y=q[1], z=q[2], w=q[3]),
            ),
        ),
        data=tuple(int(v) for v in data.ravel()),
    )
    g = grid_from_msg(msg)
    assert g.resolution == 0.05
    assert g.origin == (-1.0, 2.0, 0.0)
    assert np.array_equal(g.data, data)


def test_the_footprint_message_is_the_padded_polygon_at_the_pose() -> None:
    import math

    from planner.config.params import with_values
    from planner.navigation.setup import robot_footprint
    from planner.ros1.conversions import fill_polygon_stamped
    from planner.types import Pose2D

    p = with_values(
        default_params(),
        {
            "footprint": [[0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1], [0.2, -0.1]],
            "footprint_padding": 0.05,
        },
    )
    fp = robot_footprint(p)
    msg = SimpleNamespace(
        header=SimpleNamespace(stamp=None, frame_id=""), polygon=SimpleNamespace()
    )
    point = lambda x, y, z: SimpleNamespace(x=x, y=y, z=z)  # noqa: E731 - Point32's signature
    fill_polygon_stamped(msg, fp.at(Pose2D(1.0, 2.0, math.pi / 2), padded=True), 7, "map", point)
    assert msg.header.frame_id == "map" and msg.header.stamp == 7
    got = [(round(q.x, 9), round(q.y, 9)) for q in msg.polygon.points]
    # (0.25, 0.15) padded, turned 90 degrees about (1, 2)
    assert got[0] == (round(1.0 - 0.15, 9), round(2.0 + 0.25, 9))
    assert len(got) == 4
    disc = robot_footprint(default_params())
    assert len(disc.at(Pose2D(0.0, 0.0, 0.0), padded=True)) == 32


def _marker_msg() -> SimpleNamespace:
    """A stand-in for visualization_msgs/Marker (the fields fill_marker sets)."""
    xyz = lambda: SimpleNamespace(x=0.0, y=0.0, z=0.0)  # noqa: E731
    return SimpleNamespace(
        header=SimpleNamespace(stamp=None, frame_id=""),
        ns="",
        id=-1,
        type=-1,
        action=-1,
        pose=SimpleNamespace(position=xyz(), orientation=SimpleNamespace(x=0, y=0, z=0, w=0)),
        scale=xyz(),
        color=SimpleNamespace(r=0.0, g=0.0, b=0.0, a=0.0),
        points=[],
    )


def test_fill_marker_sets_every_field_and_the_bridge_reads_the_forces_back() -> None:
    from planner.ros1.bridge import _forces_from_msg
    from planner.ros1.conversions import fill_marker

    stamp = SimpleNamespace(to_sec=lambda: 12.5)
    m = fill_marker(
        _marker_msg(),
        stamp=stamp,
        frame="map",
        ns="apf/rho0",
        marker_id=4,
        marker_type=3,
        scale=(0.9, 0.9, 0.01),
        rgba=(0.9, 0.15, 0.1, 0.15),
        xy=(1.5, -2.0),
    )
    assert (m.header.frame_id, m.ns, m.id, m.type, m.action) == ("map", "apf/rho0", 4, 3, 0)
    assert (m.pose.position.x, m.pose.position.y, m.pose.orientation.w) == (1.5, -2.0, 1.0)
    assert (m.scale.x, m.scale.y, m.scale.z) == (0.9, 0.9, 0.01)
    assert (m.color.r, m.color.a) == (0.9, 0.15)
    # the local planner's arrows and lookahead, as the studio's bridge parses them
    pt = lambda x, y: SimpleNamespace(x=x, y=y, z=0.05)  # noqa: E731
    arrows = []
    for k, (name, end) in enumerate((("attractive", (1.0, 0.0)), ("total", (0.0, 2.0)))):
        a = fill_marker(
            _marker_msg(),
            stamp=stamp,
            frame="map",
            ns=f"apf/{name}",
            marker_id=k,
            marker_type=0,
            scale=(0.03, 0.07, 0.08),
            rgba=(0.1, 0.8, 0.2, 1.0),
        )
        a.points = [pt(0.5, 0.5), pt(0.5 + end[0], 0.5 + end[1])]
        arrows.append(a)
    look = fill_marker(
        _marker_msg(),
        stamp=stamp,
        frame="map",
        ns="apf/lookahead",
        marker_id=3,
        marker_type=2,
        scale=(0.08, 0.08, 0.08),
        rgba=(1.0, 0.85, 0.1, 1.0),
        xy=(2.0, 3.0),
    )
    view = _forces_from_msg(SimpleNamespace(markers=[*arrows, look, m]))
    assert view is not None
    assert view.origin.tolist() == [0.5, 0.5]
    assert view.attractive.tolist() == [1.0, 0.0] and view.total.tolist() == [0.0, 2.0]
    assert view.repulsive.tolist() == [0.0, 0.0]
    assert view.lookahead is not None and view.lookahead.tolist() == [2.0, 3.0]


def test_launch_file_names_match_the_exported_yaml() -> None:
    root = ET.parse(LAUNCH_FILE).getroot()
    # the package's nodes (the optional rviz node: tests/ros/test_rviz_config.py)
    nodes = {n.get("name"): n for n in root.iter("node") if n.get("pkg") != "rviz"}
    assert set(nodes) == {"astar_global", "apf_local", "sim_robot"}
    # the planners read their launch name's block; the simulated robot the simulation block
    assert {"astar_global", "apf_local", "simulation"} <= set(NODES)
    for n in nodes.values():
        assert n.get("pkg") == "hybrid_planner_ros"
        script = PACKAGE_DIR / "nodes" / str(n.get("type"))
        assert script.exists() and os.access(script, os.X_OK), script
        assert n.get("launch-prefix") == "$(arg python)"
    loads = [r for r in root.iter("rosparam") if r.get("command") == "load"]
    assert len(loads) == 1 and loads[0].get("file") == "$(arg params)"
    pkg = ET.parse(PACKAGE_DIR / "package.xml").getroot()
    assert pkg.findtext("name") == "hybrid_planner_ros"


def test_bundled_params_yaml_is_the_default_export() -> None:
    path = PACKAGE_DIR / "config" / "params.yaml"
    expected = yaml.safe_load(to_yaml(default_params(), layout="ros1"))
    assert yaml.safe_load(path.read_text()) == expected, (
        "regenerate with: hybrid-planner params --out ros/hybrid_planner_ros/config/params.yaml"
    )


def test_write_params_file_applies_the_scenario_file_and_sets(tmp_path: Path) -> None:
    sc = resolve_scenario("wall_goal")
    assert sc.name == "wall_goal.yaml"
    out = write_params_file(sc, None, {"apf_local.max_speed": "0.2"}, tmp_path)
    data = yaml.safe_load(out.read_text())
    assert set(data) == set(NODES)
    assert data["apf_local"]["max_speed"] == 0.2
    assert data["simulation"]["time_limit"] == 60.0  # from the scenario
    studio = tmp_path / "studio.yaml"
    studio.write_text(to_yaml(default_params(), layout="ros2"))
    data = yaml.safe_load(write_params_file(sc, str(studio), {}, tmp_path).read_text())
    assert data["astar_global"]["weight"] == 1.1  # ROS 2 input, ROS 1 output
    # a device or an oversized file is refused by reading with a limit (never read to the end)
    with pytest.raises(RosLaunchError, match="not a regular file"):
        write_params_file(sc, "/dev/zero", {}, tmp_path)
    big = tmp_path / "big.yaml"
    big.write_bytes(b"#" * (2 << 20))
    with pytest.raises(RosLaunchError, match="big.yaml"):
        write_params_file(sc, str(big), {}, tmp_path)
    with pytest.raises(RosLaunchError):
        resolve_scenario("no_such_scenario")
    with pytest.raises(RosLaunchError):
        parse_sets(["novalue"])


def test_master_helpers() -> None:
    assert master_uri_port("http://localhost:11311") == ("localhost", 11311)
    assert master_uri_port("http://10.0.0.2") == ("10.0.0.2", 11311)
    with pytest.raises(RosLaunchError):
        master_uri_port("localhost:11311")
    assert not master_alive("http://127.0.0.1:9", timeout=0.2)


def test_stop_process_reaches_children_in_other_sessions() -> None:
    code = (
        "import subprocess, sys, time\n"
        "subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'],"
        " start_new_session=True)\n"
        "signal_ignored = __import__('signal').signal(2, __import__('signal').SIG_IGN)\n"
        "time.sleep(60)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True)
    try:
        deadline = time.monotonic() + 10
        while len(process_tree(proc.pid)) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        tree = process_tree(proc.pid)
        assert len(tree) == 2
        t0 = time.monotonic()
        stop_process(proc, grace=0.5)  # SIGINT is ignored: SIGTERM to the tree follows
        assert time.monotonic() - t0 < 5
        time.sleep(0.2)
        assert not any(_alive(p) for p in tree)
    finally:
        for p in process_tree(proc.pid):
            if _alive(p):
                os.kill(p, signal.SIGKILL)
        proc.wait(timeout=5)

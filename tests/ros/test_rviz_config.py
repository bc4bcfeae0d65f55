"""The RViz pieces that need no display: nav.rviz's content, the launch file's ``rviz``
argument, ``hybrid-planner ros launch --rviz`` and its error without rviz."""

from __future__ import annotations

import argparse
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

from planner.cli import ros as cli_ros
from planner.ros1 import launch as ros_launch
from planner.ros1.launch import LAUNCH_FILE, RVIZ_CONFIG, RosLaunchError


def _config() -> dict:
    cfg: dict = yaml.safe_load(RVIZ_CONFIG.read_text(encoding="utf-8"))
    return cfg


def test_nav_rviz_shows_the_stack_in_the_map_frame() -> None:
    vm = _config()["Visualization Manager"]
    assert vm["Global Options"]["Fixed Frame"] == "map"
    by_class: dict[str, list[dict]] = {}
    for d in vm["Displays"]:
        by_class.setdefault(d["Class"], []).append(d)
    maps = {d["Topic"]: d["Color Scheme"] for d in by_class["rviz/Map"]}
    assert maps == {"/map": "map", "/global_costmap": "costmap"}
    assert [d["Topic"] for d in by_class["rviz/Path"]] == ["/global_path"]
    assert [d["Topic"] for d in by_class["rviz/LaserScan"]] == ["/scan"]
    assert [d["Topic"] for d in by_class["rviz/Polygon"]] == ["/footprint"]
    assert "/apf/forces" in [d["Marker Topic"] for d in by_class["rviz/MarkerArray"]]
    assert [d["Topic"] for d in by_class["rviz/Odometry"]] == ["/odom"]
    assert [d["Topic"] for d in by_class["rviz/Pose"]] == ["/move_base_simple/goal"]
    tf = by_class["rviz/TF"][0]
    assert tf["Enabled"] and tf["Frames"]["base_link"]["Value"]
    assert all(d["Enabled"] for c in by_class for d in by_class[c] if c != "rviz/Grid")
    view = vm["Views"]["Current"]
    assert view["Class"] == "rviz/TopDownOrtho" and view["Target Frame"] == "<Fixed Frame>"
    # The house map (10 x 8 m around the origin) fits the render panel of a 1280 x 800 window.
    assert (view["X"], view["Y"], view["Angle"]) == (0, 0, 0)
    assert 10 * view["Scale"] <= 900 and 8 * view["Scale"] <= 640
    goal_tools = [t for t in vm["Tools"] if t["Class"] == "rviz/SetGoal"]
    assert goal_tools == [{"Class": "rviz/SetGoal", "Topic": "/move_base_simple/goal"}]


def test_nav_rviz_window_state_is_in_rviz_hex_form() -> None:
    geom = _config()["Window Geometry"]
    assert (geom["Width"], geom["Height"]) == (1280, 800)
    state = str(geom["QMainWindow State"])
    # RViz 1.14 writes (and reads) lower-case hex without 0x; a 0x prefix shifts every byte.
    assert re.fullmatch(r"000000ff[0-9a-f]+", state), state[:40]
    raw = bytes.fromhex(state)
    for name in ("Displays", "Tool Properties", "Views", "Time", "Tools"):
        assert name.encode("utf-16-be") in raw, name


def test_launch_file_rviz_argument() -> None:
    root = ET.parse(LAUNCH_FILE).getroot()
    args = {a.get("name"): a.get("default") for a in root.findall("arg")}
    assert args["rviz"] == "false"
    (node,) = [n for n in root.findall("node") if n.get("pkg") == "rviz"]
    assert node.get("type") == "rviz" and node.get("if") == "$(arg rviz)"
    assert node.get("args") == "-d $(dirname)/../rviz/nav.rviz"
    assert (LAUNCH_FILE.parent / "../rviz/nav.rviz").resolve() == RVIZ_CONFIG.resolve()
    env = {e.get("name"): e.get("value") for e in node.findall("env")}
    assert env == {"DISPLAY": "$(arg rviz_display)"}


def test_cli_rviz_option_reaches_roslaunch(monkeypatch: pytest.MonkeyPatch) -> None:
    ap = argparse.ArgumentParser()
    cli_ros.add_cli(ap.add_subparsers(dest="command"))
    args = ap.parse_args(["ros", "launch", "house", "--rviz"])
    seen: dict = {}
    monkeypatch.setattr(ros_launch, "run_launch", lambda *a, **kw: seen.update(kw) or 0)
    assert cli_ros.cmd_ros_launch(args) == 0
    assert seen["rviz"] is True
    assert ap.parse_args(["ros", "launch"]).rviz is False
    monkeypatch.setattr(ros_launch, "ros_tool", lambda name: f"/usr/bin/{name}")
    cmd = ros_launch.launch_command(Path("p.yaml"), Path("s.yaml"), python=None, rviz=True)
    assert "rviz:=true" in cmd
    cmd = ros_launch.launch_command(Path("p.yaml"), Path("s.yaml"), python=None)
    assert not any(a.startswith("rviz:=") for a in cmd)


def test_rviz_missing_is_a_one_line_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(ros_launch, "ros_tool", lambda name: None)
    monkeypatch.setattr(ros_launch, "ros_python", lambda: Path(sys.executable))
    with pytest.raises(RosLaunchError) as exc:
        ros_launch.run_launch("house", rviz=True)
    msg = str(exc.value)
    assert "\n" not in msg and "rviz is not installed" in msg and "--rviz" in msg
    monkeypatch.setattr(ros_launch, "ros_tool", lambda name: f"/usr/bin/{name}")
    assert "DISPLAY" in (ros_launch.rviz_problem({}) or "")
    assert ros_launch.rviz_problem({"DISPLAY": ":0"}) is None

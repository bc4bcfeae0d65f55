"""Bags as `rosbag record` writes them: Debian's `rosbag check` finds nothing to migrate in a
bag the project writes (the genmsg full definition text of every connection), and `rosbag
info` / the bag's connection headers show `/map` latched."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from planner.bag.msgdefs import ros1_definition
from planner.bag.record import BagRecorder
from planner.bag.writer import TOPICS
from planner.ros1.launch import ros_tool
from planner.sim.scenario import load_scenario

pytestmark = [pytest.mark.ros]

ROOT = Path(__file__).resolve().parents[2]
SYSTEM_PYTHON = "/usr/bin/python3"


def _bag(tmp_path: Path) -> Path:
    sim = load_scenario(ROOT / "maps" / "scenarios" / "wall_goal.yaml").make_simulator()
    path = tmp_path / "run.bag"
    with BagRecorder(path) as rec:
        rec.record(sim.snapshot, sim.grid)
        for _ in range(40):
            sim.step()
            rec.record(sim.snapshot, sim.grid)
    return path


def test_rosbag_check_reports_nothing_to_migrate(tmp_path: Path) -> None:
    rosbag = ros_tool("rosbag")
    if rosbag is None:
        pytest.skip("Debian's rosbag is not installed (scripts/setup_ros.sh)")
    for msgtype in TOPICS.values():
        assert ros1_definition(msgtype) is not None, msgtype
    bag = _bag(tmp_path)
    r = subprocess.run([rosbag, "check", str(bag)], capture_output=True, text=True, timeout=120)
    text = r.stdout + r.stderr
    assert r.returncode == 0, text
    assert "does not need any migrations" in text, text
    assert "rule" not in text.lower(), text


def test_bag_definitions_and_latched_map(tmp_path: Path) -> None:
    """The stored definitions are the installed messages' full text, and /map (and
    /tf_static) carry latching=1, read back with Debian's rosbag API."""
    bag = _bag(tmp_path)
    code = (
        "import sys, rosbag\n"
        "b = rosbag.Bag(sys.argv[1])\n"
        "for c in b._get_connections():\n"
        "    print(c.topic, c.header.get('latching', b'0').decode(), c.md5sum)\n"
        "import nav_msgs.msg\n"
        "c = [c for c in b._get_connections() if c.topic == '/odom'][0]\n"
        "print('same_text', c.msg_def == nav_msgs.msg.Odometry._full_text)\n"
    )
    r = subprocess.run(
        [SYSTEM_PYTHON, "-c", code, str(bag)], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0, r.stderr[-2000:]
    rows = {line.split()[0]: line.split()[1:] for line in r.stdout.splitlines()}
    assert rows["/map"][0] == "1" and rows["/tf_static"][0] == "1", rows
    assert rows["/odom"][0] == "0", rows
    assert rows["same_text"] == ["True"], r.stdout

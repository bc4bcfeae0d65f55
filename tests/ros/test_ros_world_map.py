"""World != map on the ROS graph: ``sim_robot`` simulates the world (an unmapped box) and
publishes the map the robot knows; ``astar_global`` keeps its obstacle layer from ``/scan``,
so the box appears in ``/global_costmap`` and the robot reaches the goal round it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from planner.ros1.launch import REPO_ROOT, stop_process

pytestmark = pytest.mark.ros

SCENARIO = REPO_ROOT / "maps" / "scenarios" / "unmapped_box.yaml"
#: a point on the face of the box the robot sees first (the box spans x 9.7..10.3)
BOX = (9.72, 0.8)
WALL_TIMEOUT = 150.0


def test_sim_robot_simulates_the_world_and_astar_global_sees_the_box(ros_graph: Any) -> None:
    g = ros_graph
    procs = g.procs
    out = g.tmp / "world.json"
    launch = procs.start(
        "launch",
        [
            sys.executable,
            "-m",
            "planner.cli.ros",
            "launch",
            str(SCENARIO),
            "--real-time-factor",
            "3.0",
        ],
    )
    probe = procs.start(
        "probe",
        [
            str(g.python),
            str(Path(__file__).with_name("world_probe.py")),
            "--at",
            f"{BOX[0]},{BOX[1]}",
            "--timeout",
            str(WALL_TIMEOUT - 10),
            "--out",
            str(out),
        ],
    )
    try:
        probe.wait(timeout=WALL_TIMEOUT)
    except subprocess.TimeoutExpired:
        pass
    stop_process(probe, grace=2.0)
    stop_process(launch, grace=15.0)
    log = procs.log("launch")
    assert out.exists(), f"probe wrote nothing\n{procs.log('probe')[-3000:]}\n{log[-3000:]}"
    data = json.loads(out.read_text())
    # the map the robot knows has no box; the planner's costmap gets it from the laser
    assert data["map_value"] == 0, data
    values = [v for v in data["costmap_values"] if v is not None]
    assert values and values[0] < 99 and max(values) >= 99, (
        values,
        data["sim_status"][-3:],
        log[-3000:],
    )
    # the studio's overlays: the world has the box (sim_robot's /sim/world), and the layer
    # alone marks it once the laser has seen it (astar_global's /global_costmap/obstacle_layer)
    assert data["world_value"] == 100, data
    marks = [v for v in data["layer_values"] if v is not None]
    assert marks and max(marks) == 100, marks
    status = data["sim_status"]
    assert status and status[-1].startswith("reached"), (status, log[-3000:])
    assert not any(s.startswith("collision") for s in status)

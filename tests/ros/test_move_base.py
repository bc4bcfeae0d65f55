"""move_base's ROS API, driven as a ROS user does: actionlib.SimpleActionClient from the
system python (Debian's actionlib and move_base_msgs, no import of this project) against
`hybrid-planner ros launch` on a bundled scenario.

One launch and one client run serve the module; the tests assert on what the client saw.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from planner.ros1.launch import REPO_ROOT, stop_process

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SCENARIO = REPO_ROOT / "maps" / "scenarios" / "wall_goal.yaml"
GOAL = (5.3, 2.0, 0.0)
FAR = (2.5, 3.5)
IN_THE_WALL = (5.7, 2.0)
SYSTEM_PYTHON = "/usr/bin/python3"

# actionlib_msgs/GoalStatus
PREEMPTED, SUCCEEDED, ABORTED = 2, 3, 4


@pytest.fixture(scope="module")
def client_run(ros_graph: Any) -> dict[str, Any]:
    g = ros_graph
    launch = g.procs.start(
        "launch",
        [sys.executable, "-m", "planner.cli.ros", "launch", str(SCENARIO), "--no-goal"],
    )
    out = g.tmp / "move_base.json"
    client = g.procs.start(
        "client",
        [
            SYSTEM_PYTHON,
            str(Path(__file__).with_name("move_base_client.py")),
            "--goal",
            ",".join(map(str, GOAL)),
            "--far",
            ",".join(map(str, FAR)),
            "--unreachable",
            ",".join(map(str, IN_THE_WALL)),
            "--timeout",
            "80",
            "--out",
            str(out),
        ],
    )
    try:
        client.wait(timeout=200.0)
    except subprocess.TimeoutExpired:
        pass
    stop_process(client, grace=2.0)
    stop_process(launch, grace=15.0)
    log = g.procs.log("launch")
    assert out.exists(), f"{g.procs.log('client')[-3000:]}\n{log[-3000:]}"
    data: dict[str, Any] = json.loads(out.read_text())
    data["log"] = log
    data["client_log"] = g.procs.log("client")
    assert "error" not in data, f"{data['error']}\n{log[-3000:]}"
    assert data["stages"][-1] == "done", f"{data['stages']}\n{data['client_log'][-3000:]}"
    return data


def test_make_plan_plans_from_the_robot_without_moving_it(client_run: dict[str, Any]) -> None:
    mp = client_run["make_plan"]
    assert mp["frame"] == "map" and mp["n"] > 10, mp
    assert math.hypot(mp["last"][0] - GOAL[0], mp["last"][1] - GOAL[1]) < 0.06
    assert client_run["make_plan_unreachable"] == 0


def test_unreachable_goal_is_aborted_with_the_reason(client_run: dict[str, Any]) -> None:
    u = client_run["unreachable"]
    assert u["state"] == ABORTED, u
    assert "Failed to find a valid plan" in u["text"] and "GoalOccupied" in u["text"], u


def test_cancel_preempts_and_stops_the_robot(client_run: dict[str, Any]) -> None:
    c = client_run["cancel"]
    assert c["state"] == PREEMPTED and c["text"] == "canceled", c
    assert c["frame"] == "map" and c["feedback"] >= 15, c
    # the feedback followed the robot on its way
    assert math.dist(c["moved_from"], c["at_cancel"]) > 0.1, c
    assert c["feedback_after_cancel"] == 0, c
    # the robot stands still after the cancel (make_plan starts at the robot)
    a, b = c["still"]
    assert math.dist(a, b) < 0.02, c


def test_new_goal_preempts_the_active_one_and_succeeds(client_run: dict[str, Any]) -> None:
    p = client_run["preempt"]
    assert p["first_id"] and p["first"], p
    assert p["first"][0][1] == PREEMPTED, p
    s = client_run["success"]
    assert s["state"] == SUCCEEDED, (s, client_run["log"][-3000:])
    assert "goal reached" in s["text"]
    assert s["feedback"] >= 20, s  # about 10 Hz while the goal is active
    x, y = s["last_feedback"]
    assert math.hypot(x - GOAL[0], y - GOAL[1]) < 0.35, s


def test_simple_goal_topic_and_cancel_all(client_run: dict[str, Any]) -> None:
    assert client_run["simple_goal_active"]
    assert [r[1] for r in client_run["cancel_all"]] == [PREEMPTED], client_run["cancel_all"]
    assert "costmaps cleared" in client_run["log"]

"""move_base's ROS API and dynamic_reconfigure, driven as a ROS user does: an
actionlib.SimpleActionClient from the system python (Debian's actionlib and move_base_msgs,
no import of this project) and Debian's ``dynparam`` against `hybrid-planner ros launch` on a
bundled scenario.

One launch serves the module; the tests assert on what the client and dynparam saw.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from planner.ros1.launch import REPO_ROOT, stop_process
from planner.sim.scenario import load_scenario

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
    dyn = _dynparam_session(g) if launch.poll() is None else {}
    stop_process(launch, grace=15.0)
    log = g.procs.log("launch")
    assert out.exists(), f"{g.procs.log('client')[-3000:]}\n{log[-3000:]}"
    data: dict[str, Any] = json.loads(out.read_text())
    data["log"] = log
    data["client_log"] = g.procs.log("client")
    data["dynparam"] = dyn
    assert "error" not in data, f"{data['error']}\n{log[-3000:]}"
    assert data["stages"][-1] == "done", f"{data['stages']}\n{data['client_log'][-3000:]}"
    return data


DYNPARAM = "/usr/lib/dynamic_reconfigure/dynparam"  # Debian's `rosrun dynamic_reconfigure dynparam`


def _dynparam(g: Any, *args: str) -> str:
    r = subprocess.run(
        [SYSTEM_PYTHON, DYNPARAM, *args],
        env=g.env,
        capture_output=True,
        text=True,
        timeout=60,
        stdin=subprocess.DEVNULL,
    )
    return r.stdout + r.stderr


def _get(g: Any, server: str) -> dict[str, Any]:
    import yaml

    text = _dynparam(g, "get", server)
    try:
        out = yaml.safe_load(text)
    except yaml.YAMLError:
        return {"unparsed": text}
    return out if isinstance(out, dict) else {"unparsed": text}


def _dynparam_session(g: Any) -> dict[str, Any]:
    """What a user does with dynparam: list, get, set a value, set an invalid one, set a
    value another node follows."""
    out: dict[str, Any] = {"list": _dynparam(g, "list")}
    out["before"] = _get(g, "/apf_local")
    out["set"] = _dynparam(g, "set", "/apf_local", "max_speed", "0.15")
    out["after"] = _get(g, "/apf_local")
    out["set_bad"] = _dynparam(g, "set", "/apf_local", "max_speed", "99.0")
    out["after_bad"] = _get(g, "/apf_local")
    out["set_inflation"] = _dynparam(g, "set", "/inflation_layer", "inflation_radius", "0.4")
    out["inflation"] = _get(g, "/inflation_layer")
    out["simulation"] = _get(g, "/simulation")
    return out


def test_dynparam_lists_gets_and_sets(client_run: dict[str, Any]) -> None:
    d = client_run["dynparam"]
    for server in (
        "/astar_global",
        "/apf_local",
        "/inflation_layer",
        "/obstacle_layer",
        "/simulation",
    ):
        assert server in d["list"], d["list"]
    before, after = d["before"], d["after"]
    scenario_speed = load_scenario(SCENARIO).params.local_planner.max_speed
    assert before["max_speed"] == pytest.approx(scenario_speed), before
    assert after["max_speed"] == pytest.approx(0.15), (d["set"], after)
    assert "parameters changed: max_speed=0.15" in client_run["log"]
    # the tree's bounds refuse 99 with its message; the value stays
    assert d["after_bad"]["max_speed"] == pytest.approx(0.15), d["after_bad"]
    assert "max_speed = 99.0 rejected" in client_run["log"], client_run["log"][-3000:]
    # inflation_layer is served by astar_global and followed by apf_local
    assert d["inflation"]["inflation_radius"] == pytest.approx(0.4)
    assert client_run["log"].count("inflation_radius=0.4") >= 2, client_run["log"][-3000:]
    assert "time_limit" in d["simulation"], d["simulation"]


def test_dynparam_description_comes_from_the_tree(ros_python_exe: Any) -> None:
    """The generated description: types, bounds, defaults, groups, the enum of a choice."""
    from planner.config.params import param_info
    from planner.ros1.reconfigure import config_type

    t = config_type("apf_local")
    info = param_info("apf_local.max_speed")
    assert t.type["max_speed"] == "double"
    assert (t.min["max_speed"], t.max["max_speed"]) == (info.spec.min, info.spec.max)
    assert t.defaults["max_speed"] == info.spec.default
    groups = {g["name"]: g for g in t.config_description["groups"]}
    assert "max_speed" in [p["name"] for p in groups[info.section]["parameters"]]
    (desc,) = [p for p in groups[info.section]["parameters"] if p["name"] == "max_speed"]
    assert desc["description"].startswith(info.spec.doc)
    g = config_type("astar_global")
    (heur,) = [
        p
        for grp in g.config_description["groups"]
        for p in grp["parameters"]
        if p["name"] == "heuristic"
    ]
    assert heur["type"] == "str" and "octile" in heur["edit_method"]


def test_map_is_served_as_map_server_does(client_run: dict[str, Any]) -> None:
    """/map stamped with a valid sim time, /map_metadata latched, the static_map service."""
    m = client_run["map"]
    assert m["stamp"] > 0.0, m
    assert m["size"] == m["meta_size"] == m["served_size"] == [120, 80], m
    assert m["meta_resolution"] == pytest.approx(0.05)
    assert m["served_same"]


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


def test_sim_robot_goal_frames_and_time_limit_per_goal(client_run: dict[str, Any]) -> None:
    """A goal 0.5 m behind the robot in base_link is reached where map says it is; with
    time_limit 3 s and time_limit_factor 0.5, the next goal times out after the simulator's
    per-goal, plan-scaled limit max(3 s, 0.5 x its first plan's length / v_max), counted from
    when it was given (issue 13: 1)."""
    fg = client_run["frame_goal"]
    reached = [s for s in fg["status"] if s.startswith("reached")]
    assert reached, fg
    x, y = (float(v) for v in reached[-1].split("(")[1].split(")")[0].split(","))
    timeout = [s for s in client_run["goal_timeout"] if s.startswith("timeout")]
    assert timeout and "since the goal" in timeout[-1], client_run["goal_timeout"]
    m = re.search(
        r"time limit ([\d.]+) s since the goal at t=([\d.]+) s \(max\(time_limit 3 s, "
        r"time_limit_factor 0.5 x plan ([\d.]+) m / v_max ([\d.]+) m/s\); t=([\d.]+) s\)",
        timeout[-1],
    )
    assert m, timeout[-1]
    limit, goal_t, length, v_max, t_out = (float(v) for v in m.groups())
    assert length > 1.0  # the robot is ~1.5 m from (2.3, 2.0)
    assert limit == pytest.approx(max(3.0, 0.5 * length / v_max), abs=2e-3) and limit > 3.0
    # the goal's clock started after the client published it (sim time, so load cannot
    # stretch it), and the timeout came the limit after that, within one 20 Hz step
    assert goal_t >= client_run["goal_timeout_t0"] - 1e-6
    assert limit - 1e-3 <= t_out - goal_t <= limit + 0.06, (t_out, goal_t, limit)
    # "reached" means within xy_goal_tolerance of the goal; the robot may still have been
    # rolling (a few cm) between the /odom sample and the goal's arrival
    tol = load_scenario(SCENARIO).params.local_planner.xy_goal_tolerance
    assert math.dist((x, y), fg["expect"]) <= tol + 0.08, fg

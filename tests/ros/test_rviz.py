"""RViz for real: ``hybrid-planner ros launch house --rviz`` on a private Xvfb display with
the package's rviz/nav.rviz; a screenshot shows the map, the path and the robot where the
view's framing puts them, and RViz's "2D Nav Goal" tool, driven with xdotool, sends the robot
to the clicked point.

One launch serves the module (the ``rviz_run`` fixture): the first test takes the screenshot
while the robot drives the scenario's way, the second clicks a new goal. Set
``RVIZ_SCREENSHOT=static/rviz.png`` to keep the first screenshot (the README's picture).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planner.ros1.launch import REPO_ROOT
from planner.sim.scenario import load_scenario
from tests.ros.rviz_helpers import (
    BACKGROUND,
    bbox,
    colour_mask,
    drag,
    find_view,
    free_display,
    park_pointer,
    read_xwd,
    rviz_test_problem,
    rviz_window,
    save_png,
    wait_for_xvfb,
    xdotool,
    xvfb_args,
)

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SCENARIO = REPO_ROOT / "maps" / "scenarios" / "house.yaml"
MAP_SIZE = (10.0, 8.0)  # metres, centred on the origin (maps/house.yaml)
REAL_TIME_FACTOR = 1.5
CLICK_GOAL = (0.3, 0.3)  # the middle room, off the scenario's way (y about -0.4)
FREE = (192, 192, 192)  # free cells: white at alpha 0.7 over the background
WALL = (98, 9, 98)  # occupied cells (black, alpha 0.7) under the costmap's lethal magenta
PATH = (25, 255, 0)  # the Path display's colour (unlit)


def _probe(path: Path) -> dict[str, Any]:
    try:
        data: dict[str, Any] = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return data


def _wait(pred: Any, timeout: float, step: float = 0.1) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(step)
    return False


@pytest.fixture(scope="module")
def rviz_run(ros_graph: Any) -> Any:
    problem = rviz_test_problem()
    if problem:
        pytest.skip(problem)
    g = ros_graph
    procs = g.procs
    display = free_display()
    fbdir = g.tmp / "fb"
    fbdir.mkdir()
    xvfb = procs.start("xvfb", xvfb_args(display, fbdir))
    wait_for_xvfb(display, xvfb)
    probe_out = g.tmp / "rviz_probe.json"
    procs.start(
        "rviz_probe",
        [
            str(g.python),
            str(Path(__file__).with_name("rviz_probe.py")),
            "--out",
            str(probe_out),
            "--timeout",
            "240",
        ],
    )
    env = dict(g.env, DISPLAY=f":{display}", LIBGL_ALWAYS_SOFTWARE="1")
    t0 = time.monotonic()
    launch = procs.start(
        "launch_rviz",
        [
            sys.executable,
            "-m",
            "planner.cli.ros",
            "launch",
            str(SCENARIO),
            "--rviz",
            "--real-time-factor",
            str(REAL_TIME_FACTOR),
        ],
        env=env,
    )

    class Run:
        pass

    r = Run()
    r.display, r.fb, r.probe_out, r.tmp, r.launch, r.t0 = (  # type: ignore[attr-defined]
        display,
        fbdir / "Xvfb_screen0",
        probe_out,
        g.tmp,
        launch,
        t0,
    )
    r.log = lambda: procs.log("launch_rviz")  # type: ignore[attr-defined]
    r.probe = lambda: _probe(probe_out)  # type: ignore[attr-defined]
    r.window = rviz_window(display, 60.0, launch)  # type: ignore[attr-defined]
    assert r.window, f"no RViz window on :{display}\n{r.log()[-3000:]}"  # type: ignore[attr-defined]
    park_pointer(display)  # Xvfb draws the pointer into the screen
    return r


def _painted(r: Any, timeout: float = 90.0) -> None:
    """Wait until RViz has painted its render panel: a mapped window not yet drawn reads
    black (a whole screen of it, once in CI under load, while the robot already moved)."""

    def panel() -> bool:
        try:
            find_view(read_xwd(r.fb))
        except AssertionError:
            return False
        return True

    assert _wait(panel, timeout, 0.5), f"RViz painted no render panel\n{r.log()[-3000:]}"


def _robot_moving(r: Any) -> bool:
    odom = r.probe().get("odom")
    return bool(odom) and abs(odom[4]) > 0.1


def test_screenshot_shows_map_path_and_robot(rviz_run: Any) -> None:
    r = rviz_run
    assert _wait(lambda: _robot_moving(r), 60.0), f"robot not moving\n{r.log()[-3000:]}"
    _painted(r)
    time.sleep(2.0)  # a few frames with the path, the laser and the forces
    before = r.probe()["odom"]
    img = read_xwd(r.fb)
    after = r.probe()["odom"]
    t_shot = time.monotonic() - r.t0
    shot = r.tmp / "rviz.png"
    save_png(img, shot)
    keep = os.environ.get("RVIZ_SCREENSHOT")
    if keep:
        dest = Path(keep) if Path(keep).is_absolute() else REPO_ROOT / keep
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(shot, dest)
    view = find_view(img)
    panel = view.panel
    # The render panel holds most of the window (the config's docks layout applied).
    assert panel.width > 800 and panel.height > 560, (panel, shot)
    sub = img[panel.top : panel.bottom, panel.left : panel.right]
    # The map: framed by the view (10 x 8 m at the config's scale, centred).
    drawn = bbox(~colour_mask(sub, BACKGROUND, 0))
    assert drawn is not None, shot
    assert abs(drawn.width - MAP_SIZE[0] * view.scale) <= 4, (drawn, view, shot)
    assert abs(drawn.height - MAP_SIZE[1] * view.scale) <= 4, (drawn, view, shot)
    cx, cy = view.to_px(0.0, 0.0)
    dcx, dcy = drawn.centre
    assert abs(panel.left + dcx - cx) <= 3 and abs(panel.top + dcy - cy) <= 3, (drawn, view)
    n_free = int(colour_mask(sub, FREE, 3).sum())
    n_wall = int(colour_mask(sub, WALL, 8).sum())
    assert n_free > 40_000, (n_free, shot)
    assert n_wall > 40_000, (n_wall, shot)
    # The path: from the robot to the scenario's goal.
    path_px = bbox(colour_mask(img, PATH, 12))
    n_path = int(colour_mask(img, PATH, 12).sum())
    assert path_px is not None and n_path > 150, (n_path, shot)
    goal = load_scenario(SCENARIO).goal
    gx, gy = view.to_px(goal[0], goal[1])
    rx, ry = view.to_px((before[1] + after[1]) / 2, (before[2] + after[2]) / 2)
    assert path_px.left <= rx + 15 and path_px.right >= gx - 10, (path_px, rx, gx, shot)
    assert path_px.top <= ry + 15 and path_px.bottom >= gy - 10, (path_px, ry, gy, shot)
    # The robot: the orange /odom arrow at the robot's pose; the force arrows start there.
    win = img[int(ry) - 30 : int(ry) + 31, int(rx) - 30 : int(rx) + 31].astype(np.int16)
    red, green, blue = win[..., 0], win[..., 1], win[..., 2]
    robot = (red > 150) & (green > 60) & (green < 170) & (blue < 40)
    # The force arrows (lit, so shades of their colours): attractive green, total blue,
    # repulsive red (the laser's flat red has no blue, the path's green is brighter).
    attractive = (green >= 140) & (green <= 235) & (red <= 70) & (blue >= 30) & (blue <= 90)
    total = (blue >= 150) & (red <= 80) & (green <= 150)
    repulsive = (red >= 150) & (green <= 80) & (blue >= 15) & (blue <= 80)
    forces = attractive | total | repulsive
    n_robot, n_forces = int(robot.sum()), int(forces.sum())
    assert n_robot >= 20, (n_robot, (rx, ry), shot)
    assert n_forces >= 5, (n_forces, (rx, ry), shot)
    print(
        f"\nRViz screenshot {t_shot:.1f} s after the launch: render panel {panel.width}x"
        f"{panel.height}, map {drawn.width}x{drawn.height} px at {view.scale:g} px/m, "
        f"free {n_free}, walls {n_wall}, path {n_path}, robot {n_robot}, forces {n_forces} px"
    )


def test_2d_nav_goal_tool_sends_the_robot_to_the_click(rviz_run: Any) -> None:
    r = rviz_run
    assert _wait(lambda: _robot_moving(r), 60.0), f"robot not moving\n{r.log()[-3000:]}"
    _painted(r)
    view = find_view(read_xwd(r.fb))
    # Focus the render panel (a click on the background margin), pick the tool with its
    # shortcut, then click-drag from the goal point to the east (yaw 0).
    xdotool(r.display, "windowfocus", r.window)
    corner = (view.panel.left + 8, view.panel.top + 8)
    xdotool(r.display, "mousemove", str(corner[0]), str(corner[1]))
    xdotool(r.display, "click", "1")
    time.sleep(0.3)
    xdotool(r.display, "key", "g")
    time.sleep(0.3)
    px = view.to_px(*CLICK_GOAL)
    n_goals = len(r.probe().get("goals", []))
    t_click = time.monotonic()
    drag(r.display, px, (px[0] + 60, px[1]))
    park_pointer(r.display)
    assert _wait(lambda: len(r.probe().get("goals", [])) > n_goals, 10.0), (
        f"RViz published no goal on /move_base_simple/goal\n{r.log()[-2000:]}"
    )
    goal = r.probe()["goals"][-1]
    assert goal["frame"] == "map"
    assert math.hypot(goal["x"] - CLICK_GOAL[0], goal["y"] - CLICK_GOAL[1]) < 0.05, goal
    assert abs(goal["yaw"]) < 0.2, goal
    tol = load_scenario(SCENARIO).params.local_planner.xy_goal_tolerance

    def arrived() -> bool:
        d = r.probe()
        odom = d.get("odom")
        reached = [s for t, s in d.get("sim_status", []) if t >= goal["t"] and "reached" in s]
        return (
            bool(odom and reached)
            and math.hypot(odom[1] - goal["x"], odom[2] - goal["y"]) <= tol + 0.05
        )

    assert _wait(arrived, 60.0), (r.probe().get("odom"), r.probe().get("sim_status")[-3:])
    t_drive = time.monotonic() - t_click
    save_png(read_xwd(r.fb), r.tmp / "rviz_goal.png")
    odom = r.probe()["odom"]
    print(
        f"\n2D Nav Goal clicked at {CLICK_GOAL} -> goal ({goal['x']:.3f}, {goal['y']:.3f}, "
        f"yaw {goal['yaw']:.2f}); robot at ({odom[1]:.2f}, {odom[2]:.2f}) after "
        f"{t_drive:.1f} s wall"
    )

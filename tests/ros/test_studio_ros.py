"""The studio's ROS mode (``hybrid-planner studio --ros``, studio/ros_app.py).

* With a stand-in bridge (no ROS needed, in this process): what is drawn, goals from the gizmo
  and clicks, sliders -> parameters (validated against the whole tree), state display.
* Against the live stack (ROS needed, skipped without it): a private roscore, the three nodes
  on wall_goal, and the studio in a subprocess of the ROS interpreter (tests/ros/
  studio_probe.py drives it in-process: it sends a goal as a click does, waits for the path,
  moves sliders with ``handle.value = ...``, which runs the GUI callbacks synchronously). The
  test then kills roscore, starts a new one and launches the nodes again.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from planner.ros1.bridge import BridgeSnapshot, ForcesView, GridView, OdomView
from planner.ros1.conversions import COST_TRANSLATION, costmap_to_occupancy
from planner.ros1.launch import (
    REPO_ROOT,
    free_port,
    ros_env,
    ros_tool,
    stop_process,
    wait_for_master,
)
from planner.sim.scenario import load_scenario
from planner.types import LaserScan, Pose2D, Twist2D
from planner.world.grid import OccupancyGrid
from studio.ros_app import RateMeter, RosStudio, occupancy_to_cost, ros_status_markdown

SCENARIO = REPO_ROOT / "maps" / "scenarios" / "wall_goal.yaml"
START = (0.9, 2.0)
GOAL = (5.3, 2.0)
PROBE = Path(__file__).with_name("studio_probe.py")
#: apf_local's log line once it applied the slider's value (keys in any order)
APPLIED = re.compile(r"parameters changed: [^\n]*max_speed=0\.15")


def _wait(pred: Callable[[], Any], timeout: float = 5.0, interval: float = 0.02) -> Any:
    deadline = time.monotonic() + timeout
    while True:
        value = pred()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(interval)


# ============================================================================================
# a stand-in bridge (same surface as planner.ros1.bridge.RosBridge)


class FakeBridge:
    global_frame = "map"

    def __init__(self) -> None:
        self.state = "idle"
        self.data: dict[str, Any] = {}
        self.versions: dict[str, int] = {}
        self.goals: list[tuple[float, float, float]] = []
        self.server: dict[str, dict[str, Any]] = {
            "astar_global": {"weight": 1.3},
            "inflation_layer": {"inflation_radius": 0.6},
            "apf_local": {"max_speed": 0.22, "force_scale": 0.5},
            "sim_robot": {},
        }
        self.refuse: set[str] = set()  # nodes whose server fails (after the others took theirs)

    def start(self) -> FakeBridge:
        self.state = "connected"
        return self

    def stop(self) -> None:
        self.state = "stopped"

    def latest(self) -> BridgeSnapshot:
        return BridgeSnapshot(state=self.state, versions=dict(self.versions), **self.data)

    def version(self, key: str) -> int:
        return self.versions.get(key, 0)

    def publish(self, key: str, value: Any) -> None:
        self.data[key] = value
        self.versions[key] = self.versions.get(key, 0) + 1

    def send_goal(self, x: float, y: float, yaw: float = 0.0) -> None:
        if self.state != "connected":
            raise RuntimeError(f"not connected to a ROS master (state {self.state})")
        self.goals.append((x, y, yaw))

    def set_params(self, values: dict[str, Any]) -> dict[str, str]:
        from planner.config.params import param_info

        if self.state != "connected":
            raise OSError("connection refused")
        out: dict[str, str] = {}
        by_node: dict[str, dict[str, Any]] = {}
        for path, v in values.items():
            info = param_info(path)
            by_node.setdefault(info.node, {})[info.name] = v
            out[path] = f"/{info.node}/{info.name}"
        for node, changes in by_node.items():  # node after node, as RosBridge does
            if node in self.refuse:
                raise RuntimeError(f"/{node} did not answer")
            self.server.setdefault(node, {}).update(changes)
        return out

    def read_params(self) -> dict[str, Any]:
        if self.state != "connected":
            raise OSError("connection refused")
        return {k: dict(v) for k, v in self.server.items()}


def _grid() -> OccupancyGrid:
    data = np.zeros((40, 60), np.int8)
    data[0, :] = data[-1, :] = 100
    data[:, 0] = data[:, -1] = 100
    data[10:20, 30] = -1
    return OccupancyGrid(data, resolution=0.1, origin=(-1.0, -2.0, 0.0))


@pytest.fixture
def fake(tmp_path: Path) -> Iterator[tuple[RosStudio, FakeBridge]]:
    bridge = FakeBridge()
    st = RosStudio(
        port=0,
        export_dir=tmp_path / "exports",
        bridge=bridge,
        read_params=bridge.read_params,
        use_tf=False,
    )
    st.start()
    try:
        assert _wait(lambda: st.state == "connected")
        yield st, bridge
    finally:
        st.stop()


def test_fake_draws_what_the_topics_carry(fake: tuple[RosStudio, FakeBridge]) -> None:
    st, b = fake
    # nothing received yet: the nodes that start empty are hidden (studio.scene.show_if)
    assert not (st.scene.path.visible or st.scene.trajectory.visible)
    assert not st.scene.laser_hits.visible
    grid = _grid()
    b.publish("map", grid)
    cost = np.zeros((40, 60), np.uint8)
    cost[5:8, 5:8] = 254
    cost[8, 5:8] = 253
    cost[9, 5:8] = 120
    b.publish("costmap", GridView(OccupancyGrid(costmap_to_occupancy(cost), 0.1, (-1, -2, 0)), 0))
    path = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 0.5], [3.0, 1.0]])
    b.publish("path", path)
    assert _wait(lambda: st.shown_path.shape == (4, 2))
    np.testing.assert_allclose(st.shown_path, path)
    seg = np.asarray(st.scene.path.points)
    np.testing.assert_allclose(seg[:, 0, :2], path[:-1], atol=1e-6)
    np.testing.assert_allclose(seg[:, 1, :2], path[1:], atol=1e-6)
    assert st.scene.path.visible
    assert st.scene.map_image.visible and st.scene.has_costmap
    # the goal marker sits on the path's end until a goal is sent from here
    assert _wait(lambda: st.scene.goal.visible)
    np.testing.assert_allclose(st.scene.goal.position[:2], (3.0, 1.0))
    # odometry -> robot marker and an accumulated trajectory
    for k in range(10):
        b.publish("odom", OdomView(Pose2D(0.1 * k, 0.0, 0.0), Twist2D(0.2, 0.0), 0.1 * k, "odom"))
        assert _wait(lambda k=k: st.robot_pose is not None and st.robot_pose.x == 0.1 * k)
    # (the view writes the pose, then the marker, then the trajectory point)
    assert _wait(lambda: len(st.trajectory) == 10)
    assert st.scene.robot.visible
    assert _wait(lambda: st.scene.trajectory.visible)
    # laser hits in the world frame
    ranges = np.full(8, np.inf)
    ranges[0] = 1.0  # straight ahead of the robot at (0.9, 0)
    b.publish("scan", LaserScan(0.0, 7 * math.pi / 4, math.pi / 4, 0.1, 5.0, ranges, 1.0))
    assert _wait(lambda: np.asarray(st.scene.laser_hits.points).shape[0] == 1)
    np.testing.assert_allclose(st.scene.laser_hits.points[0, :2], (1.9, 0.0), atol=1e-5)
    assert _wait(lambda: st.scene.laser_hits.visible)
    # a scan that sees nothing (every range inf): no hits, and the empty node is hidden again
    b.publish(
        "scan", LaserScan(0.0, 7 * math.pi / 4, math.pi / 4, 0.1, 5.0, np.full(8, np.inf), 2.0)
    )
    assert _wait(lambda: np.asarray(st.scene.laser_hits.points).shape[0] == 0)
    assert _wait(lambda: not st.scene.laser_hits.visible)
    # forces: marker vectors are force_scale (read from the server: 0.5) metres per unit
    assert _wait(lambda: st.force_scale == 0.5, 5.0)
    z = np.zeros(2)
    b.publish("forces", ForcesView(np.array([0.9, 0.0]), np.array([0.5, 0]), z, z, None, 1.0))
    assert _wait(lambda: st.scene.forces.visible)
    arrows = np.asarray(st.scene.forces.points)
    # force 1.0 along +x: length 0.8 * tanh(1.0)
    assert arrows[0, 1, 0] - arrows[0, 0, 0] == pytest.approx(0.8 * math.tanh(1.0), abs=1e-5)


def test_fake_draws_the_world_overlays_and_the_obstacle_layer_live(
    fake: tuple[RosStudio, FakeBridge],
) -> None:
    """World != map as the simulator studio draws it: ``/sim/world``'s obstacles the ``/map``
    lacks in teal, the obstacle layer's marks (``/global_costmap/obstacle_layer``) in purple,
    each on its grid's placement, and a new layer message redraws the marks."""
    from studio import layers as L

    st, b = fake
    known = _grid()
    b.publish("map", known)
    world_data = known.data.copy()
    world_data[20:24, 40:44] = 100  # an unmapped box, only in the world
    b.publish("world", OccupancyGrid(world_data, resolution=0.1, origin=(-1.0, -2.0, 0.0)))
    sc = st.scene
    assert _wait(lambda: sc.world_extra_image.visible)
    img = np.asarray(sc.world_extra_image.image)
    k = img.shape[0] // 40
    teal = np.all(img[:, :, :3] == L.WORLD_EXTRA_RGB, axis=2) & (img[:, :, 3] > 0)
    expect = np.zeros((40, 60), bool)
    expect[20:24, 40:44] = True  # the walls both have are not drawn
    np.testing.assert_array_equal(teal[::k, ::k], expect)
    assert sc.world_extra_image.render_width == pytest.approx(6.0)
    assert not sc.observed_image.visible  # nothing marked yet
    layer = np.zeros((40, 60), np.int8)
    layer[20, 40:44] = 100  # the box's face the laser saw
    layer[30:, :] = -1
    b.publish("obstacle_layer", GridView(OccupancyGrid(layer, 0.1, (-1.0, -2.0, 0.0)), 0.0))
    assert _wait(lambda: sc.observed_image.visible)
    img = np.asarray(sc.observed_image.image)
    purple = np.all(img[:, :, :3] == L.OBSERVED_RGB, axis=2) & (img[:, :, 3] > 0)
    np.testing.assert_array_equal(purple[::k, ::k], layer == 100)
    layer2 = layer.copy()
    layer2[20, 40:44] = 0
    layer2[21, 39] = 100  # the next update: cleared and re-marked
    b.publish("obstacle_layer", GridView(OccupancyGrid(layer2, 0.1, (-1.0, -2.0, 0.0)), 1.0))

    def redrawn() -> bool:
        im = np.asarray(sc.observed_image.image)
        return bool(np.all(im[21 * k, 39 * k, :3] == L.OBSERVED_RGB)) and im[20 * k, 40 * k, 3] == 0

    assert _wait(redrawn)
    # the map the robot knows catches up with the world: no teal left
    b.publish("map", OccupancyGrid(world_data, resolution=0.1, origin=(-1.0, -2.0, 0.0)))
    assert _wait(lambda: not sc.world_extra_image.visible)


def test_fake_goal_drag_sends_on_release_and_click_at_once(
    fake: tuple[RosStudio, FakeBridge],
) -> None:
    st, b = fake
    b.publish("map", _grid())
    assert _wait(lambda: st.scene.map_image.visible)
    assert not st.handle_gizmo("start", (1.0, 1.0))
    for k in range(20):
        assert not st.handle_gizmo("update", (1.0 + 0.05 * k, 1.0))
    assert b.goals == []
    assert st.handle_gizmo("end", (2.0, 1.0))
    assert len(b.goals) == 1 and b.goals[0][:2] == (2.0, 1.0)
    # a click: the ray from above meets the ground at (3, 0.5)
    assert st.handle_click_ray((3.0, 0.5, 10.0), (0.0, 0.0, -1.0))
    assert b.goals[-1][:2] == pytest.approx((3.0, 0.5))
    # facing the travel direction: robot unknown -> 0; fixed yaw when the checkbox is off
    st.face_travel.value = False
    st.goal_yaw_deg.value = 90.0
    assert st.send_goal((1.5, 0.0))
    assert b.goals[-1][2] == pytest.approx(math.pi / 2)
    # outside /map: refused
    n = len(b.goals)
    assert not st.handle_click_ray((30.0, 0.5, 10.0), (0.0, 0.0, -1.0))
    assert len(b.goals) == n
    assert "outside" in st.messages[-1]
    # no master: refused with the reason
    b.state = "disconnected"
    assert not st.send_goal((1.0, 1.0))
    assert "not connected" in st.messages[-1]


def test_fake_sliders_write_the_nodes_parameters(fake: tuple[RosStudio, FakeBridge]) -> None:
    st, b = fake
    # seeded from the parameter server
    assert _wait(lambda: st.params_seeded)
    ctl = st.param_controls["apf_local.max_speed"]
    assert _wait(lambda: ctl.handle.value == 0.22)
    assert st.param_controls["astar_global.weight"].handle.value == 1.3
    ctl.handle.value = 0.15  # what a browser change does
    assert b.server["apf_local"]["max_speed"] == 0.15
    assert st.params.local_planner.max_speed == 0.15
    # out of bounds and against a cross-field rule (max_speed <= robot.max_vel_x): rejected
    for bad in (99.0, 1.5, float("nan")):
        ctl.handle.value = bad
        assert b.server["apf_local"]["max_speed"] == 0.15
        assert ctl.handle.value == 0.15
        assert "rejected" in st.messages[-1]
    # a section outside the live controls is still exported with the server's value
    _name, data = st.export_params("ros2")
    doc = yaml.safe_load(data)
    assert doc["apf_local"]["ros__parameters"]["max_speed"] == 0.15
    assert doc["astar_global"]["ros__parameters"]["weight"] == 1.3
    assert st.last_saved is not None and st.last_saved.read_bytes() == data
    # only the robot's nodes (what the planners read) get controls
    assert {p.split(".")[0] for p in st.param_controls} == {
        "astar_global",
        "inflation_layer",
        "obstacle_layer",
        "apf_local",
    }
    # a change made elsewhere (rosparam set) shows up on the next refresh
    b.server["apf_local"]["max_speed"] = 0.2
    assert st.refresh_params()
    assert ctl.handle.value == 0.2
    # no master: refused, the control goes back
    b.state = "disconnected"
    assert _wait(lambda: st.state == "disconnected")
    ctl.handle.value = 0.1
    assert ctl.handle.value == 0.2 and "not connected" in st.messages[-1]


def test_fake_robot_menu_writes_the_preset_to_the_nodes(
    fake: tuple[RosStudio, FakeBridge],
) -> None:
    """The robot-preset menu (as in the simulator studio) writes the preset's footprint,
    limits and laser to the nodes in one go, and shows ``custom`` once a value differs."""
    from planner.config.robot_presets import matching_robot_preset

    st, b = fake
    assert _wait(lambda: st.params_seeded, 5.0)
    menu = st.robot_menu
    # the fake server's apf_local.max_speed (0.22) is not the burger's (0.25): once the
    # nodes' values are read (the menu is synced under the lock after ``seeded`` is set),
    # the menu says so
    assert _wait(lambda: menu.value == "custom", 5.0), menu.value
    menu.value = "jackal"  # runs the callback as a browser's choice does
    assert _wait(lambda: b.server["apf_local"].get("footprint_padding") == 0.1)
    assert b.server["apf_local"]["footprint"].startswith("[[-0.21, -0.165]")
    assert b.server["apf_local"]["max_vel_x"] == 2.0
    assert b.server["simulation"]["num_beams"] == 1081
    assert matching_robot_preset(st.params) == "jackal" and menu.value == "jackal"
    assert st.set_param("apf_local.max_speed", 0.3)
    assert menu.value == "custom"
    assert st.set_robot("jackal")
    assert b.server["apf_local"]["max_speed"] == 0.5 and menu.value == "jackal"
    b.state = "disconnected"
    st._core.state = "disconnected"
    assert not st.set_robot("burger")  # refused as a whole, the menu shows what is in force
    assert menu.value == "jackal" and b.server["apf_local"]["max_vel_x"] == 2.0
    # a node that fails after another took its values: the earlier node gets its own back
    b.state = "connected"
    st._core.state = "connected"
    b.refuse = {"apf_local"}  # the bridge writes /simulation first (the preset's order)
    assert not st.set_robot("burger")
    assert b.server["simulation"]["num_beams"] == 1081 and menu.value == "jackal"
    assert b.server["apf_local"]["max_vel_x"] == 2.0


def test_fake_state_is_shown(fake: tuple[RosStudio, FakeBridge]) -> None:
    st, b = fake
    assert _wait(lambda: "connected to" in st.status_text())
    b.state = "disconnected"
    assert _wait(lambda: "DISCONNECTED" in st.status_text())
    assert st.master_uri in st.status_text()
    b.state = "connected"
    assert _wait(lambda: "connected to" in st.status_text())
    assert st.state_history[-3:] == ["connected", "disconnected", "connected"]


def test_fake_server_is_loopback_with_origin_guard(fake: tuple[RosStudio, FakeBridge]) -> None:
    import http.client

    st, _b = fake
    assert st.url.startswith("http://127.0.0.1:")

    def get(headers: dict[str, str]) -> int:
        conn = http.client.HTTPConnection("127.0.0.1", st.port, timeout=10)
        try:
            conn.request("GET", "/", headers=headers)
            return conn.getresponse().status
        finally:
            conn.close()

    assert get({}) == 200
    assert get({"Origin": "https://evil.example"}) == 403
    assert get({"Host": "evil.example"}) == 403
    assert st.server.request_share_url() is None


def test_occupancy_to_cost_inverts_the_costmap_2d_table() -> None:
    occ = np.array([0, 1, 50, 98, 99, 100, -1], np.int8)
    cost = occupancy_to_cost(occ)
    assert cost.tolist()[0] == 0 and cost.tolist()[-3:] == [253, 254, 255]
    np.testing.assert_array_equal(COST_TRANSLATION[cost], occ)
    all_occ = np.arange(-1, 101).astype(np.int8)
    np.testing.assert_array_equal(COST_TRANSLATION[occupancy_to_cost(all_occ)], all_occ)


def test_rates_and_status_markdown() -> None:
    r = RateMeter(window=2.0)
    for k in range(21):
        r.update(0.1 * k, {"odom": k})
    assert r.rate("odom") == pytest.approx(10.0)
    assert r.age("odom", 2.5) == pytest.approx(0.5)
    md = ros_status_markdown(
        state="disconnected",
        uri="http://127.0.0.1:1",
        rates={"odom": 10.0},
        ages={"odom": 0.5},
        apf_status="<b>x</b>",
        sim_status=None,
        goal=(1.0, 2.0, 0.0),
        seeded=False,
        messages=[],
    )
    assert "DISCONNECTED" in md and "reconnecting" in md and "&lt;b&gt;" in md


def test_cli_ros_without_interpreter_explains(tmp_path: Path) -> None:
    env = dict(os.environ)
    env["HYBRID_PLANNER_ROS_PYTHON"] = str(tmp_path / "missing-python")
    env.pop("HYBRID_PLANNER_STUDIO_ROS_REEXEC", None)
    code = "import sys; from planner.cli.main import main; sys.exit(main(sys.argv[1:]))"
    r = subprocess.run(
        [sys.executable, "-c", code, "studio", "--ros", "--port", "0"],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
        cwd=REPO_ROOT,
    )
    if "rospy" in sys.modules or r.returncode == 0:
        pytest.skip("this interpreter imports rospy")
    assert r.returncode == 2, r.stderr
    assert "bash scripts/setup_ros.sh" in r.stderr
    r = subprocess.run(
        [sys.executable, "-c", code, "studio", "--ros", "maps/house.yaml"],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
        cwd=REPO_ROOT,
    )
    assert r.returncode == 2 and "takes no map" in r.stderr


# ============================================================================================
# against the live stack


def test_cli_reexecs_into_the_ros_interpreter(ros_python_exe: Path, tmp_path: Path) -> None:
    """`hybrid-planner studio --ros` from the main venv re-executes with .venv-ros, serves at
    once (no master needed to come up) and stops on SIGTERM while still waiting for one."""
    env = ros_env(f"http://127.0.0.1:{free_port()}")  # nothing listens there
    env["ROS_HOME"] = str(tmp_path / "ros_home")
    env["HYBRID_PLANNER_ROS_PYTHON"] = str(ros_python_exe)
    log = tmp_path / "studio.log"
    code = "import sys; from planner.cli.main import main; sys.exit(main(sys.argv[1:]))"
    with open(log, "wb") as f:
        proc = subprocess.Popen(
            [sys.executable, "-c", code, "studio", "--ros", "--port", "0"],
            env=env,
            cwd=REPO_ROOT,
            stdout=f,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            m = _wait(
                lambda: re.search(
                    r"Hybrid Planner Studio \(ROS\): http://127\.0\.0\.1:(\d+)", log.read_text()
                ),
                30.0,
                0.1,
            )
            assert m, log.read_text()[-2000:]
            # the same process now runs the ROS interpreter (os.execve)
            cmdline = Path(f"/proc/{proc.pid}/cmdline").read_bytes().split(b"\0")
            assert cmdline[0].decode() == str(ros_python_exe), cmdline
            assert b"--ros" in cmdline
            import urllib.request

            with urllib.request.urlopen(f"http://127.0.0.1:{m.group(1)}/", timeout=10) as resp:
                assert resp.status == 200
            # rospy stays out of it until a master answers: inside init_node without one,
            # rospy.signal_shutdown can deadlock (see RosStudio._connect)
            time.sleep(1.5)
            assert "Unable to register with master" not in log.read_text()
            proc.send_signal(signal.SIGTERM)
            try:  # generous: a loaded CI machine stops it in seconds, not milliseconds
                rc = proc.wait(timeout=45)
            except subprocess.TimeoutExpired:
                pytest.fail(f"no exit 45 s after SIGTERM:\n{log.read_text()[-2000:]}")
            assert rc == 0, log.read_text()[-2000:]
        finally:
            stop_process(proc, grace=2.0)


def _wait_for_stage(
    path: Path, stage: str, proc: subprocess.Popen[Any], timeout: float
) -> dict[str, Any]:
    deadline = time.monotonic() + timeout
    data: dict[str, Any] = {"stages": []}
    while time.monotonic() < deadline:
        if path.exists():
            data = json.loads(path.read_text())
            if stage in data["stages"] or "error" in data:
                return data
        if proc.poll() is not None:
            return json.loads(path.read_text()) if path.exists() else data
        time.sleep(0.1)
    return data


@pytest.fixture(scope="module")
def live(ros_graph: Any) -> dict[str, Any]:
    g = ros_graph
    procs = g.procs
    t0 = time.monotonic()
    launch = procs.start(
        "launch",
        [sys.executable, "-m", "planner.cli.ros", "launch", str(SCENARIO), "--no-goal"],
    )
    out = g.tmp / "studio.json"
    probe = procs.start(
        "studio_probe",
        [
            str(g.python),
            str(PROBE),
            "--out",
            str(out),
            "--goal",
            f"{GOAL[0]},{GOAL[1]}",
            "--export-dir",
            str(g.tmp / "exports"),
            "--timeout",
            "80",
        ],
    )
    result: dict[str, Any] = {}
    data = _wait_for_stage(out, "data", probe, 60.0)
    if "data" in data["stages"]:
        # the node applies the slider's value (dynamic_reconfigure) at once
        _wait(lambda: APPLIED.search(procs.log("launch")), 5.0, 0.1)
    result["launch_log"] = procs.log("launch")
    stop_process(launch, grace=15.0)
    if "data" in data["stages"]:
        # lose the master, bring one back on the same port, launch the nodes again
        stop_process(g.core, grace=5.0)
        data = _wait_for_stage(out, "disconnected", probe, 20.0)
        g.core = procs.start(
            "roscore2", [ros_tool("roscore") or "/usr/bin/roscore", "-p", str(g.port)]
        )
        wait_for_master(g.uri, 30.0, g.core)
        data = _wait_for_stage(out, "reconnected", probe, 25.0)
        if "reconnected" in data["stages"]:
            launch2 = procs.start(
                "launch2", [sys.executable, "-m", "planner.cli.ros", "launch", str(SCENARIO)]
            )
            data = _wait_for_stage(out, "updated", probe, 45.0)
            stop_process(launch2, grace=15.0)
    stop_process(probe, grace=5.0)
    result.update(data)
    result["wall"] = time.monotonic() - t0
    result["probe_log"] = procs.log("studio_probe")[-4000:]
    return result


def _check(live: dict[str, Any], stage: str) -> None:
    assert "error" not in live, f"{live.get('error')}\n{live['probe_log']}"
    assert stage in live["stages"], f"stages {live['stages']}\n{live['probe_log']}"


def test_live_studio_shows_the_global_planners_path(live: dict[str, Any]) -> None:
    _check(live, "data")
    assert live["connected"] and live["goal_sent"]
    assert live["path_matches"], "the shown path is not one /global_path published"
    assert live["segments_match"]
    path = np.asarray(live["shown_path"])
    assert path.shape[0] > 10 and live["path_segments"] == path.shape[0] - 1
    tol = load_scenario(SCENARIO).params.local_planner.xy_goal_tolerance
    assert math.hypot(*(path[0] - START)) < 0.2, path[0]
    assert math.hypot(*(path[-1] - GOAL)) <= tol, path[-1]
    assert live["map_shown"] and live["map_shape"] == [80, 120]
    assert live["costmap_shown"] and live["costmap_before_goal"]
    # the robot drives along it: odometry trajectory, laser hits, force arrows
    assert live["trajectory_points"] >= 5
    assert live["laser_hits"] > 50
    assert live["forces_visible"]
    assert live["rates"]["odom"] > 5.0
    assert "connected to" in live["status_connected"]
    print(f"\nstudio --ros: {path.shape[0]} path points shown, live test {live['wall']:.1f} s")


def test_live_slider_changes_the_nodes_parameter(live: dict[str, Any]) -> None:
    _check(live, "data")
    # seeded from the nodes' parameters
    assert live["params_seeded"]
    assert live["seeded_weight"] == live["server_weight"]
    assert live["seeded_max_speed"] == live["slider_max_speed_before"] == 0.25
    # the slider wrote the node's private parameter, and the node applied it
    assert live["param_after_slider"] == 0.15
    assert APPLIED.search(live["launch_log"]), live["launch_log"][-3000:]
    assert live["inflation_after_slider"] == 0.6
    # rejected values change nothing (out of bounds; above robot.max_vel_x)
    assert live["param_after_bad"] == 0.15 and live["slider_after_bad"] == 0.15
    assert live["param_after_cross"] == 0.15 and live["slider_after_cross"] == 0.15
    assert sum("rejected" in m for m in live["messages"]) >= 2
    # the export holds what the nodes run with
    assert live["export_max_speed"] == 0.15 and live["export_inflation"] == 0.6
    assert live["export_saved"] and Path(live["export_saved"]).exists()


def test_live_loss_of_master_is_shown_and_recovered(live: dict[str, Any]) -> None:
    _check(live, "updated")
    assert live["state_after_kill"] == "disconnected"
    assert "DISCONNECTED" in live["status_disconnected"]
    assert "reconnecting" in live["status_disconnected"]
    assert live["set_while_disconnected"] is False
    assert live["state_after_restart"] == "connected"
    assert "connected to" in live["status_reconnected"]
    # the nodes on the new master: a new path is shown, the controls follow its parameters
    assert live["updated"], live["probe_log"]
    path = np.asarray(live["updated_path"])
    assert path.shape[0] > 10
    assert math.hypot(*(path[-1] - GOAL)) <= 0.3
    assert live["updated_slider_max_speed"] == 0.25
    h = [s for s in live["state_history"] if s != "connecting"]
    assert h == ["connected", "disconnected", "connected"], live["state_history"]

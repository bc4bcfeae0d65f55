"""Headless wiring tests: a real viser server on a free port, no browser.

Assigning ``handle.value`` on the server runs the GUI callbacks synchronously with
``event.client = None``, i.e. the same code path as a browser change.
"""

from __future__ import annotations

import http.client
import math
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import viser
import websockets.exceptions
import websockets.sync.client
import yaml

from planner.config.params import Params, from_yaml, get_value, to_yaml
from planner.sim.scenario import load_scenario
from studio import files as F
from studio.app import Studio, request_allowed


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory) -> Studio:
    export_dir = tmp_path_factory.mktemp("exports")
    st = Studio(port=0, export_dir=export_dir, max_upload_bytes=300_000)
    st.start()
    yield st
    st.stop()


def _params(st: Studio) -> Params:
    return st.runner.params


def _set(st: Studio, path: str, value: object) -> None:
    st.panels.params[path].handle.value = value


# ------------------------------------------------------------------ parameters


def test_slider_changes_runner_params(studio: Studio, wait) -> None:
    _set(studio, "apf_local.att_gain", 2.5)
    wait(lambda: _params(studio).local_planner.att_gain == 2.5)
    h = studio.panels.params["apf_local.att_gain"].handle
    assert isinstance(h.value, float)
    _set(studio, "inflation_layer.inflation_radius", 0.6)
    wait(lambda: _params(studio).costmap.inflation_radius == 0.6)
    # the costmap was rebuilt: the snapshot's costmap_version moves on
    v0 = studio.runner.latest().costmap_version
    _set(studio, "inflation_layer.inflation_radius", 0.65)
    wait(lambda: studio.runner.latest().costmap_version > v0)

    # and the overlay image follows it
    def overlay_current() -> bool:
        key = studio.scene.costmap_key()
        return key is not None and key[1] == studio.runner.latest().costmap_version

    wait(overlay_current)


def test_controls_of_every_kind(studio: Studio, wait) -> None:
    kinds = {c.kind for c in studio.panels.params.values()}
    assert kinds >= {"slider", "checkbox", "dropdown", "number", "text"}
    for ctl in studio.panels.params.values():
        # label = YAML key and unit ("max_vel_x [m/s]")
        unit = ctl.info.spec.unit
        want = (
            f"{ctl.info.name} [{unit}]"
            if unit and ctl.info.spec.kind is not bool
            else ctl.info.name
        )
        assert ctl.handle.label == want
        if ctl.kind == "slider" and ctl.info.spec.kind is float:
            assert isinstance(ctl.handle.value, float)
    _set(studio, "astar_global.connectivity", "4")  # int choices -> dropdown of strings
    wait(lambda: _params(studio).global_planner.connectivity == 4)
    _set(studio, "astar_global.connectivity", "8")
    _set(studio, "astar_global.simplify", True)
    wait(lambda: _params(studio).global_planner.simplify is True)
    _set(studio, "astar_global.simplify", False)
    _set(studio, "apf_local.goal_factor", "ge_cui")
    wait(lambda: _params(studio).local_planner.goal_factor == "ge_cui")
    _set(studio, "apf_local.goal_factor", "exp")
    wait(lambda: _params(studio).local_planner.goal_factor == "exp")


@pytest.mark.parametrize(
    ("path", "bad"),
    [
        ("apf_local.att_gain", 999.0),  # above the maximum
        ("apf_local.att_gain", math.nan),  # NaN over the wire
        ("apf_local.max_speed", 1.5),  # in range, but above robot.max_vel_x (cross-field)
        ("astar_global.heuristic", "dijkstra"),  # not a choice
    ],
)
def test_invalid_value_reverts_the_control(studio: Studio, path: str, bad: object) -> None:
    studio.runner.call(lambda s: None).result(5)  # drain pending commands
    before = _params(studio)
    handle = studio.panels.params[path].handle
    shown = handle.value
    n_msgs = len(studio.messages)
    handle.value = bad
    assert handle.value == shown  # reverted synchronously
    studio.runner.call(lambda s: None).result(5)
    assert _params(studio) == before
    assert len(studio.messages) > n_msgs
    assert "Invalid parameter" in studio.messages[-1]


def test_the_footprint_box_changes_the_robot_and_its_outline(studio: Studio, wait) -> None:
    rect = "[[0.25, 0.12], [-0.25, 0.12], [-0.25, -0.12], [0.25, -0.12]]"
    ctl = studio.panels.params["apf_local.footprint"]
    assert ctl.kind == "text" and ctl.handle.value == "[]"
    scene = studio.scene
    assert scene is not None
    disc_body = scene.robot
    _set(studio, "apf_local.footprint", rect)
    wait(lambda: _params(studio).robot.footprint == rect)
    # the render loop redraws: the outline is the rectangle (4 segments), the body a prism
    # the render thread sets the outline, then swaps the body: wait for both (a fresh
    # clone's first polygon footprint may JIT-compile its kernels first: allow a minute)
    wait(lambda: len(scene.footprint.points) == 4 and scene.robot is not disc_body, 60.0)
    seg = np.asarray(scene.footprint.points)
    assert np.allclose(np.abs(seg[..., :2]).max(axis=(0, 1)), [0.25, 0.12], atol=1e-6)
    assert np.allclose(np.asarray(scene.robot.vertices)[:, 2].max(), 0.16, atol=1e-6)
    # a bow tie is refused with one line naming the key, and the box shows the value in force
    studio.runner.call(lambda s: None).result(5)  # drain pending commands
    n_msgs = len(studio.messages)
    ctl.handle.value = "[[1, 1], [-1, -1], [1, -1], [-1, 1]]"
    assert ctl.handle.value == rect
    assert any("apf_local.footprint" in m for m in list(studio.messages)[n_msgs:])
    _set(studio, "apf_local.footprint", "[]")
    wait(lambda: _params(studio).robot.footprint == "[]")
    wait(lambda: len(scene.footprint.points) == 32)


def test_the_robot_menu_applies_a_preset(studio: Studio, wait) -> None:
    from planner.config.robot_presets import apply_robot_preset

    menu = studio.panels.robot
    assert set(menu.options) == {"burger", "jackal", "custom"}
    studio.set_params(Params()).result(5)  # whatever an earlier test left
    wait(lambda: menu.value == "burger")
    before = _params(studio)
    menu.value = "jackal"
    wait(lambda: _params(studio) == apply_robot_preset(before, "jackal"))
    fp = studio.panels.params["apf_local.footprint"].handle
    wait(lambda: fp.value == _params(studio).robot.footprint)
    wait(lambda: len(studio.scene.footprint.points) == 4, 60.0)  # type: ignore[union-attr]
    # a value of its own: the menu says custom
    _set(studio, "apf_local.max_speed", 0.4)
    wait(lambda: menu.value == "custom")
    menu.value = "burger"
    wait(lambda: _params(studio) == before)
    wait(lambda: menu.value == "burger")


def test_params_change_updates_every_control(studio: Studio, wait) -> None:
    new = Params()
    new = from_yaml(
        "apf_local: {rep_gain: 12.5, lookahead: 0.7}\nastar_global: {weight: 1.3}\n", base=new
    )
    studio.set_params(new).result(5)
    panels = studio.panels
    wait(lambda: panels.params["apf_local.rep_gain"].handle.value == 12.5)
    wait(lambda: panels.params["apf_local.lookahead"].handle.value == 0.7)
    wait(lambda: panels.params["astar_global.weight"].handle.value == 1.3)
    studio.set_params(Params()).result(5)
    wait(lambda: panels.params["apf_local.rep_gain"].handle.value == 8.0)


def test_speed_slider(studio: Studio, wait) -> None:
    studio.panels.speed.value = 4.0
    wait(lambda: studio.runner.real_time_factor == 4.0)
    studio.panels.speed.value = 50.0  # over the limit: reverted, unchanged
    assert studio.panels.speed.value == 4.0
    assert studio.runner.real_time_factor == 4.0
    studio.panels.speed.value = 1.0
    wait(lambda: studio.runner.real_time_factor == 1.0)


# ------------------------------------------------------------------ export / import


def test_export_equals_to_yaml_and_is_saved(studio: Studio, wait) -> None:
    _set(studio, "apf_local.rep_gain", 9.5)
    wait(lambda: _params(studio).local_planner.rep_gain == 9.5)
    for layout in ("ros1", "ros2"):
        name, data = studio.export_params(layout)
        assert data.decode() == to_yaml(_params(studio), layout=layout)
        assert name.endswith(f"_params_{layout}.yaml")
        assert studio.last_download == (name, data)
        saved = studio.last_saved
        assert saved is not None and saved.parent == studio.export_dir
        assert saved.read_bytes() == data
        # a robot file: the robot's nodes, no simulation block (that stays the scenario's)
        assert from_yaml(data, base=_params(studio)) == _params(studio)
        assert "time_limit" not in data.decode()


def test_export_button_path(studio: Studio) -> None:
    studio.panels.export_ros2.value = True  # a click with client None
    assert studio.last_download is not None
    name, data = studio.last_download
    assert name.endswith("_params_ros2.yaml")
    assert "ros__parameters" in data.decode()


def test_import_restores_params(studio: Studio, wait) -> None:
    _, data = studio.export_params("ros2")
    exported = from_yaml(data)
    _set(studio, "apf_local.att_gain", 4.0)
    _set(studio, "astar_global.weight", 2.0)
    wait(lambda: _params(studio).global_planner.weight == 2.0)
    fut = studio.import_params("tuned.yaml", data)
    assert fut is not None
    fut.result(5)
    assert _params(studio) == exported
    wait(lambda: studio.panels.params["astar_global.weight"].handle.value == 1.1)


@pytest.mark.parametrize(
    ("content", "expect"),
    [
        (b"apf_local: {att_gain: [1, 2", "not valid YAML"),
        (b"apf_local: {att_gian: 1.0}\n", "att_gain"),  # unknown key, did-you-mean
        (b"apf_local: {att_gain: 500.0}\n", "maximum"),
    ],
)
def test_bad_import_is_reported(studio: Studio, content: bytes, expect: str) -> None:
    before = _params(studio)
    assert studio.import_params("bad.yaml", content) is None
    assert "Parameters not imported" in studio.messages[-1]
    assert expect in studio.messages[-1]
    assert _params(studio) == before


def test_scenario_export_round_trips(studio: Studio, tmp_path: Path) -> None:
    res = studio.export_scenario()
    assert res is not None
    name, data = res
    assert name.endswith("_scenario.yaml")
    saved = studio.last_saved
    assert saved is not None and saved.parent == studio.export_dir
    sc = load_scenario(saved)
    snap = studio.runner.latest()
    assert sc.goal[:2] == pytest.approx(snap.goal)
    assert (sc.start.x, sc.start.y) == pytest.approx((snap.start.x, snap.start.y))
    assert sc.params == _params(studio)


def test_export_names_are_sanitised(tmp_path: Path) -> None:
    assert F.sanitize_filename("../../etc/passwd") == "passwd"
    assert F.sanitize_filename("..") == "export"
    assert F.sanitize_filename("a b/c?.yaml") == "c_.yaml"
    assert F.sanitize_filename(".hidden") == "hidden"
    p = F.save_export(tmp_path, "../escape.yaml", b"x")
    assert p == (tmp_path / "escape.yaml").resolve()
    link = tmp_path / "link.yaml"
    link.symlink_to(tmp_path.parent / "outside.yaml")
    with pytest.raises(F.UploadError):
        F.save_export(tmp_path, "link.yaml", b"x")
    assert not (tmp_path.parent / "outside.yaml").exists()


# ------------------------------------------------------------------ uploads


def _map_state(st: Studio) -> tuple[object, object]:
    grid = st.runner.call(lambda s: s.grid).result(5)
    return st.scenario, grid


def test_bad_uploads_leave_the_map_intact(studio: Studio, maps_dir: Path, zip_of, wait) -> None:
    before = _map_state(studio)
    yaml_bytes = (maps_dir / "house.yaml").read_bytes()
    cases = [
        # corrupt PGM
        ("broken.zip", zip_of({"house.yaml": yaml_bytes, "house.pgm": b"P5\n200 160\n255\n\x00"}),
         "house.pgm"),
        # missing image
        ("noimage.zip", zip_of({"house.yaml": yaml_bytes}), "not in the archive"),
        # oversize
        ("big.zip", b"\0" * 300_001, "upload limit"),
        # not a zip
        ("fake.zip", b"hello", "not a valid zip"),
        # an image without its YAML first
        ("lonely.pgm", (maps_dir / "house.pgm").read_bytes(), "upload the map YAML first"),
        # wrong kind
        ("notes.txt", b"hi", "expected a map"),
        # a zip bomb-ish archive (declared size over the cap)
        ("bomb.zip", zip_of({"m.yaml": yaml_bytes, "m.pgm": b"\0" * 400_000}), "unpacks to"),
    ]  # fmt: skip
    for name, content, expect in cases:
        n = len(studio.messages)
        assert studio.upload_map(name, content) is False
        assert len(studio.messages) > n, name
        assert "Map not loaded" in studio.messages[-1], name
        assert expect in studio.messages[-1], (name, studio.messages[-1])
        assert _map_state(studio) == before
    # the simulation keeps running
    t0 = studio.runner.latest().t
    wait(lambda: studio.runner.latest().t > t0 or studio.runner.latest().status != "running")


def test_yaml_then_corrupt_image_is_reported(studio: Studio, maps_dir: Path) -> None:
    before = _map_state(studio)
    assert studio.upload_map("house.yaml", (maps_dir / "house.yaml").read_bytes()) is False
    assert "Map YAML received" in studio.messages[-1]
    assert studio.upload_map("house.pgm", b"P5\nnot a pgm") is False
    assert "Map not loaded" in studio.messages[-1]
    assert _map_state(studio) == before


def test_good_upload_switches_the_map_and_back(studio: Studio, maps_dir: Path, zip_of, wait):
    data = zip_of(
        {
            "u_trap.yaml": (maps_dir / "u_trap.yaml").read_bytes(),
            "u_trap.pgm": (maps_dir / "u_trap.pgm").read_bytes(),
        }
    )
    assert studio.upload_map("u_trap.zip", data) is True
    assert studio.current_entry_label() == "upload: u_trap"
    assert "upload: u_trap" in studio.panels.scenario.options
    grid = studio.runner.call(lambda s: s.grid).result(5)
    assert grid.data.shape == studio.scenario.map.grid.data.shape
    wait(lambda: studio.runner.latest().plan_version >= 1)
    # back to the bundled house via the dropdown
    studio.panels.scenario.value = "scenario: house"
    assert studio.current_entry_label() == "scenario: house"
    wait(lambda: studio.runner.latest().plan_version >= 1)
    assert studio.scenario.name == "house"


# ------------------------------------------------------------------ goal, start, obstacles


def test_goal_request_produces_a_new_path(studio: Studio, wait) -> None:
    snap0 = studio.runner.latest()
    res = studio.request_goal((2.0, 2.5), final=True).result(5)
    assert res.ok, res.message
    assert res.path is not None and np.allclose(res.path[-1], (2.0, 2.5))
    # planned on the simulation thread in well under a second (the whole round trip also
    # waits behind the sim's step burst and the render frame: not bounded here)
    assert 0.0 < res.planning_time < 1.0 and res.latency >= res.planning_time
    wait(lambda: studio.runner.latest().goal == (2.0, 2.5))
    wait(lambda: studio.runner.latest().plan_version > snap0.plan_version)
    snap = studio.runner.latest()
    assert np.allclose(snap.path[-1], (2.0, 2.5))
    # the gizmo follows the goal
    wait(lambda: np.allclose(studio.scene.goal_gizmo.position[:2], (2.0, 2.5)))


def test_goal_in_a_wall_is_refused_with_a_message(studio: Studio) -> None:
    goal_before = studio.runner.latest().goal
    res = studio.request_goal((-5.0 + 0.02, 0.0), final=True).result(5)  # outer band
    assert not res.ok
    assert "occupied" in res.message or "Occupied" in res.message
    assert "Goal not set" in studio.messages[-1]
    assert studio.runner.latest().goal == goal_before
    res = studio.request_goal((math.inf, 0.0)).result(5)
    assert not res.ok


def test_drag_latest_wins(studio: Studio, wait) -> None:
    futs = [studio.request_goal((1.0 + 0.05 * i, 2.5), final=(i == 19)) for i in range(20)]
    last = futs[-1].result(5)
    assert last.ok
    wait(lambda: studio.runner.latest().goal == (1.0 + 0.05 * 19, 2.5))
    # superseded requests never ran (at most one in flight)
    assert all(f.done() for f in futs)


def test_click_modes(studio: Studio, wait) -> None:
    panels = studio.panels
    panels.click_mode.value = "obstacle"
    n0 = studio.runner.latest().obstacles_xy.shape[0]
    studio.handle_click((0.0, 2.5)).result(5)
    wait(lambda: studio.runner.latest().obstacles_xy.shape[0] == n0 + 1)
    studio.clear_obstacles().result(5)
    wait(lambda: studio.runner.latest().obstacles_xy.shape[0] == 0)
    panels.click_mode.value = "start"
    studio.handle_click((-3.5, -0.4)).result(5)
    wait(lambda: studio.runner.latest().start.x == -3.5)
    n = len(studio.messages)
    studio.handle_click((-5.0 + 0.3, 0.0)).result(5)  # in the wall
    wait(lambda: len(studio.messages) > n)
    assert "Start not set" in studio.messages[-1]
    assert studio.handle_click((100.0, 100.0)) is None  # outside the map
    assert "Outside the map" in studio.messages[-1]
    panels.click_mode.value = "goal"
    studio.handle_click((3.3, -1.8)).result(5)
    wait(lambda: studio.runner.latest().goal == (3.3, -1.8))


def test_view_layers_ghost_field_expansions(studio: Studio, wait) -> None:
    studio.play().result(5)
    for attr in ("ghost", "force_field", "expansions", "laser_beams"):
        studio.panels.toggles[attr].value = True
    wait(lambda: studio._ghost_snap is not None, timeout=15)
    wait(lambda: abs(studio._ghost_snap.t - studio.runner.latest().t) < 1.0, timeout=15)
    assert studio._ghost_sim is not None
    assert studio._ghost_sim.params.local_planner.follow_path is False
    wait(lambda: studio._field is not None)
    pts, forces = studio._field
    assert pts.shape == forces.shape and pts.shape[0] > 100
    wait(lambda: studio.scene._expanded_key is not None)
    wait(lambda: studio.scene.ghost_robot.visible)  # drawn by the next frame
    for attr in ("ghost", "force_field", "expansions", "laser_beams"):
        studio.panels.toggles[attr].value = False
    wait(lambda: not studio.scene.ghost_robot.visible)


def test_run_controls(studio: Studio, wait) -> None:
    studio.panels.pause.value = True
    wait(lambda: studio.runner.paused)
    t0 = studio.runner.latest().t
    studio.panels.step.value = True
    wait(lambda: studio.runner.latest().t > t0)
    studio.panels.reset.value = True
    wait(lambda: studio.runner.latest().t == 0.0)
    studio.panels.play.value = True
    wait(lambda: not studio.runner.paused)
    wait(lambda: studio.runner.latest().t > 0.0)


def test_status_markdown_escapes_html(studio: Studio) -> None:
    from studio.panel_text import status_markdown

    snap = studio.runner.latest()
    md = status_markdown(
        snap,
        paused=False,
        rtf=1.0,
        steps_per_second=20.0,
        scenario="<script>alert(1)</script>",
        messages=["<img src=x onerror=alert(1)>"],
    )
    assert "<script>" not in md and "<img" not in md
    assert "&lt;script&gt;" in md


# ------------------------------------------------------------------ safety


@pytest.mark.slow
def test_planner_does_not_import_viser() -> None:
    code = (
        "import sys, planner, planner.sim.simulator, planner.sim.runner\n"
        "assert 'viser' not in sys.modules, 'viser imported'\n"
        "assert 'studio' not in sys.modules, 'studio imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_binds_loopback_by_default(studio: Studio) -> None:
    assert Studio.__init__.__kwdefaults__["host"] == "127.0.0.1"
    assert studio.host == "127.0.0.1"
    assert studio.url == f"http://127.0.0.1:{studio.port}"
    tcp = Path("/proc/net/tcp")
    if not tcp.exists():
        pytest.skip("no /proc/net/tcp")
    port_hex = f"{studio.port:04X}"
    listening = [
        line.split()[1]
        for line in tcp.read_text().splitlines()[1:]
        if line.split()[1].endswith(f":{port_hex}") and line.split()[3] == "0A"
    ]
    assert listening == [f"0100007F:{port_hex}"]


def test_share_tunnel_disabled(studio: Studio) -> None:
    assert studio.server.request_share_url() is None
    assert studio.server._share_tunnel is None


def _ws(studio: Studio, origin: str | None) -> None:
    with websockets.sync.client.connect(
        f"ws://127.0.0.1:{studio.port}",
        origin=origin,  # type: ignore[arg-type]
        subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
        open_timeout=5,
    ) as ws:
        ws.recv(timeout=5)  # the server talks to an accepted client


def test_foreign_origin_is_rejected(studio: Studio) -> None:
    with pytest.raises(websockets.exceptions.InvalidStatus) as info:
        _ws(studio, "http://evil.example")
    assert info.value.response.status_code == 403
    with pytest.raises(websockets.exceptions.InvalidStatus):
        _ws(studio, "http://127.0.0.1.evil.example:8080")
    _ws(studio, f"http://127.0.0.1:{studio.port}")
    _ws(studio, f"http://localhost:{studio.port}")
    _ws(studio, None)  # non-browser clients send no Origin


def test_dns_rebinding_host_is_rejected(studio: Studio) -> None:
    conn = http.client.HTTPConnection("127.0.0.1", studio.port, timeout=5)
    conn.request("GET", "/", headers={"Host": f"evil.example:{studio.port}"})
    assert conn.getresponse().status == 403
    conn.close()
    conn = http.client.HTTPConnection("127.0.0.1", studio.port, timeout=5)
    conn.request("GET", "/")
    assert conn.getresponse().status == 200
    conn.close()


def test_request_allowed_rules() -> None:
    ok = request_allowed
    assert ok(None, "127.0.0.1:8080", "127.0.0.1")
    assert ok("http://localhost:8080", "localhost:8080", "127.0.0.1")
    assert ok("http://[::1]:8080", "[::1]:8080", "127.0.0.1")
    assert not ok("http://evil.example", "127.0.0.1:8080", "127.0.0.1")
    assert not ok("null", "127.0.0.1:8080", "127.0.0.1")
    assert not ok(None, "evil.example:8080", "127.0.0.1")
    assert not ok(None, None, "127.0.0.1")
    # explicit LAN binding: same-origin only
    assert ok("http://192.168.1.5:8080", "192.168.1.5:8080", "0.0.0.0")
    assert ok(None, "192.168.1.5:8080", "0.0.0.0")
    assert not ok("http://evil.example", "192.168.1.5:8080", "0.0.0.0")


def test_bad_target_raises_a_clear_error(tmp_path: Path) -> None:
    from planner.errors import HybridPlannerError

    with pytest.raises(HybridPlannerError, match="no such file"):
        Studio(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("map: nowhere.yaml\nstart: [0, 0]\ngoal: [1, 1]\n")
    with pytest.raises(HybridPlannerError, match="nowhere.yaml"):
        Studio(bad)


def test_serve_bad_target_returns_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from studio.app import serve

    assert serve(tmp_path / "missing.yaml", port=0) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and "Traceback" not in err


def test_map_target_builds_a_scenario(maps_dir: Path) -> None:
    st = Studio(maps_dir / "u_trap.yaml", port=0)
    assert st.scenario.map_path == (maps_dir / "u_trap.yaml").resolve()
    assert st.current_entry_label() == "map: u_trap"


def test_stop_joins_all_threads(wait) -> None:
    before = {t.ident for t in threading.enumerate()}
    st = Studio(port=0)
    st.start()
    assert st.runner.running
    names = {t.name for t in threading.enumerate()}
    assert {"sim-runner", "studio-render"} <= names
    st.stop()
    st.stop()  # idempotent
    assert not st.runner.running
    wait(lambda: {t.ident for t in threading.enumerate() if t.is_alive()} <= before, timeout=10)


def test_yaml_helpers() -> None:
    assert F.kind_of("A.ZIP") == "zip" and F.kind_of("m.yml") == "yaml"
    assert F.kind_of("m.pgm") == "image" and F.kind_of("m.txt") == "other"
    assert F.base_name("C:\\maps\\house.pgm") == "house.pgm"
    assert F.image_key(b"image: ../../etc/passwd\n") == "../../etc/passwd"
    assert F.image_key(b"[") is None
    assert yaml.safe_load(b"a: 1") == {"a": 1}


def test_uploaded_yaml_never_reads_server_paths(tmp_path: Path, maps_dir: Path) -> None:
    doc = (maps_dir / "house.yaml").read_text().replace("image: house.pgm", "image: /etc/passwd")
    up = F.MapUpload("evil.yaml", doc.encode(), "house.pgm", (maps_dir / "house.pgm").read_bytes())
    loaded = F.load_upload(up)
    assert loaded.grid.data.shape == (160, 200)
    ypath = F.write_uploaded_map(tmp_path / "up", up)
    assert yaml.safe_load(ypath.read_text())["image"] == "house.pgm"
    assert ypath.parent == (tmp_path / "up").resolve()


def test_get_value_helper_consistency(studio: Studio) -> None:
    for path, ctl in studio.panels.params.items():
        v = get_value(_params(studio), path)
        if ctl.kind == "dropdown":
            assert ctl.handle.value == str(v)


def test_cli_registration(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import argparse

    from studio.cli import register

    ap = argparse.ArgumentParser()
    register(ap.add_subparsers(dest="cmd"))
    args = ap.parse_args(["studio", "maps/house.yaml", "--port", "0", "--export-dir", "out"])
    assert (args.target, args.host, args.port, args.export_dir) == (
        "maps/house.yaml",
        "127.0.0.1",
        0,
        "out",
    )
    args = ap.parse_args(["studio", str(tmp_path / "nope.yaml"), "--port", "0"])
    assert args.func(args) == 2
    assert "no such file" in capsys.readouterr().err

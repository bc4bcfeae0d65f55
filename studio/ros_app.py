"""The studio's ROS mode: the same web app, fed by a live ROS 1 graph instead of a simulator.

``hybrid-planner studio --ros`` joins the graph at ``ROS_MASTER_URI`` through
:class:`planner.ros1.bridge.RosBridge` and draws what the nodes publish: ``/map``,
``/global_costmap`` (overlay, re-sent only when a new one differs), ``/global_path``, the
trajectory accumulated from ``/odom``, the laser hits of ``/scan``, the force arrows of
``/apf/forces`` and the robot. A click on the map or the end of a goal-gizmo drag publishes a
goal on ``/move_base_simple/goal``; the parameter controls (local planner, global planner,
costmap, recovery) write the nodes' private parameters, which they poll twice a second, so a
real robot (or Gazebo, or ``sim_robot``) is tuned from the browser and the parameters exported
as ROS 1 / ROS 2 YAML once it drives well. The values the studio holds are read from the
parameter server when it connects (and every few seconds), so the export is what the nodes use.

Losing the master shows a red *disconnected - reconnecting* state (and a notification); the
bridge re-subscribes when a master answers again and the display follows the new data.

Must run in an interpreter that imports rospy (``.venv-ros/bin/python``; ``studio --ros``
re-executes itself there). Threads: the bridge's monitor and rospy's own; one render loop
(~20 Hz) that polls :meth:`RosBridge.latest` and updates existing scene handles; one thread
that re-reads the parameter server; viser's callback pool (callbacks validate, call the bridge
and return).

Example::

    studio = RosStudio(port=0).start()
    print(studio.url, studio.bridge.state)
    studio.stop()
"""

from __future__ import annotations

import contextlib
import html
import logging
import math
import os
import socket
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np
import viser
from numpy.typing import NDArray

from planner.config.params import (
    NODES,
    ParamInfo,
    Params,
    default_params,
    get_value,
    iter_params,
    to_yaml,
    with_value,
)
from planner.errors import ParameterError
from planner.ros1.nodes import (
    COST_TRANSLATION,
    apply_overrides,
    compose,
    overrides_from_namespaces,
    pose_from_transform,
)
from planner.types import Pose2D
from planner.world.grid import OccupancyGrid
from studio import files as F
from studio import layers as L
from studio.app import create_server, run_until_signal, server_url, stop_server
from studio.panels import (
    SECTION_TITLES,
    QuietWrites,
    control_kind,
    control_value,
    make_param_handle,
)
from studio.scene import Z_COSTMAP, Z_FORCES, Z_LASER, Z_MAP, Z_PATH, Z_TRAJ, SceneNodes

log = logging.getLogger(__name__)

#: Parameter sections with live controls (the ones ``astar_global`` and ``apf_local`` poll).
ROS_SECTIONS = ("local_planner", "global_planner", "costmap", "recovery")
DEFAULT_MASTER_URI = "http://localhost:11311"
DEFAULT_FORCE_SCALE = 0.25  # apf_local's ~force_scale: marker metres per force unit

RENDER_HZ = 20.0
STATUS_PERIOD = 0.5
PARAM_REFRESH_PERIOD = 2.0
RATE_WINDOW = 3.0
TRAJ_MAX_POINTS = 50_000
TRAJ_SHOWN_POINTS = 4000
TRAJ_MIN_STEP = 0.01  # m between two stored trajectory points
RATE_TOPICS = ("map", "costmap", "path", "odom", "scan", "forces")
STALE_AFTER = 5.0  # s without /odom and /scan before the status says so


# ============================================================================================
# pure helpers


def _occupancy_to_cost_lut() -> NDArray[np.uint8]:
    """Inverse of costmap_2d's cost -> occupancy table, indexed by the occupancy value as
    uint8 (-1 -> 255): 0 free, 1..98 -> the middle of their cost band, 99 inscribed (253),
    100 lethal (254), negative unknown (255), 101..127 lethal."""
    lut = np.zeros(256, dtype=np.uint8)
    costs = np.arange(1, 253)
    occ = COST_TRANSLATION[1:253].astype(np.int64)
    for v in range(1, 99):
        band = costs[occ == v]
        lut[v] = int(round(float(band.mean()))) if band.size else min(252, 1 + (v - 1) * 251 // 97)
    lut[99] = 253
    lut[100:128] = 254
    lut[128:256] = 255
    return lut


_OCC_TO_COST = _occupancy_to_cost_lut()


def occupancy_to_cost(data: NDArray[Any]) -> NDArray[np.uint8]:
    """A ``/global_costmap`` OccupancyGrid's values (0..100, -1) -> costmap values (0..255) for
    :func:`studio.layers.costmap_rgba`."""
    out: NDArray[np.uint8] = _OCC_TO_COST[np.asarray(data).astype(np.int8).view(np.uint8)]
    return out


def master_uri() -> str:
    return os.environ.get("ROS_MASTER_URI") or DEFAULT_MASTER_URI


def read_node_params(rospy: Any) -> dict[str, Any]:
    """The four node namespaces from the parameter server (``/astar_global``, ...)."""
    out: dict[str, Any] = {}
    for node in NODES:
        value = rospy.get_param(f"/{node}", {})
        out[node] = dict(value) if isinstance(value, Mapping) else {}
    return out


def params_from_namespaces(
    namespaces: Mapping[str, Any], base: Params
) -> tuple[Params, list[str], float]:
    """``{node: {key: value}}`` from the server over ``base`` -> (params, rejected values,
    apf_local's force_scale)."""
    params, rejected = apply_overrides(base, overrides_from_namespaces(namespaces))
    local = namespaces.get("apf_local")
    scale = DEFAULT_FORCE_SCALE
    if isinstance(local, Mapping):
        try:
            s = float(local.get("force_scale", DEFAULT_FORCE_SCALE))
            if math.isfinite(s) and s > 0:
                scale = s
        except (TypeError, ValueError):
            pass
    return params, rejected, scale


class RateMeter:
    """Message rates (Hz over the last few seconds) and ages from the bridge's versions."""

    def __init__(self, window: float = RATE_WINDOW) -> None:
        self.window = window
        self._hist: deque[tuple[float, dict[str, int]]] = deque()
        self._last_change: dict[str, float] = {}
        self._last: dict[str, int] = {}

    def update(self, now: float, versions: Mapping[str, int]) -> None:
        for k, v in versions.items():
            if self._last.get(k) != v:
                self._last_change[k] = now
        self._last = dict(versions)
        self._hist.append((now, dict(versions)))
        while len(self._hist) > 2 and now - self._hist[1][0] >= self.window:
            self._hist.popleft()

    def rate(self, key: str) -> float:
        if len(self._hist) < 2:
            return 0.0
        (t0, v0), (t1, v1) = self._hist[0], self._hist[-1]
        if t1 - t0 <= 0:
            return 0.0
        return max(0, v1.get(key, 0) - v0.get(key, 0)) / (t1 - t0)

    def age(self, key: str, now: float) -> float | None:
        t = self._last_change.get(key)
        return None if t is None else now - t


def state_line(state: str, uri: str) -> tuple[str, str]:
    """(colour, text) of the connection state."""
    u = html.escape(uri)
    if state == "connected":
        return "#128a3a", f"connected to {u}"
    if state == "disconnected":
        return "#d0202a", f"DISCONNECTED - lost the ROS master at {u}, reconnecting..."
    if state == "connecting":
        return "#c77700", f"connecting to {u}..."
    if state == "stopped":
        return "#666666", "stopped"
    return "#c77700", f"waiting for a ROS master at {u}..."


def ros_status_markdown(
    *,
    state: str,
    uri: str,
    rates: Mapping[str, float],
    ages: Mapping[str, float | None],
    apf_status: str | None,
    sim_status: str | None,
    goal: tuple[float, float, float] | None,
    seeded: bool,
    messages: list[str],
) -> str:
    """The status panel (dynamic text HTML-escaped: viser's markdown renders raw HTML)."""
    e = html.escape
    colour, text = state_line(state, uri)
    lines = [
        f'<div style="font-size:1.1em;font-weight:bold;color:{colour}">&#9679; {text}</div>',
        "",
        "| topic | rate | last |",
        "|---|---|---|",
    ]
    for key in RATE_TOPICS:
        age = ages.get(key)
        last = "-" if age is None else f"{age:.1f} s ago"
        lines.append(f"| {e(key)} | {rates.get(key, 0.0):.1f} Hz | {last} |")
    live = [a for a in (ages.get("odom"), ages.get("scan")) if a is not None]
    if state == "connected" and not live:
        lines += ["", "*no /odom or /scan received yet: are the nodes running?*"]
    elif state == "connected" and min(live) > STALE_AFTER:
        lines += [
            "",
            "*no /odom or /scan for a while: are the nodes running on this master? (nodes "
            "started on a master that went away must be started again)*",
        ]
    lines += [
        "",
        f"**apf_local**: {e(apf_status or '-')}",
        "",
        f"**sim / robot**: {e(sim_status or '-')}",
    ]
    if goal is not None:
        lines += ["", f"**goal sent**: ({goal[0]:.2f}, {goal[1]:.2f}, {goal[2]:.2f} rad)"]
    if not seeded:
        lines += ["", "*parameters: defaults (not read from the parameter server yet)*"]
    if messages:
        lines += ["", "**messages**", ""]
        lines += [f"- {e(m)}" for m in messages[-4:]]
    return "\n".join(lines)


# ============================================================================================
# TF (optional: map -> odom and map -> sensor frame)


class _Tf:
    """A tf2 buffer and listener; :meth:`pose` is the latest ``source`` pose in ``target``."""

    def __init__(self) -> None:
        import rospy
        import tf2_ros

        self._rospy = rospy
        self._tf2 = tf2_ros
        self.buffer = tf2_ros.Buffer(cache_time=rospy.Duration(10.0))
        self.listener = tf2_ros.TransformListener(self.buffer)

    def restart(self) -> None:
        """Re-register the subscriptions (after the master came back)."""
        self.close()
        self.buffer.clear()
        self.listener = self._tf2.TransformListener(self.buffer)

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.listener.unregister()

    def pose(self, target: str, source: str) -> Pose2D | None:
        t, s = target.lstrip("/"), source.lstrip("/")
        if not s or t == s:
            return Pose2D(0.0, 0.0, 0.0)
        try:
            stamp = self._rospy.Time(0)
            if not self.buffer.can_transform(t, s, stamp):
                return None
            return pose_from_transform(self.buffer.lookup_transform_core(t, s, stamp))
        except Exception:  # any tf2 failure: no transform
            return None


# ============================================================================================
# scene


class RosScene(SceneNodes):
    """Scene handles of the ROS studio: the shared nodes, hidden until their topics arrive."""

    def __init__(self, server: viser.ViserServer) -> None:
        super().__init__(server, hidden=True)
        self._map_key: Any = None
        self._cost_key: Any = None
        self._radius = -1.0
        self._tol = -1.0

    def set_map(self, grid: OccupancyGrid) -> bool:
        """Show ``grid`` if it differs from the map shown; True if the geometry changed."""
        g = grid.geometry
        geom = (g.width, g.height, g.resolution, g.origin_x, g.origin_y)
        key = (geom, grid.data.tobytes())
        if key == self._map_key:
            return False
        old_geom = self._map_key[0] if self._map_key is not None else None
        k = L.upsample_factor(g.height, g.width)
        cx, cy, wm, hm = L.map_extent(g.width, g.height, g.resolution, g.origin_x, g.origin_y)
        with self.server.atomic():
            self.map_image.image = L.upsample(L.occupancy_rgb(grid.data), k)
            self.map_image.render_width = wm
            self.map_image.render_height = hm
            self.map_image.position = (cx, cy, Z_MAP)
            self.map_image.visible = True
            self.goal_gizmo.scale = float(np.clip(0.08 * max(wm, hm), 0.4, 6.0))
        self._map_key = key
        return geom != old_geom

    def set_costmap(self, grid: OccupancyGrid) -> bool:
        """Show a ``/global_costmap`` grid (0..100, -1) if it differs from the one shown."""
        g = grid.geometry
        key = ((g.width, g.height, g.resolution, g.origin_x, g.origin_y), grid.data.tobytes())
        if key == self._cost_key:
            return False
        k = L.upsample_factor(g.height, g.width)
        cx, cy, wm, hm = L.map_extent(g.width, g.height, g.resolution, g.origin_x, g.origin_y)
        rgba = L.costmap_rgba(occupancy_to_cost(grid.data))
        with self.server.atomic():
            self.costmap_image.image = L.upsample(rgba, k)
            self.costmap_image.render_width = wm
            self.costmap_image.render_height = hm
            self.costmap_image.position = (cx, cy, Z_COSTMAP)
        self._cost_key = key
        return True

    @property
    def has_costmap(self) -> bool:
        return self._cost_key is not None

    def set_robot(self, pose: Pose2D, radius: float) -> None:
        if radius != self._radius:
            self.robot.scale = radius
            self.footprint.points = L.circle_segments((0.0, 0.0), radius, Z_LASER)
            self._radius = radius
        self.robot.position = (pose.x, pose.y, 0.0)
        self.robot.wxyz = L.yaw_wxyz(pose.theta)
        self.footprint.position = (pose.x, pose.y, 0.0)
        self.robot.visible = True
        self.footprint.visible = True

    def set_goal(self, x: float, y: float, tolerance: float) -> None:
        if tolerance != self._tol:
            self.goal_tolerance.points = L.circle_segments((0.0, 0.0), tolerance, Z_LASER)
            self._tol = tolerance
        self.goal.position = (x, y, 0.02)
        self.goal_tolerance.position = (x, y, 0.0)
        self.goal.visible = True
        self.goal_tolerance.visible = True

    def move_gizmo(self, x: float, y: float) -> None:
        if math.isfinite(x) and math.isfinite(y):
            self.goal_gizmo.position = (x, y, 0.05)


# ============================================================================================
# parameter controls


@dataclass
class RosParamControl:
    info: ParamInfo
    handle: Any
    kind: str


def add_param_control(gui: Any, info: ParamInfo, value: Any) -> RosParamControl:
    """One control for a parameter (checkbox, dropdown, slider or number box)."""
    return RosParamControl(info, make_param_handle(gui, info, value), control_kind(info))


# ============================================================================================
# the studio


class RosStudio:
    """The studio on a live ROS graph.

    Args:
        host: bind address (loopback by default; anything else exposes the studio).
        port: TCP port (0 picks a free one; a busy port moves to the next free one).
        export_dir: if given, exports are also saved there.
        bridge: a started-or-not :class:`planner.ros1.bridge.RosBridge` (default: a new one;
            tests pass a stand-in with the same methods).
        topics: topic remappings for the default bridge.
        check_period: how often the default bridge checks the master (s).
        read_params: returns ``{node: {key: value}}`` from the parameter server (default:
            ``rospy.get_param`` of ``/astar_global``, ``/inflation_layer``, ``/apf_local``,
            ``/sim_robot``).
        use_tf: look up ``map`` -> odometry frame and ``map`` -> laser frame with tf2 (else
            odometry is drawn as if it were in the map frame).
    """

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        export_dir: Path | str | None = None,
        bridge: Any = None,
        topics: Mapping[str, str] | None = None,
        check_period: float = 1.0,
        read_params: Callable[[], Mapping[str, Any]] | None = None,
        use_tf: bool = True,
    ) -> None:
        self.host = str(host)
        self._requested_port = int(port)
        self.export_dir = Path(export_dir).expanduser().resolve() if export_dir else None
        self._own_bridge = bridge is None
        if bridge is None:
            from planner.ros1.bridge import RosBridge

            bridge = RosBridge(
                topics=topics, node_name="hybrid_planner_studio", check_period=check_period
            )
        self.bridge: Any = bridge
        self.master_uri = master_uri()
        self._read_params_fn = read_params
        self._use_tf = bool(use_tf)
        self._tf: _Tf | None = None
        self.server: viser.ViserServer | None = None
        self.scene: RosScene | None = None
        self.params: Params = default_params()
        self.params_seeded = False
        self.force_scale = DEFAULT_FORCE_SCALE
        self.param_controls: dict[str, RosParamControl] = {}
        self.messages: deque[str] = deque(maxlen=50)
        self.last_download: tuple[str, bytes] | None = None
        self.last_saved: Path | None = None
        self.goal: tuple[float, float, float] | None = None
        self.goals_sent = 0
        self.shown_path: NDArray[np.float64] = np.zeros((0, 2))
        self.robot_pose: Pose2D | None = None
        self.rates = RateMeter()
        self.state_history: list[str] = []
        self.frames = 0
        self._trajectory: list[tuple[float, float]] = []
        self._traj_drawn = -1
        self._last_odom_stamp = -math.inf
        self._versions: dict[str, int] = {}
        self._state = "idle"
        self._param_lock = threading.RLock()
        self._user_gen = 0
        self._quiet = QuietWrites()
        self._stop_evt = threading.Event()
        self._refresh_evt = threading.Event()
        self._threads: list[threading.Thread] = []
        self._connect_thread: threading.Thread | None = None
        self._bridge_started = False
        self._started = False
        self._stopped = False
        self._dragging = False
        self._camera_set = False
        self._last_status = 0.0
        self._alerts: dict[Any, Any] = {}  # client id -> "disconnected" notification
        self._status_md: Any = None
        self._toggles: dict[str, Any] = {}

    # ------------------------------------------------------------------ lifecycle

    @property
    def port(self) -> int:
        if self.server is None:
            return self._requested_port
        return int(self.server.get_port())

    @property
    def url(self) -> str:
        return server_url(self.host, self.port)

    @property
    def closing(self) -> bool:
        return self._stopped

    @property
    def state(self) -> str:
        """The bridge's connection state as the display last showed it."""
        return self._state

    def start(self) -> RosStudio:
        if self._started:
            raise RuntimeError("studio already started")
        self._started = True
        if self.export_dir is not None:
            self.export_dir.mkdir(parents=True, exist_ok=True)
        server = create_server(self.host, self._requested_port, label="Hybrid Planner Studio (ROS)")
        self.server = server
        try:
            cam = server.initial_camera
            cam.position = (0.0, 0.0, 12.0)
            cam.look_at = (0.0, 0.0, 0.0)
            cam.up = (0.0, 1.0, 0.0)
            cam.fov = math.radians(45.0)
            self.scene = RosScene(server)
            self._build_gui()
            self._wire_scene()

            @server.on_client_connect
            def _(client: viser.ClientHandle) -> None:
                if self._state == "disconnected":
                    self._alert(client)

            @server.on_client_disconnect
            def _(client: viser.ClientHandle) -> None:
                self._alerts.pop(client.client_id, None)

            self._connect_thread = threading.Thread(
                target=self._connect, name="studio-ros-connect", daemon=True
            )
            self._connect_thread.start()
            for target, name in (
                (self._render_loop, "studio-ros-render"),
                (self._param_loop, "studio-ros-params"),
            ):
                t = threading.Thread(target=target, name=name, daemon=True)
                t.start()
                self._threads.append(t)
        except BaseException:
            self.stop()
            raise
        return self

    def _connect(self) -> None:
        """Join the graph once a master answers.

        The master's port is polled here first, and ``rospy.init_node`` runs only once it
        accepts connections: inside ``init_node`` with no master, rospy keeps retrying its
        ``/rosout`` registration while holding its topic lock, and ``rospy.signal_shutdown``
        (our stop) then waits for that lock before it raises the shutdown flag the retry loop
        checks - a deadlock that left ``studio --ros`` hanging on SIGTERM.
        """
        while self._own_bridge and not self._stopped and not _master_reachable(self.master_uri):
            self._stop_evt.wait(0.5)
        if self._stopped:
            return
        host = self.master_uri.split("//", 1)[-1].split(":", 1)[0].split("/", 1)[0]
        if (
            self._own_bridge
            and host in ("127.0.0.1", "localhost")
            and not (os.environ.get("ROS_IP") or os.environ.get("ROS_HOSTNAME"))
        ):
            os.environ["ROS_IP"] = "127.0.0.1"  # a loopback master: stay on loopback
        try:
            self.bridge.start()
            self._bridge_started = True
            if self._use_tf and not self._stopped:
                self._tf = _Tf()
        except Exception as exc:
            if self._stopped:  # stop() interrupted rospy.init_node
                return
            log.exception("cannot join the ROS graph")
            self.messages.append(f"cannot join the ROS graph: {exc}")

    def stop(self) -> None:
        """Stop the loops (joined), the bridge, then the server. Idempotent."""
        if self._stopped:
            return
        self._stopped = True
        self._stop_evt.set()
        self._refresh_evt.set()
        for t in self._threads:
            if t is not threading.current_thread():
                t.join(5.0)
        ct = self._connect_thread
        if ct is not None and ct.is_alive() and "rospy" in sys.modules:
            # still waiting for a master inside rospy.init_node: let it give up
            with contextlib.suppress(Exception):
                sys.modules["rospy"].signal_shutdown("studio stopped")
            ct.join(3.0)
        if self._tf is not None:
            self._tf.close()
        if self._bridge_started:
            with contextlib.suppress(Exception):
                self.bridge.stop()
        if self.server is not None:
            stop_server(self.server)

    def __enter__(self) -> RosStudio:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ helpers

    def notify(self, client: Any, title: str, body: str, *, error: bool = False) -> None:
        """A notification to ``client`` (None: only the status panel's message list)."""
        self.messages.append(f"{title}: {body}")
        (log.warning if error else log.info)("%s: %s", title, body)
        if client is None:
            return
        try:
            client.add_notification(
                title,
                body,
                color="red" if error else "blue",
                auto_close_seconds=12.0 if error else 5.0,
                with_close_button=True,
            )
        except Exception:
            log.debug("notification to a closed client dropped")

    def _clients(self) -> list[Any]:
        if self.server is None:
            return []
        return list(self.server.get_clients().values())

    def _alert(self, client: Any) -> None:
        try:
            self._alerts[client.client_id] = client.add_notification(
                "ROS master lost",
                f"No ROS master answers at {self.master_uri}; reconnecting...",
                color="red",
                with_close_button=True,
                auto_close_seconds=None,
            )
        except Exception:
            log.debug("alert to a closed client dropped")

    # ------------------------------------------------------------------ GUI

    def _build_gui(self) -> None:
        assert self.server is not None
        gui = self.server.gui
        self._status_md = gui.add_markdown(self._status_text(time.monotonic()))
        tabs = gui.add_tab_group()
        with tabs.add_tab("Parameters", viser.Icon.ADJUSTMENTS):
            gui.add_markdown(
                "Changes are written to the nodes' private parameters "
                "(`/apf_local/...`, `/astar_global/...`, `/inflation_layer/...`); the nodes "
                "apply them within 0.5 s."
            )
            folders: dict[str, Any] = {}
            for info in iter_params():
                if info.section not in ROS_SECTIONS:
                    continue
                if info.section not in folders:
                    folders[info.section] = gui.add_folder(
                        SECTION_TITLES.get(info.section, info.section),
                        expand_by_default=info.section == "local_planner",
                    )
                with folders[info.section]:
                    ctl = add_param_control(gui, info, get_value(self.params, info.path))
                self.param_controls[info.path] = ctl
                ctl.handle.on_update(self._param_callback(info.path))
            reload_btn = gui.add_button(
                "Reload from the nodes",
                icon=viser.Icon.REFRESH,
                hint="read the parameter server again",
            )
        with tabs.add_tab("Goal", viser.Icon.TARGET):
            gui.add_markdown(
                "Click on the map or drag the gizmo to send a goal on "
                "`/move_base_simple/goal` (a drag sends when released)."
            )
            self.face_travel = gui.add_checkbox(
                "face travel direction",
                True,
                hint="goal heading = direction from the robot to the goal",
            )
            self.goal_yaw_deg = gui.add_slider(
                "goal yaw [deg]",
                min=-180.0,
                max=180.0,
                step=5.0,
                initial_value=0.0,
                hint="goal heading when 'face travel direction' is off",
            )
            clear_btn = gui.add_button("Clear trajectory", icon=viser.Icon.TRASH)
        with tabs.add_tab("View", viser.Icon.EYE):
            for attr, label in (
                ("costmap", "inflated costmap"),
                ("trajectory", "trajectory (from /odom)"),
                ("laser", "laser hits"),
                ("forces", "forces at robot"),
            ):
                h = gui.add_checkbox(label, True)
                self._toggles[attr] = h
                h.on_update(lambda _e: self._apply_visibility())
            with gui.add_folder("Legend", expand_by_default=False):
                gui.add_markdown(L.legend_markdown())
        with tabs.add_tab("Files", viser.Icon.FOLDER):
            ros1 = gui.add_button("Parameters (ROS 1 YAML)", icon=viser.Icon.DOWNLOAD)
            ros2 = gui.add_button("Parameters (ROS 2 YAML)", icon=viser.Icon.DOWNLOAD)
            note = (
                f"Exports are also saved in `{html.escape(str(self.export_dir))}`."
                if self.export_dir is not None
                else "Exports download in the browser."
            )
            gui.add_markdown(note)

        def on_reload(event: Any) -> None:
            if self.refresh_params():
                self.notify(event.client, "Parameters", "read from the parameter server")
            else:
                self.notify(
                    event.client,
                    "Parameters not read",
                    f"the parameter server does not answer (state {self._state})",
                    error=True,
                )

        reload_btn.on_click(on_reload)
        clear_btn.on_click(lambda _e: self.clear_trajectory())
        for button, layout in ((ros1, "ros1"), (ros2, "ros2")):

            def on_export(event: Any, layout: str = layout) -> None:
                self.export_params(layout, event.client)

            button.on_click(on_export)

    def _param_callback(self, path: str) -> Callable[[Any], None]:
        def cb(event: Any) -> None:
            if self._quiet.active or self.closing:
                return
            self.set_param(path, event.target.value, event.client)

        return cb

    def _apply_visibility(self) -> None:
        sc = self.scene
        if sc is None:
            return
        t = {k: bool(h.value) for k, h in self._toggles.items()}
        sc.costmap_image.visible = t["costmap"] and sc.has_costmap
        sc.trajectory.visible = t["trajectory"]
        sc.laser_hits.visible = t["laser"]
        sc.forces.visible = t["forces"] and self._versions.get("forces", 0) > 0
        sc.lookahead.visible = sc.forces.visible

    def _wire_scene(self) -> None:
        assert self.server is not None and self.scene is not None

        @self.scene.goal_gizmo.on_update
        def _(event: Any) -> None:
            p = event.target.position
            self.handle_gizmo(
                getattr(event, "phase", "update"), (float(p[0]), float(p[1])), event.client
            )

        @self.server.scene.on_click()
        def _(event: Any) -> None:
            self.handle_click_ray(event.ray_origin, event.ray_direction, event.client)

    def handle_gizmo(self, phase: str, xy: tuple[float, float], client: Any = None) -> bool:
        """A goal-gizmo drag event: only the release (``end``) sends a goal, so a drag does
        not flood the planner with goals. Returns True if a goal was sent."""
        if self.closing:
            return False
        if phase == "start":
            self._dragging = True
            return False
        if phase != "end":
            return False
        self._dragging = False
        return self.send_goal(xy, client)

    def handle_click_ray(self, origin: Any, direction: Any, client: Any = None) -> bool:
        """A click on the scene: the goal goes where the ray meets the ground, at once."""
        if self.closing:
            return False
        xy = L.ray_ground_intersection(origin, direction)
        return xy is not None and self.send_goal(xy, client)

    def _set_camera(self, grid: OccupancyGrid) -> None:
        assert self.server is not None
        g = grid.geometry
        cx, cy, wm, hm = L.map_extent(g.width, g.height, g.resolution, g.origin_x, g.origin_y)
        fov = math.radians(45.0)
        t = math.tan(0.5 * fov)
        aspect = 1.6
        h = max(1.1 * hm / (2.0 * t), 1.1 * wm / (2.0 * t * aspect * 0.68), 1.0)
        cxv = cx + 0.15 * (2.0 * h * t * aspect)
        pos, look = (cxv, cy, h), (cxv, cy, 0.0)
        cam = self.server.initial_camera
        cam.position = pos
        cam.look_at = look
        cam.up = (0.0, 1.0, 0.0)
        cam.fov = fov
        for client in self._clients():
            try:
                client.camera.position = pos
                client.camera.look_at = look
            except Exception:
                log.debug("camera update for a closed client dropped")

    # ------------------------------------------------------------------ goals

    def _goal_yaw(self, x: float, y: float) -> float:
        if self.face_travel.value:
            p = self.robot_pose
            if p is not None and math.hypot(x - p.x, y - p.y) > 1e-3:
                return math.atan2(y - p.y, x - p.x)
            return 0.0
        try:
            deg = float(self.goal_yaw_deg.value)
        except (TypeError, ValueError):
            deg = 0.0
        return math.radians(deg) if math.isfinite(deg) else 0.0

    def send_goal(
        self, xy: tuple[float, float], client: Any = None, yaw: float | None = None
    ) -> bool:
        """Publish a goal at ``xy`` (map frame) on ``/move_base_simple/goal``."""
        x, y = float(xy[0]), float(xy[1])
        ok = math.isfinite(x) and math.isfinite(y)
        grid = self._shown_map()
        if ok and grid is not None and not bool(grid.geometry.contains_world(np.array([x, y]))):
            self.notify(
                client, "Outside the map", f"({x:.2f}, {y:.2f}) is outside /map", error=True
            )
            self._gizmo_back()
            return False
        if not ok:
            self.notify(client, "Goal not sent", "the goal must be a finite position", error=True)
            self._gizmo_back()
            return False
        if self._state != "connected":
            self.notify(
                client,
                "Goal not sent",
                f"not connected to the ROS master at {self.master_uri} (state {self._state})",
                error=True,
            )
            self._gizmo_back()
            return False
        th = self._goal_yaw(x, y) if yaw is None else float(yaw)
        try:
            self.bridge.send_goal(x, y, th)
        except Exception as exc:
            self.notify(client, "Goal not sent", str(exc), error=True)
            self._gizmo_back()
            return False
        self.goal = (x, y, th)
        self.goals_sent += 1
        self.messages.append(f"goal sent: ({x:.2f}, {y:.2f}, {th:.2f} rad)")
        if self.scene is not None:
            self.scene.set_goal(x, y, float(self.params.local_planner.xy_goal_tolerance))
            self.scene.move_gizmo(x, y)
        return True

    def _gizmo_back(self) -> None:
        if self.scene is not None and self.goal is not None:
            self.scene.move_gizmo(self.goal[0], self.goal[1])

    def _shown_map(self) -> OccupancyGrid | None:
        m = self.bridge.latest().map
        return m if isinstance(m, OccupancyGrid) else None

    def clear_trajectory(self) -> None:
        self._trajectory = []
        self._traj_drawn = -1

    @property
    def trajectory(self) -> NDArray[np.float64]:
        return np.asarray(self._trajectory, dtype=np.float64).reshape(-1, 2)

    # ------------------------------------------------------------------ parameters

    def _read_params(self) -> Mapping[str, Any]:
        if self._read_params_fn is not None:
            return self._read_params_fn()
        import rospy

        return read_node_params(rospy)

    def refresh_params(self) -> bool:
        """Re-read the nodes' parameters from the server into the controls (unless a user
        change happened meanwhile). Returns False if the server did not answer."""
        if self._state != "connected" or self.closing:
            return False
        with self._param_lock:
            gen, base = self._user_gen, self.params
        try:
            ns = self._read_params()
        except Exception as exc:
            log.debug("parameter server read failed: %r", exc)
            return False
        new, rejected, scale = params_from_namespaces(ns, base)
        for r in rejected:
            log.info("server parameter %s", r)
        with self._param_lock:
            if gen != self._user_gen:
                return True  # a slider moved meanwhile: the next refresh reads it back
            changed = new != self.params
            self.params = new
            self.params_seeded = True
            self.force_scale = scale
            if changed:
                self._sync_controls()
        return True

    def _sync_controls(self) -> None:
        with self._quiet.writing():
            for path, ctl in self.param_controls.items():
                want = control_value(ctl.info, get_value(self.params, path))
                if ctl.handle.value != want:
                    ctl.handle.value = want

    def _revert(self, path: str) -> None:
        ctl = self.param_controls.get(path)
        if ctl is not None:
            self._quiet.set(ctl.handle, control_value(ctl.info, get_value(self.params, path)))

    def set_param(self, path: str, value: Any, client: Any = None) -> bool:
        """Validate one change against the whole tree the studio holds and write it to the
        node's private parameter; a rejected value notifies and puts the control back."""
        with self._param_lock:
            try:
                new = with_value(self.params, path, value)
            except ParameterError as exc:
                self._revert(path)
                self.notify(client, "Parameter rejected", str(exc), error=True)
                return False
            if self._state != "connected":
                self._revert(path)
                self.notify(
                    client,
                    "Parameter not set",
                    f"not connected to the ROS master at {self.master_uri} (state {self._state})",
                    error=True,
                )
                return False
            v = get_value(new, path)
            try:
                names = self.bridge.set_params({path: v})
            except Exception as exc:
                self._revert(path)
                self.notify(client, "Parameter not set", f"{path}: {exc}", error=True)
                return False
            self.params = new
            self._user_gen += 1
        self.messages.append(f"set {names.get(path, path)} = {v!r}")
        return True

    def export_params(self, layout: str = "ros1", client: Any = None) -> tuple[str, bytes]:
        """The parameters the studio holds (read from the nodes, plus the changes made here)
        as ROS 1 or ROS 2 YAML: downloaded by ``client`` and saved in ``export_dir``."""
        if layout not in ("ros1", "ros2"):
            raise ValueError(f"layout must be 'ros1' or 'ros2', got {layout!r}")
        src = "read from the ROS parameter server" if self.params_seeded else "defaults"
        header = (
            f"Hybrid Planner Studio (ROS): parameters {src} at {self.master_uri}\n"
            "plus the changes made in the studio"
        )
        with self._param_lock:
            params = self.params
        text = to_yaml(params, layout=layout, header=header)  # type: ignore[arg-type]
        name = F.sanitize_filename(f"ros_params_{layout}.yaml")
        data = text.encode("utf-8")
        self.last_download = (name, data)
        if client is not None:
            try:
                client.send_file_download(name, data, save_immediately=True)
            except Exception:
                log.debug("download to a closed client dropped")
        if self.export_dir is not None:
            try:
                self.last_saved = F.save_export(self.export_dir, name, data)
                self.notify(client, "Exported", f"saved {self.last_saved}")
            except (OSError, F.UploadError) as exc:
                self.notify(client, "Export not saved", str(exc), error=True)
        return name, data

    def _param_loop(self) -> None:
        while not self._stop_evt.is_set():
            self._refresh_evt.wait(PARAM_REFRESH_PERIOD)
            self._refresh_evt.clear()
            if self._stop_evt.is_set():
                return
            try:
                self.refresh_params()
            except Exception:
                log.exception("parameter refresh failed")

    # ------------------------------------------------------------------ render loop

    def _render_loop(self) -> None:
        period = 1.0 / RENDER_HZ
        while not self._stop_evt.is_set():
            t0 = time.monotonic()
            try:
                self._frame(t0)
            except Exception:
                log.exception("ROS studio frame failed")
            self.frames += 1
            self._stop_evt.wait(max(0.0, period - (time.monotonic() - t0)))

    def _changed(self, snap: Any, key: str) -> bool:
        v = snap.versions.get(key, 0)
        if v != self._versions.get(key, 0):
            self._versions[key] = v
            return True
        return False

    def _on_state(self, old: str, new: str) -> None:
        self.state_history.append(new)
        if new == "connected":
            if old == "disconnected":
                if self._tf is not None:
                    self._tf.restart()
                for n in list(self._alerts.values()):
                    with contextlib.suppress(Exception):
                        n.remove()
                self._alerts.clear()
                for c in self._clients():
                    self.notify(c, "ROS master back", f"reconnected to {self.master_uri}")
            self._refresh_evt.set()
        elif new == "disconnected":
            self.messages.append(f"lost the ROS master at {self.master_uri}")
            for c in self._clients():
                self._alert(c)

    def _frame(self, now: float) -> None:
        sc = self.scene
        if sc is None:
            return
        snap = self.bridge.latest()
        state = snap.state
        if state != self._state:
            old, self._state = self._state, state
            self._on_state(old, state)
        self.rates.update(now, snap.versions)
        assert self.server is not None
        with self.server.atomic():
            self._draw(sc, snap)
        if now - self._last_status >= STATUS_PERIOD:
            self._last_status = now
            if self._status_md is not None:
                self._status_md.content = self._status_text(now)

    def _draw(self, sc: RosScene, snap: Any) -> None:
        if self._changed(snap, "map") and snap.map is not None:
            if sc.set_map(snap.map) or not self._camera_set:
                self._set_camera(snap.map)
                self._camera_set = True
        if self._changed(snap, "costmap") and snap.costmap is not None:
            sc.set_costmap(snap.costmap.grid)
        if self._changed(snap, "path") and snap.path is not None:
            path = np.asarray(snap.path, dtype=np.float64).reshape(-1, 2)
            sc.path.points = L.polyline_segments(path, Z_PATH)
            self.shown_path = path.copy()
            if self.goal is None and path.shape[0] and not self._dragging:
                gx, gy = float(path[-1, 0]), float(path[-1, 1])
                sc.set_goal(gx, gy, float(self.params.local_planner.xy_goal_tolerance))
                sc.move_gizmo(gx, gy)
        radius = float(self.params.robot.robot_radius)
        if self._changed(snap, "odom") and snap.odom is not None:
            od = snap.odom
            frame = self.bridge.global_frame if hasattr(self.bridge, "global_frame") else "map"
            offset = self._tf.pose(frame, od.frame_id) if self._tf is not None else None
            pose = compose(offset, od.pose) if offset is not None else od.pose
            self.robot_pose = pose
            sc.set_robot(pose, radius)
            if od.stamp + 1.0 < self._last_odom_stamp:
                self.clear_trajectory()  # the clock went back: a new run
            self._last_odom_stamp = od.stamp
            tr = self._trajectory
            if not tr or math.hypot(pose.x - tr[-1][0], pose.y - tr[-1][1]) >= TRAJ_MIN_STEP:
                tr.append((pose.x, pose.y))
                if len(tr) > TRAJ_MAX_POINTS:
                    del tr[: len(tr) - TRAJ_MAX_POINTS]
        if len(self._trajectory) != self._traj_drawn:
            self._traj_drawn = len(self._trajectory)
            sc.trajectory.points = L.polyline_segments(
                L.decimate_polyline(self.trajectory, TRAJ_SHOWN_POINTS), Z_TRAJ
            )
        if self._changed(snap, "scan") and snap.scan is not None and self.robot_pose is not None:
            frame = self.bridge.global_frame if hasattr(self.bridge, "global_frame") else "map"
            sensor = self._tf.pose(frame, snap.scan.frame_id) if self._tf is not None else None
            hits, _beams = L.scan_layers(sensor or self.robot_pose, snap.scan, Z_LASER)
            sc.laser_hits.points = hits
        if self._changed(snap, "forces") and snap.forces is not None:
            f = snap.forces
            k = 1.0 / self.force_scale
            pts, _ = L.force_arrows(
                f.origin, k * f.attractive, k * f.repulsive, k * f.total, Z_FORCES
            )
            sc.forces.points = pts
            if f.lookahead is not None:
                sc.lookahead.position = (float(f.lookahead[0]), float(f.lookahead[1]), Z_LASER)
        self._apply_visibility()

    def _status_text(self, now: float) -> str:
        snap_state = self._state
        return ros_status_markdown(
            state=snap_state,
            uri=self.master_uri,
            rates={k: self.rates.rate(k) for k in RATE_TOPICS},
            ages={k: self.rates.age(k, now) for k in RATE_TOPICS},
            apf_status=self._latest_str("apf_status"),
            sim_status=self._latest_str("sim_status"),
            goal=self.goal,
            seeded=self.params_seeded,
            messages=list(self.messages),
        )

    def _latest_str(self, key: str) -> str | None:
        try:
            v = getattr(self.bridge.latest(), key)
        except Exception:
            return None
        return None if v is None else str(v)

    def status_text(self) -> str:
        """The status panel's current markdown."""
        return str(self._status_md.content) if self._status_md is not None else ""


# ============================================================================================
# command-line entry


def _master_reachable(master_uri: str, timeout: float = 1.0) -> bool:
    """True if something accepts TCP connections at the master URI's host and port."""
    try:
        url = urlsplit(master_uri)
        address = (url.hostname or "localhost", url.port or 11311)
        with socket.create_connection(address, timeout=timeout):
            return True
    except (OSError, ValueError):
        return False


def serve_ros(
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    export_dir: Path | str | None = None,
) -> int:
    """Run the ROS studio until Ctrl-C / SIGTERM. Returns 0, or 2 if it cannot start."""
    try:
        import rospy  # noqa: F401 - the bridge needs it; fail early with a clear message
    except ImportError as exc:
        print(
            f"error: studio --ros needs rospy ({exc}): run bash scripts/setup_ros.sh and use "
            ".venv-ros/bin/python",
            file=sys.stderr,
            flush=True,
        )
        return 2
    studio = RosStudio(host=host, port=port, export_dir=export_dir)

    def shutdown_rospy() -> None:
        rospy_mod = sys.modules.get("rospy")
        if rospy_mod is not None:
            with contextlib.suppress(Exception):
                rospy_mod.signal_shutdown("studio stopped")

    return run_until_signal(
        studio,
        host=host,
        banner=lambda: [
            f"Hybrid Planner Studio (ROS): {studio.url}",
            f"ROS master: {studio.master_uri}",
        ],
        on_stop=shutdown_rospy,
    )


__all__ = [
    "RosStudio",
    "RosScene",
    "RateMeter",
    "occupancy_to_cost",
    "params_from_namespaces",
    "ros_status_markdown",
    "serve_ros",
]

"""The studio's ROS mode: the same web app, fed by a live ROS 1 graph instead of a simulator.

``hybrid-planner studio --ros`` joins the graph at ``ROS_MASTER_URI`` through
:class:`planner.ros1.bridge.RosBridge` and draws what the nodes publish: ``/map``,
``/global_costmap`` (overlay, re-sent only when a new one differs), the obstacle layer
(``/global_costmap/obstacle_layer``, purple, live) and the world's obstacles the map lacks
(``/sim/world`` against ``/map``, teal), ``/global_path``, the trajectory accumulated from
``/odom``, the laser hits of ``/scan``, the force arrows of ``/apf/forces`` and the robot. A
click on the map or the end of a goal-gizmo drag publishes a goal on
``/move_base_simple/goal``; the robot-preset menu and the parameter controls (local planner,
global planner, costmap, recovery) write the nodes' parameters, so a real robot (or Gazebo, or
``sim_robot``) is tuned from the browser and the parameters exported as ROS 1 / ROS 2 YAML
once it drives well. The values the studio holds are read from the parameter server when it
connects (and every few seconds), so the export is what the nodes use.

Losing the master shows a red *disconnected - reconnecting* state (and a notification); the
bridge re-subscribes when a master answers again and the display follows the new data.

Must run in an interpreter that imports rospy (``.venv-ros/bin/python``; ``studio --ros``
re-executes itself there). Threads: the bridge's monitor and rospy's own; one render loop
(~20 Hz) that polls :meth:`RosBridge.latest` and updates existing scene handles; one thread
that re-reads the parameter server; viser's callback pool (callbacks validate, call the bridge
and return).

:class:`RosStudio` is a facade over :mod:`studio.ros` (one module per job) and the pieces it
shares with the simulator studio (:mod:`studio.server`, :mod:`studio.clients`,
:mod:`studio.param_controls`).

Example::

    studio = RosStudio(port=0).start()
    print(studio.url, studio.bridge.state)
    studio.stop()
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import viser
from numpy.typing import NDArray

from planner.config.params import Params
from planner.types import Pose2D
from studio.clients import CoreFacade
from studio.param_controls import ParamControl
from studio.ros.core import RosCore
from studio.ros.goals import RosGoals
from studio.ros.graph import Tf, master_reachable, occupancy_to_cost, params_from_namespaces
from studio.ros.panels import RosPanels
from studio.ros.params import RosParams
from studio.ros.scene import RosScene
from studio.ros.status import RateMeter, ros_status_markdown
from studio.ros.view import RosView
from studio.server import create_server, run_until_signal, stop_server

log = logging.getLogger(__name__)


class RosStudio(CoreFacade):
    """The studio on a live ROS graph.

    Args:
        host: bind address (loopback by default; anything else exposes the studio).
        port: TCP port, 0 to 65535 (0 picks a free one; a busy port is refused at
            :meth:`start` with an OSError, never replaced by another one).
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

    _core: RosCore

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
        own_bridge = bridge is None
        if bridge is None:
            from planner.ros1.bridge import RosBridge

            bridge = RosBridge(
                topics=topics, node_name="hybrid_planner_studio", check_period=check_period
            )
        self._core = core = RosCore(
            host=str(host),
            port=int(port),
            export_dir=Path(export_dir).expanduser().resolve() if export_dir else None,
            bridge=bridge,
            own_bridge=own_bridge,
        )
        self._use_tf = bool(use_tf)
        self._params = RosParams(core, read_params)
        self._view = RosView(core, self._params, self._on_state)
        self._goals = RosGoals(core, self._params)
        self._panels: RosPanels | None = None
        self.state_history: list[str] = []
        self._stop_evt = threading.Event()
        self._refresh_evt = threading.Event()
        self._threads: list[threading.Thread] = []
        self._connect_thread: threading.Thread | None = None
        self._bridge_started = False
        self._started = False
        self._alerts: dict[Any, Any] = {}  # client id -> "disconnected" notification

    # ------------------------------------------------------------------ state

    @property
    def bridge(self) -> Any:
        return self._core.bridge

    @property
    def master_uri(self) -> str:
        return self._core.master_uri

    @property
    def scene(self) -> RosScene | None:
        return self._core.scene

    @property
    def params(self) -> Params:
        """The parameters the studio holds (the nodes', plus the changes made here)."""
        return self._params.params

    @property
    def params_seeded(self) -> bool:
        """Whether :attr:`params` were read from the parameter server (else defaults)."""
        return self._params.seeded

    @property
    def force_scale(self) -> float:
        return self._params.force_scale

    @property
    def param_controls(self) -> dict[str, ParamControl]:
        return self._params.controls

    @property
    def goal(self) -> tuple[float, float, float] | None:
        """The last goal sent from the studio."""
        return self._core.goal

    @property
    def goals_sent(self) -> int:
        return self._goals.goals_sent

    @property
    def robot_pose(self) -> Pose2D | None:
        return self._core.robot_pose

    @property
    def shown_path(self) -> NDArray[np.float64]:
        return self._view.shown_path

    @property
    def trajectory(self) -> NDArray[np.float64]:
        return self._view.trajectory

    @property
    def rates(self) -> RateMeter:
        return self._view.rates

    @property
    def frames(self) -> int:
        return self._view.frames

    @property
    def face_travel(self) -> Any:
        """The Goal tab's "face travel direction" checkbox."""
        assert self._panels is not None, "studio not started"
        return self._panels.face_travel

    @property
    def goal_yaw_deg(self) -> Any:
        """The Goal tab's fixed goal yaw slider."""
        assert self._panels is not None, "studio not started"
        return self._panels.goal_yaw_deg

    @property
    def state(self) -> str:
        """The bridge's connection state as the display last showed it."""
        return self._core.state

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> RosStudio:
        if self._started:
            raise RuntimeError("studio already started")
        self._started = True
        core = self._core
        if core.export_dir is not None:
            core.export_dir.mkdir(parents=True, exist_ok=True)
        server = create_server(core.host, core.requested_port, label="Hybrid Planner Studio (ROS)")
        core.server = server
        try:
            cam = server.initial_camera
            cam.position = (0.0, 0.0, 12.0)
            cam.look_at = (0.0, 0.0, 0.0)
            cam.up = (0.0, 1.0, 0.0)
            cam.fov = math.radians(45.0)
            core.scene = scene = RosScene(server)
            self._panels = panels = RosPanels(
                server,
                self._params,
                status=self._view.status_text(time.monotonic()),
                export_dir=core.export_dir,
                on_toggle=self._view.apply_visibility,
                on_clear_trajectory=self._view.clear_trajectory,
            )
            self._view.panels = self._goals.panels = panels
            self._goals.wire(server, scene)

            @server.on_client_connect
            def _(client: viser.ClientHandle) -> None:
                if core.state == "disconnected":
                    self._alert(client)

            @server.on_client_disconnect
            def _(client: viser.ClientHandle) -> None:
                self._alerts.pop(client.client_id, None)

            self._connect_thread = threading.Thread(
                target=self._connect, name="studio-ros-connect", daemon=True
            )
            self._connect_thread.start()
            for target, name in (
                (lambda: self._view.loop(self._stop_evt), "studio-ros-render"),
                (lambda: self._params.loop(self._stop_evt, self._refresh_evt), "studio-ros-params"),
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
        core = self._core
        while core.own_bridge and not core.stopped and not master_reachable(core.master_uri):
            self._stop_evt.wait(0.5)
        if core.stopped:
            return
        host = core.master_uri.split("//", 1)[-1].split(":", 1)[0].split("/", 1)[0]
        if (
            core.own_bridge
            and host in ("127.0.0.1", "localhost")
            and not (os.environ.get("ROS_IP") or os.environ.get("ROS_HOSTNAME"))
        ):
            os.environ["ROS_IP"] = "127.0.0.1"  # a loopback master: stay on loopback
        try:
            core.bridge.start()
            self._bridge_started = True
            if self._use_tf and not core.stopped:
                core.tf = Tf()
        except Exception as exc:
            if core.stopped:  # stop() interrupted rospy.init_node
                return
            log.exception("cannot join the ROS graph")
            core.messages.append(f"cannot join the ROS graph: {exc}")

    def stop(self) -> None:
        """Stop the loops (joined), the bridge, then the server. Idempotent."""
        core = self._core
        if core.stopped:
            return
        core.stopped = True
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
        if core.tf is not None:
            core.tf.close()
        if self._bridge_started:
            with contextlib.suppress(Exception):
                core.bridge.stop()
        if core.server is not None:
            stop_server(core.server)

    def __enter__(self) -> RosStudio:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ connection state

    def notify(self, client: Any, title: str, body: str, *, error: bool = False) -> None:
        """A notification to ``client`` (None: only the status panel's message list)."""
        self._core.notify(client, title, body, error=error)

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

    def _on_state(self, old: str, new: str) -> None:
        """The bridge's connection state changed (render thread)."""
        core = self._core
        self.state_history.append(new)
        if new == "connected":
            if old == "disconnected":
                if core.tf is not None:
                    core.tf.restart()
                for n in list(self._alerts.values()):
                    with contextlib.suppress(Exception):
                        n.remove()
                self._alerts.clear()
                for c in core.clients():
                    self.notify(c, "ROS master back", f"reconnected to {self.master_uri}")
            self._refresh_evt.set()
        elif new == "disconnected":
            core.messages.append(f"lost the ROS master at {self.master_uri}")
            for c in core.clients():
                self._alert(c)

    def status_text(self) -> str:
        """The status panel's current markdown."""
        return str(self._panels.status.content) if self._panels is not None else ""

    # ------------------------------------------------------------ goals (studio.ros.goals)

    def handle_gizmo(self, phase: str, xy: tuple[float, float], client: Any = None) -> bool:
        """A goal-gizmo drag event: only the release (``end``) sends a goal."""
        return self._goals.handle_gizmo(phase, xy, client)

    def handle_click_ray(self, origin: Any, direction: Any, client: Any = None) -> bool:
        """A click on the scene: the goal goes where the ray meets the ground, at once."""
        return self._goals.handle_click_ray(origin, direction, client)

    def send_goal(
        self, xy: tuple[float, float], client: Any = None, yaw: float | None = None
    ) -> bool:
        """Publish a goal at ``xy`` (map frame) on ``/move_base_simple/goal``."""
        return self._goals.send_goal(xy, client, yaw)

    def clear_trajectory(self) -> None:
        self._view.clear_trajectory()

    # ------------------------------------------------------------ parameters (studio.ros.params)

    def refresh_params(self) -> bool:
        """Re-read the nodes' parameters from the server into the controls (unless a user
        change happened meanwhile). Returns False if the server did not answer."""
        return self._params.refresh()

    def set_param(self, path: str, value: Any, client: Any = None) -> bool:
        """Validate one change and write it to the node's private parameter."""
        return self._params.set_param(path, value, client)

    def set_robot(self, name: str, client: Any = None) -> bool:
        """Write robot preset ``name`` (the Parameters tab's robot menu) to the nodes."""
        return self._params.set_robot(name, client)

    @property
    def robot_menu(self) -> Any:
        """The Parameters tab's robot-preset dropdown."""
        return self._params.robot_menu

    def export_params(self, layout: str = "ros1", client: Any = None) -> tuple[str, bytes]:
        """The parameters the studio holds as ROS 1 or ROS 2 YAML (downloaded and saved)."""
        return self._params.export_params(layout, client)


# ============================================================================================
# command-line entry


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

"""The ROS studio's parameters: the values the nodes run with (read from the parameter server
when the studio connects and every few seconds), the live controls of the robot's three nodes,
the robot-preset menu (:mod:`planner.config.robot_presets`: one choice writes the preset's
footprint, limits and laser to the nodes at once), a change written to the node's private
parameter, and the ROS 1 / ROS 2 YAML export.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Mapping
from typing import Any

from planner.config.params import (
    Params,
    default_params,
    get_value,
    to_yaml,
    with_value,
    with_values,
)
from planner.config.robot_presets import (
    ROBOT_PRESETS,
    matching_robot_preset,
    robot_preset_values,
)
from planner.errors import ParameterError
from studio import clients
from studio import files as F
from studio.param_controls import (
    ParamControl,
    build_param_controls,
    show_param_value,
    sync_param_controls,
)
from studio.quiet import QuietWrites
from studio.ros.core import RosCore
from studio.ros.graph import (
    DEFAULT_FORCE_SCALE,
    ROS_NODES,
    params_from_namespaces,
    read_node_params,
)

log = logging.getLogger(__name__)

PARAM_REFRESH_PERIOD = 2.0
#: the robot menu's entry when the values match no preset (the simulator studio's name)
CUSTOM_ROBOT = "custom"


class RosParams:
    """The parameters of one ROS studio. ``params``, ``seeded`` and ``force_scale`` change
    under ``lock``; a user's change bumps a counter so a refresh running meanwhile does not
    put the old value back."""

    def __init__(
        self, core: RosCore, read_params: Callable[[], Mapping[str, Any]] | None = None
    ) -> None:
        self.core = core
        self._read_fn = read_params
        self.params: Params = default_params()
        self.seeded = False
        self.force_scale = DEFAULT_FORCE_SCALE
        self.controls: dict[str, ParamControl] = {}
        self.quiet = QuietWrites()
        self.lock = threading.RLock()
        self._user_gen = 0
        self.robot_menu: Any = None

    def build_controls(self, gui: Any) -> None:
        """The robot menu and the parameter folders of the live sections (in the current GUI
        container)."""
        self.robot_menu = gui.add_dropdown(
            "robot",
            (*ROBOT_PRESETS, CUSTOM_ROBOT),
            initial_value=self.robot_shown(),
            hint="robot preset, written to the nodes: footprint, limits, laser and its mount "
            + "; ".join(f"{p.name}: {p.description}" for p in ROBOT_PRESETS.values())
            + f" ({CUSTOM_ROBOT}: the values differ from every preset)",
        )

        @self.robot_menu.on_update
        def _(event: Any) -> None:
            name = event.target.value
            if self.quiet.active or name not in ROBOT_PRESETS or self.core.closing:
                return
            self.set_robot(name, event.client)

        self.controls = build_param_controls(
            gui, self.params, self._on_change, quiet=self.quiet, nodes=ROS_NODES
        )

    def robot_shown(self) -> str:
        """The robot menu's entry for the values held: a preset's name or ``custom``."""
        return matching_robot_preset(self.params) or CUSTOM_ROBOT

    def _sync_robot_menu(self) -> None:
        if self.robot_menu is not None and self.robot_menu.value != self.robot_shown():
            self.quiet.set(self.robot_menu, self.robot_shown())

    def _on_change(self, path: str, value: Any, client: Any) -> None:
        if self.core.closing:
            return
        self.set_param(path, value, client)

    # ------------------------------------------------------------------ the parameter server

    def _read(self) -> Mapping[str, Any]:
        if self._read_fn is not None:
            return self._read_fn()
        import rospy

        return read_node_params(rospy)

    def refresh(self) -> bool:
        """Re-read the nodes' parameters from the server into the controls (unless a user
        change happened meanwhile). Returns False if the server did not answer."""
        if self.core.state != "connected" or self.core.closing:
            return False
        with self.lock:
            gen, base = self._user_gen, self.params
        try:
            ns = self._read()
        except Exception as exc:
            log.debug("parameter server read failed: %r", exc)
            return False
        new, rejected, scale = params_from_namespaces(ns, base)
        for r in rejected:
            log.info("server parameter %s", r)
        with self.lock:
            if gen != self._user_gen:
                return True  # a slider moved meanwhile: the next refresh reads it back
            changed = new != self.params
            self.params = new
            self.seeded = True
            self.force_scale = scale
            if changed:
                sync_param_controls(self.controls, self.params, self.quiet)
                self._sync_robot_menu()
        return True

    def reload(self, client: Any = None) -> bool:
        """The "Reload from the nodes" button: :meth:`refresh`, and say how it went."""
        if self.refresh():
            self.core.notify(client, "Parameters", "read from the parameter server")
            return True
        self.core.notify(
            client,
            "Parameters not read",
            f"the parameter server does not answer (state {self.core.state})",
            error=True,
        )
        return False

    def loop(self, stop: threading.Event, wake: threading.Event) -> None:
        """Refresh every :data:`PARAM_REFRESH_PERIOD` seconds (or when ``wake`` is set) until
        ``stop`` is set."""
        while not stop.is_set():
            wake.wait(PARAM_REFRESH_PERIOD)
            wake.clear()
            if stop.is_set():
                return
            try:
                self.refresh()
            except Exception:
                log.exception("parameter refresh failed")

    # ------------------------------------------------------------------ changes and export

    def _revert(self, path: str) -> None:
        ctl = self.controls.get(path)
        if ctl is not None:
            show_param_value(ctl, get_value(self.params, path), self.quiet)

    def set_param(self, path: str, value: Any, client: Any = None) -> bool:
        """Validate one change against the whole tree the studio holds and write it to the
        node's private parameter; a rejected value notifies and puts the control back."""
        core = self.core
        with self.lock:
            try:
                new = with_value(self.params, path, value)
            except ParameterError as exc:
                self._revert(path)
                core.notify(client, "Parameter rejected", str(exc), error=True)
                return False
            if core.state != "connected":
                self._revert(path)
                core.notify(client, "Parameter not set", core.not_connected(), error=True)
                return False
            v = get_value(new, path)
            try:
                names = core.bridge.set_params({path: v})
            except Exception as exc:
                self._revert(path)
                core.notify(client, "Parameter not set", f"{path}: {exc}", error=True)
                return False
            self.params = new
            self._user_gen += 1
            self._sync_robot_menu()
        core.messages.append(f"set {names.get(path, path)} = {v!r}")
        return True

    def set_robot(self, name: str, client: Any = None) -> bool:
        """Write robot preset ``name`` (footprint, limits, laser and mount) to the nodes in
        one call of the bridge; refused as a whole (menu back to what is in force) if the
        tree or a node refuses a value."""
        core = self.core
        with self.lock:
            try:
                new = with_values(self.params, robot_preset_values(name))
            except ParameterError as exc:
                self._sync_robot_menu()
                core.notify(client, "Robot preset rejected", str(exc), error=True)
                return False
            if core.state != "connected":
                self._sync_robot_menu()
                core.notify(client, "Robot preset not set", core.not_connected(), error=True)
                return False
            values = {path: get_value(new, path) for path in robot_preset_values(name)}
            try:
                core.bridge.set_params(values)
            except Exception as exc:
                # the bridge writes node after node: put back what an earlier node took
                back = {path: get_value(self.params, path) for path in values}
                try:
                    core.bridge.set_params(back)
                    undone = "; the nodes keep their previous values"
                except Exception as exc2:
                    undone = f"; restoring the previous values failed too ({exc2}): press Refresh"
                self._sync_robot_menu()
                core.notify(client, "Robot preset not set", f"{name}: {exc}{undone}", error=True)
                return False
            self.params = new
            self._user_gen += 1
            sync_param_controls(self.controls, self.params, self.quiet)
            self._sync_robot_menu()
        core.messages.append(f"robot preset {name}: {len(values)} parameters set")
        return True

    def export_params(self, layout: str = "ros1", client: Any = None) -> tuple[str, bytes]:
        """The parameters the studio holds (read from the nodes, plus the changes made here)
        as ROS 1 or ROS 2 YAML: downloaded by ``client`` and saved in ``export_dir``."""
        if layout not in ("ros1", "ros2"):
            raise ValueError(f"layout must be 'ros1' or 'ros2', got {layout!r}")
        core = self.core
        src = "read from the ROS parameter server" if self.seeded else "defaults"
        header = (
            f"Hybrid Planner Studio (ROS): parameters {src} at {core.master_uri}\n"
            "plus the changes made in the studio"
        )
        with self.lock:
            params = self.params
        text = to_yaml(params, layout=layout, header=header)  # type: ignore[arg-type]
        name = F.sanitize_filename(f"ros_params_{layout}.yaml")
        data = text.encode("utf-8")
        core.last_download = (name, data)
        clients.send_download(client, name, data)
        if core.export_dir is not None:
            saved = clients.save_export(core.notifier, client, core.export_dir, name, data)
            if saved is not None:
                core.last_saved = saved
        return name, data

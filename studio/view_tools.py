"""The tools RViz / Foxglove users reach for, on top of the client script
(:mod:`studio.client_js`): keyboard shortcuts, follow-robot and centre-on-robot, a metric
grid, the map information behind the cursor readout, minimum marker sizes, and the answer to a
number box holding text that is not a number (a message and the value in force put back).

A small thread (5 Hz) keeps the map information current (the costmap changes on parameter
changes and map switches) and moves the cameras of the clients that follow the robot.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
import viser

from planner.world.grid import GridGeometry
from studio.client_js import ClientBridge, map_info
from studio.core import StudioCore
from studio.param_controls import control_value, force_show
from studio.param_history import ALL, ParamHistory, groups

log = logging.getLogger(__name__)

TICK = 0.2  # s
Z_GRID = 0.006


class ToolActions(Protocol):
    """What the shortcuts call (the studio facade)."""

    def play(self) -> object: ...

    def pause(self) -> object: ...

    def step(self) -> object: ...

    def reset(self, client: Any = None) -> object: ...

    def shown_value(self, path: str) -> Any: ...

    def runner_rtf(self) -> float: ...


def nice_grid_step(extent: float) -> float:
    """A 1-2-5 grid cell size [m] giving roughly 10 to 25 lines over ``extent`` metres."""
    target = max(extent, 1e-3) / 15.0
    p = 10.0 ** math.floor(math.log10(target))
    for k in (1.0, 2.0, 5.0, 10.0):
        if k * p >= target:
            return k * p
    return 10.0 * p


class ViewTools:
    """Keyboard shortcuts, number-box answers, follow / centre, grid and map information for
    one simulator studio (built after the panels; see the module docstring)."""

    def __init__(
        self,
        core: StudioCore,
        actions: ToolActions,
        *,
        undo: Callable[[Any], object] | None = None,
        redo: Callable[[Any], object] | None = None,
    ) -> None:
        self.core = core
        self.actions = actions
        self._undo = undo
        self._redo = redo
        self.following: set[int] = set()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._map_key: object = None
        self._cost_key: object = None
        self._cost_slot: Any = None
        self._grid_geometry: GridGeometry | None = None
        self.bridge: ClientBridge | None = None
        self.grid: Any = None

    # ------------------------------------------------------------------ building

    def build(self, server: viser.ViserServer, view_tab: Any) -> None:
        """The client script's elements and the View tab's navigation aids."""
        gui = server.gui
        self.bridge = bridge = ClientBridge(gui)
        bridge.on("key", self._on_key)
        bridge.on("invalid_number", self._on_invalid_number)
        with view_tab, gui.add_folder("Navigation aids", order=-1.0):
            self.grid_toggle = gui.add_checkbox(
                "metric grid", True, hint="grid lines every 1, 2 or 5 x 10^k m (see the status)"
            )
            self.follow = gui.add_checkbox(
                "follow robot", False, hint="keep the robot in the centre of this view (key f)"
            )
            self.centre = gui.add_button(
                "Centre on robot", icon=viser.Icon.FOCUS_CENTERED, hint="key c"
            )
            self.help = gui.add_markdown(
                "Press **?** over the map for the keys (space play/pause, s step, r reset, "
                "f follow, c centre, m measure, z/y undo/redo). The box at the bottom left of "
                "the map shows x, y [m], cell and cost under the cursor; the bar at the bottom "
                "right is the scale."
            )
        self.grid_toggle.on_update(lambda e: self._show_grid(bool(e.target.value)))

        @self.follow.on_update
        def _(event: Any) -> None:
            self.set_follow(event.client, bool(event.target.value))

        self.centre.on_click(lambda e: self.centre_on_robot(e.client))
        self._thread = threading.Thread(target=self._loop, name="studio-tools", daemon=True)
        self._thread.start()

    def build_history(self, params_tab: Any, history: ParamHistory) -> None:
        """Undo / redo and reset to defaults, at the top of the Parameters tab."""
        server = self.core.server
        assert server is not None
        gui = server.gui
        with params_tab, gui.add_folder("History and defaults", order=-1.0):
            undo = gui.add_button("Undo", icon=viser.Icon.ARROW_BACK_UP, hint="key z")
            redo = gui.add_button("Redo", icon=viser.Icon.ARROW_FORWARD_UP, hint="key y")
            group = gui.add_dropdown(
                "reset group", groups(), initial_value=ALL, hint="a YAML node, or every parameter"
            )
            reset = gui.add_button(
                "Reset to defaults",
                icon=viser.Icon.RESTORE,
                hint="the parameter tree's defaults for the chosen group (undoable)",
            )
            summary = gui.add_markdown(history.summary())

        @undo.on_click
        def _(e: Any) -> None:
            history.undo(e.client)

        @redo.on_click
        def _(e: Any) -> None:
            history.redo(e.client)

        @reset.on_click
        def _(e: Any) -> None:
            history.reset(str(group.value), e.client)

        def changed() -> None:
            summary.content = history.summary()

        history.on_change = changed
        self.history_controls = {"undo": undo, "redo": redo, "group": group, "reset": reset}

    def stop(self) -> None:
        self._stop.set()
        t = self._thread
        if t is not None and t is not threading.current_thread():
            t.join(2.0)

    # ------------------------------------------------------------------ shortcuts

    def _on_key(self, client: Any, msg: dict[str, Any]) -> None:
        key = msg.get("key")
        a = self.actions
        runner = self.core.runner
        if key == "space" and runner is not None:
            if runner.paused:
                a.play()
            else:
                a.pause()
        elif key == "s":
            a.step()
        elif key == "r":
            a.reset(client)
        elif key == "f":
            on = client is None or client.client_id not in self.following
            self.set_follow(client, on)
        elif key == "c":
            self.centre_on_robot(client)
        elif key == "z" and self._undo is not None:
            self._undo(client)
        elif key == "y" and self._redo is not None:
            self._redo(client)

    # ------------------------------------------------------------------ number boxes

    def _control_for_uuid(self, uuid: str) -> tuple[str, Any, Callable[[], Any]] | None:
        """(label, handle, value in force) of the control whose uuid is ``uuid``."""
        panels = self.core.panels
        if panels is None:
            return None
        for path, ctl in panels.params.items():
            if ctl.handle._impl.uuid == uuid:  # internal (viser 1.1)
                return (
                    path,
                    ctl.handle,
                    lambda p=path, c=ctl: control_value(c.info, self.actions.shown_value(p)),
                )
        if panels.speed._impl.uuid == uuid:
            return ("speed", panels.speed, lambda: float(self.actions.runner_rtf()))
        for name in ("tune_step", "tune_repeats"):
            h = getattr(panels, name, None)
            if h is not None and h._impl.uuid == uuid:
                return (h.label, h, lambda h=h: h.value)
        return self._other_number_box(uuid)

    def _other_number_box(self, uuid: str) -> tuple[str, Any, Callable[[], Any]] | None:
        """Any other number box or slider of the GUI (the timeline, the brush radius, the
        Auto-tune boxes, ...): its label and the value it holds (viser never applies text)."""
        server = self.core.server
        handles = getattr(getattr(server, "gui", None), "_gui_input_handle_from_uuid", {})
        h = handles.get(uuid)  # internal (viser 1.1)
        if not isinstance(h, viser.GuiNumberHandle | viser.GuiSliderHandle):
            return None
        return (str(h.label), h, lambda h=h: h.value)

    def _on_invalid_number(self, client: Any, msg: dict[str, Any]) -> None:
        ids = msg.get("ids")
        found = None
        for uid in ids if isinstance(ids, list) else []:
            found = self._control_for_uuid(str(uid))
            if found is not None:
                break
        text = str(msg.get("text", ""))[:60]
        if found is None:
            return
        name, handle, value = found
        v = value()
        shown = f"{v:g}" if isinstance(v, float) else str(v)
        what = "an empty box (or text)" if not text.strip() else f"{text!r}"
        self.core.notify(
            client,
            "Not a number",
            f"{name}: {what} is not a number; it stays {shown}",
            error=True,
        )
        force_show(handle, v)
        if self.bridge is not None:  # the box itself shows the value in force again
            self.bridge.reply(client, {"seq": msg.get("seq"), "restore": shown})

    # ------------------------------------------------------------------ camera

    def _robot_xy(self) -> tuple[float, float] | None:
        runner = self.core.runner
        if runner is None:
            return None
        p = runner.latest().pose
        return float(p.x), float(p.y)

    @staticmethod
    def _move_camera(client: Any, xy: tuple[float, float]) -> None:
        cam = client.camera
        pos = np.asarray(cam.position, dtype=np.float64)
        look = np.asarray(cam.look_at, dtype=np.float64)
        offset = pos - look
        if not np.all(np.isfinite(offset)) or np.linalg.norm(offset) < 1e-6:
            offset = np.array([0.0, 0.0, 10.0])
        target = np.array([xy[0], xy[1], 0.0])
        with client.atomic():
            cam.position = tuple(target + offset)
            cam.look_at = tuple(target)

    def centre_on_robot(self, client: Any) -> None:
        """Move ``client``'s view (every client's if None) so the robot is in the centre,
        keeping its height and tilt."""
        xy = self._robot_xy()
        server = self.core.server
        if xy is None or server is None:
            return
        targets = [client] if client is not None else list(server.get_clients().values())
        for c in targets:
            try:
                self._move_camera(c, xy)
            except Exception:  # the client may be gone
                log.debug("camera move to a closed client dropped")

    def set_follow(self, client: Any, on: bool) -> None:
        if client is None:
            server = self.core.server
            ids = list(server.get_clients()) if server is not None else []
        else:
            ids = [client.client_id]
        for cid in ids:
            if on:
                self.following.add(cid)
            else:
                self.following.discard(cid)
        panels = self.core.panels
        if panels is not None and bool(self.follow.value) != on:
            panels.quiet.set(self.follow, on)
        if on:
            self.centre_on_robot(client)

    # ------------------------------------------------------------------ grid and map info

    def _show_grid(self, on: bool) -> None:
        if self.grid is not None:
            self.grid.visible = on

    def _update_grid(self, geometry: GridGeometry) -> None:
        server = self.core.server
        if server is None:
            return
        wm, hm = geometry.size_m
        step = nice_grid_step(max(wm, hm))
        # whole cells that cover the map, aligned to multiples of the step
        x0 = math.floor(geometry.origin_x / step) * step
        y0 = math.floor(geometry.origin_y / step) * step
        x1 = math.ceil((geometry.origin_x + wm) / step) * step
        y1 = math.ceil((geometry.origin_y + hm) / step) * step
        if self.grid is not None:
            self.grid.remove()
        self.grid = server.scene.add_grid(
            "/tools/grid",
            width=x1 - x0,
            height=y1 - y0,
            cell_size=step,
            section_size=step * 5,
            cell_color=(150, 160, 185),
            section_color=(90, 100, 140),
            cell_thickness=1.0,
            section_thickness=1.4,
            plane="xy",
            position=((x0 + x1) / 2, (y0 + y1) / 2, Z_GRID),
            infinite_grid=False,
            shadow_opacity=0.0,
            fade_distance=1e6,
            visible=bool(self.grid_toggle.value),
        )
        self.grid_step = step

    def _marker_sizes(self) -> dict[str, float]:
        runner = self.core.runner
        r = float(runner.params.robot.robot_radius) if runner is not None else 0.2
        return {"/robot": r, "/footprint": r, "/goal": 0.07, "/start": 0.09, "/lookahead": 0.035}

    def _refresh_map_info(self) -> None:
        core = self.core
        runner, scene, bridge = core.runner, core.scene, self.bridge
        if runner is None or scene is None or bridge is None:
            return
        geometry = core.scenario.map.grid.geometry
        if geometry is not self._grid_geometry:
            self._grid_geometry = geometry
            self._update_grid(geometry)
            bridge.set_map_info(map_info(geometry, None))
            self._cost_key = None
        sizes = self._marker_sizes()
        if bridge.config().get("marker_radius") != sizes:
            bridge.set_config(marker_radius=sizes)
        key = scene.costmap_key()
        if key is None or key == self._cost_key:
            return
        fut = self._cost_slot
        if fut is None:
            self._cost_slot = runner.call(lambda s: s.costmap.cost.copy())
            return
        if not fut.done():
            return
        self._cost_slot = None
        if fut.cancelled() or fut.exception() is not None:
            return
        cost = fut.result()
        if cost.shape == (geometry.height, geometry.width):
            bridge.set_map_info(map_info(geometry, cost, key))
            self._cost_key = key

    def _loop(self) -> None:
        while not self._stop.wait(TICK):
            try:
                self._refresh_map_info()
                if self.following:
                    server = self.core.server
                    xy = self._robot_xy()
                    if server is None or xy is None:
                        continue
                    clients = server.get_clients()
                    for cid in list(self.following):
                        c = clients.get(cid)
                        if c is None:
                            self.following.discard(cid)
                            continue
                        self._move_camera(c, xy)
            except Exception:
                log.exception("studio tools tick failed")

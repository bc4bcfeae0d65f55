"""The GUI of the simulator studio: run controls (with bag recording), the parameter folders
(:mod:`studio.param_controls`), the Tune tab (small sweeps around the current parameters),
files, view toggles, status and plots.

Every control only calls a method of its :class:`PanelActions` (the studio, which posts a
command to the simulation thread); the panels never import the studio. Controls are shared by
all tabs/clients; :meth:`Panels.sync_params` writes the parameters in force back into every
control. Writes made by the studio itself run with a per-thread "quiet" flag
(:class:`studio.quiet.QuietWrites`) so they do not re-enter the callbacks (no feedback loops),
while a browser's change arriving on another thread is still handled.
"""

from __future__ import annotations

import html
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import viser
import viser.uplot

from planner.config.params import Params, param_info
from planner.config.robot_presets import ROBOT_PRESETS, matching_robot_preset, robot_preset_values
from planner.world.maps.semantics import DEFAULT_SEMANTICS, SEMANTICS
from studio import layers as L
from studio.param_controls import (
    COMMIT_DELAY,
    ECHO_DELAY,
    ParamControl,
    Scheduler,
    build_param_controls,
    force_show,
    param_hint,
    show_param_value,
    sync_param_controls,
)
from studio.quiet import QuietWrites
from studio.scene import ViewOptions
from studio.session_panel import SessionActions, SessionPanel
from studio.tune_panel import TuneChoices

CLICK_MODES = ("goal", "start", "obstacle", "unmapped box", "unmapped disc")
#: Bag formats of the Record button: label -> BagRecorder storage.
BAG_FORMATS: dict[str, str] = {
    "ROS 2 (mcap)": "mcap",
    "ROS 2 (sqlite3)": "sqlite3",
    "ROS 1 (.bag)": "ros1",
}
#: Parameters the Tune tab can sweep, and the ones ticked by default.
TUNE_PARAMS = (
    "apf_local.att_gain",
    "apf_local.rep_gain",
    "apf_local.rho0",
    "apf_local.lookahead",
    "astar_global.weight",
)
TUNE_DEFAULT = ("apf_local.att_gain", "apf_local.rep_gain")
TUNE_STEP_MIN, TUNE_STEP_MAX, TUNE_STEP_STEP, TUNE_STEP_DEFAULT = 0.05, 0.5, 0.05, 0.2
TUNE_REPEATS_MAX = 5
TUNE_TABLE_ROWS = 10
SPEED_MIN, SPEED_MAX, SPEED_STEP = 0.5, 20.0, 0.5


def _calls(fn: Callable[[Any], object]) -> Callable[[Any], None]:
    """A GUI callback that runs ``fn(event)`` and returns None (viser treats a returned
    coroutine specially)."""

    def cb(event: Any) -> None:
        fn(event)

    return cb


#: The robot menu's entry when the parameters match no preset.
CUSTOM_ROBOT = "custom"


class PanelActions(SessionActions, Protocol):
    """What the panels' controls call: the simulator studio (:class:`studio.app.Studio`)
    implements it. Methods that post a command return its future (or None if refused); the
    panels ignore what they return."""

    @property
    def real_time_factor(self) -> float: ...

    @property
    def max_upload_bytes(self) -> int: ...

    @property
    def export_dir(self) -> Path | None: ...

    @property
    def view(self) -> ViewOptions: ...

    def notify(self, client: Any, title: str, body: str, *, error: bool = False) -> None: ...

    # run tab
    def play(self) -> object: ...

    def pause(self) -> object: ...

    def step(self) -> object: ...

    def reset(self, client: Any = None) -> object: ...

    def set_speed(self, value: Any, client: Any = None) -> bool: ...

    def runner_rtf(self) -> float: ...

    def clear_obstacles(self, client: Any = None) -> object: ...

    def toggle_recording(self, fmt: str, client: Any = None) -> object: ...

    # parameters tab
    def current_params(self) -> Params: ...

    def set_param(self, path: str, value: Any, client: Any = None) -> object: ...

    def set_values(self, values: Mapping[str, Any], client: Any = None) -> object: ...

    def shown_value(self, path: str) -> Any: ...

    # tune tab
    def start_sweep(
        self,
        names: Sequence[str],
        rel_step: Any = 0.2,
        repeats: Any = 2,
        client: Any = None,
        rank_by: Sequence[str] | None = None,
    ) -> object: ...

    def cancel_sweep(self, client: Any = None) -> object: ...

    def apply_best(self, client: Any = None) -> object: ...

    # files tab
    def entry_labels(self) -> tuple[str, ...]: ...

    def current_entry_label(self) -> str: ...

    def load_entry(self, label: str, client: Any = None) -> bool: ...

    def upload_map(
        self, name: str, content: bytes, client: Any = None, *, map_semantics: str | None = None
    ) -> bool: ...

    def import_params(self, name: str, content: bytes, client: Any = None) -> object: ...

    def export_params(self, layout: str = "ros1", client: Any = None) -> object: ...

    def export_scenario(self, client: Any = None) -> object: ...

    # view tab
    def set_view(self, attr: str, value: bool) -> None: ...


class Panels:
    """Builds the GUI on ``server`` and wires its controls to ``actions``."""

    def __init__(self, server: viser.ViserServer, actions: PanelActions) -> None:
        self.actions = actions
        self.server = server
        #: Control writes the studio makes itself (callbacks ignore them).
        self.quiet = QuietWrites()
        self.params: dict[str, ParamControl] = {}
        self._commits = Scheduler()
        #: the click mode an armed Add obstacle returns to
        self.mode_before_obstacle: str | None = None
        gui = self.server.gui
        self.tabs = gui.add_tab_group()
        self._build_run(self.tabs.add_tab("Run", viser.Icon.PLAYER_PLAY))
        self.params_tab = self.tabs.add_tab("Parameters", viser.Icon.ADJUSTMENTS)
        self._build_params(self.params_tab)
        self.tune_tab = self.tabs.add_tab("Tune", viser.Icon.CHART_DOTS)
        self._build_tune(self.tune_tab)
        self._build_files(self.tabs.add_tab("Files", viser.Icon.FOLDER))
        self.view_tab = self.tabs.add_tab("View", viser.Icon.EYE)
        self._build_view(self.view_tab)

    # ------------------------------------------------------------------ run tab

    def _build_run(self, tab: Any) -> None:
        gui = self.server.gui
        st = self.actions
        with tab:
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, color="green")
            self.pause = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.step = gui.add_button("Step", icon=viser.Icon.PLAYER_TRACK_NEXT, hint="one dt")
            self.reset = gui.add_button("Reset", icon=viser.Icon.REFRESH)
            self.speed = gui.add_slider(
                "speed [x real time]",
                min=SPEED_MIN,
                max=SPEED_MAX,
                step=SPEED_STEP,
                initial_value=float(min(max(st.real_time_factor, SPEED_MIN), SPEED_MAX)),
                hint="simulated seconds per wall second",
            )
            self.click_mode = gui.add_dropdown(
                "click sets",
                CLICK_MODES,
                initial_value="goal",
                hint="what a click on the map does (the goal can also be dragged)",
            )
            self.add_obstacle = gui.add_button(
                "Add obstacle",
                icon=viser.Icon.CIRCLE_PLUS,
                hint="then click on the map (a small disc moving back and forth) or click-drag "
                "its path; the click mode returns afterwards",
            )
            self.clear_obstacles = gui.add_button("Clear obstacles", icon=viser.Icon.TRASH)
            with gui.add_folder("Record"):
                self.bag_format = gui.add_dropdown(
                    "bag format",
                    tuple(BAG_FORMATS),
                    initial_value=next(iter(BAG_FORMATS)),
                    hint="ROS 2 bag directory (downloaded as a zip) or a ROS 1 .bag file",
                )
                self.record_from_start = gui.add_checkbox(
                    "record from the run's start",
                    True,
                    hint="Record restarts the run (t = 0, same goal and parameters) so the bag "
                    "holds the whole run; off: from now on",
                )
                self.record_costmap = gui.add_checkbox(
                    "record /global_costmap",
                    False,
                    hint="also record the inflated costmap (nav_msgs/OccupancyGrid, latched, "
                    "on each change; costmap_2d's cost -> occupancy values)",
                )
                self.record = gui.add_button(
                    "Record bag",
                    icon=viser.Icon.PLAYER_RECORD,
                    hint="record every simulation step (/scan, /odom, /tf, /cmd_vel, "
                    "/global_path, /goal; /map latched) until Stop recording; reset or a map "
                    "switch stops it",
                )
            self.status = gui.add_markdown("*starting...*")
            with gui.add_folder("Plots"):
                z = np.zeros(1)
                self.speed_plot = gui.add_uplot(
                    (z, z.copy()),
                    (
                        viser.uplot.Series(label="t [s]"),
                        viser.uplot.Series(label="v [m/s]", stroke="#1964ff", width=2),
                    ),
                    title="speed",
                    aspect=2.2,
                    scales={"x": viser.uplot.Scale(time=False)},
                )
                self.clearance_plot = gui.add_uplot(
                    (z, z.copy()),
                    (
                        viser.uplot.Series(label="t [s]"),
                        viser.uplot.Series(label="clearance [m]", stroke="#00a050", width=2),
                    ),
                    title="clearance",
                    aspect=2.2,
                    scales={"x": viser.uplot.Scale(time=False)},
                )
        self.play.on_click(_calls(lambda e: st.play()))
        self.pause.on_click(_calls(lambda e: st.pause()))
        self.step.on_click(_calls(lambda e: st.step()))
        self.reset.on_click(_calls(lambda e: st.reset(e.client)))
        self.add_obstacle.on_click(_calls(lambda e: self._arm_obstacle(e.client)))
        self.clear_obstacles.on_click(_calls(lambda e: st.clear_obstacles(e.client)))
        self.record.on_click(_calls(lambda e: st.toggle_recording(self.bag_format.value, e.client)))

        def commit_speed(v: Any, client: Any) -> None:
            if not st.set_speed(v, client):
                self.quiet.set(self.speed, float(st.runner_rtf()))

        def echo_speed() -> None:
            if not self.speed_busy:
                force_show(self.speed, float(min(max(st.runner_rtf(), SPEED_MIN), SPEED_MAX)))

        @self.speed.on_update
        def _(event: Any) -> None:
            if self.quiet.active:
                return
            v, client = event.target.value, event.client
            if client is None:  # a write on the server: at once
                commit_speed(v, client)
                return

            def commit() -> None:  # the browser's box sends every keystroke: once still
                try:
                    commit_speed(v, client)
                finally:
                    self._commits.schedule("echo speed", ECHO_DELAY, echo_speed)

            self._commits.cancel("echo speed")
            self._commits.schedule("speed", COMMIT_DELAY, commit)

        @self.click_mode.on_update
        def _(event: Any) -> None:
            if self.quiet.active:
                return
            self.mode_before_obstacle = None  # the user chose a mode: it stays
            if event.target.value not in CLICK_MODES:
                self.quiet.set(self.click_mode, "goal")

    def obstacle_placed(self) -> None:
        """An obstacle was placed: an armed Add obstacle returns the click mode."""
        before, self.mode_before_obstacle = self.mode_before_obstacle, None
        if before is not None and self.click_mode.value == "obstacle":
            self.quiet.set(self.click_mode, before)

    @property
    def speed_busy(self) -> bool:
        """A browser's speed change waits to be committed (the render loop leaves it alone)."""
        return self._commits.pending("speed")

    def set_recording(self, active: bool) -> None:
        """The Record button as a toggle: "Stop recording" (red) while a bag is recorded."""
        with self.quiet.writing():
            self.record.label = "Stop recording" if active else "Record bag"
            self.record.color = "red" if active else None
            self.record.icon = viser.Icon.PLAYER_STOP if active else viser.Icon.PLAYER_RECORD
            self.bag_format.disabled = active

    def _arm_obstacle(self, client: Any) -> None:
        """Add obstacle: the next click places one, then the click mode returns to what it
        was (:meth:`obstacle_placed`)."""
        if self.click_mode.value != "obstacle":
            self.mode_before_obstacle = str(self.click_mode.value)
        self.quiet.set(self.click_mode, "obstacle")
        self.actions.notify(client, "Add obstacle", "Click on the map to place a moving obstacle.")

    # ------------------------------------------------------------------ parameters tab

    def _build_params(self, tab: Any) -> None:
        st = self.actions
        with tab:
            current = matching_robot_preset(st.current_params()) or CUSTOM_ROBOT
            self.robot = self.server.gui.add_dropdown(
                "robot",
                (*ROBOT_PRESETS, CUSTOM_ROBOT),
                initial_value=current,
                hint="robot preset: footprint, limits, laser and its mount "
                + "; ".join(f"{p.name}: {p.description}" for p in ROBOT_PRESETS.values())
                + f" ({CUSTOM_ROBOT}: the values differ from every preset)",
            )
            self._robot_params: Params | None = None

            @self.robot.on_update
            def _(event: Any) -> None:
                name = event.target.value
                if self.quiet.active or name not in ROBOT_PRESETS:
                    return
                st.set_values(robot_preset_values(name), event.client)

            self.params = build_param_controls(
                self.server.gui,
                st.current_params(),
                st.set_param,
                quiet=self.quiet,
                value_in_force=st.shown_value,
            )

    def revert_param(self, path: str) -> None:
        """Put a control back to the value in force (or the newest one still on its way)."""
        show_param_value(self.params[path], self.actions.shown_value(path), self.quiet)

    def sync_params(self, params: Params, *, skip: set[str] | frozenset[str] = frozenset()) -> None:
        """Write ``params`` into every control that differs (except those in ``skip`` and those
        being typed in)."""
        sync_param_controls(self.params, params, self.quiet, skip=skip)
        if params is not self._robot_params:
            self._robot_params = params
            shown = matching_robot_preset(params) or CUSTOM_ROBOT
            if self.robot.value != shown:
                self.quiet.set(self.robot, shown)

    def params_busy(self) -> set[str]:
        """Controls with a browser's change waiting to be committed."""
        return {p for p, c in self.params.items() if c.busy}

    # ------------------------------------------------------------------ tune tab

    def _build_tune(self, tab: Any) -> None:
        gui = self.server.gui
        st = self.actions
        with tab:
            gui.add_markdown(
                "Sweep the ticked parameters around their current values (current - step, "
                "current, current + step; all combinations) on the current scenario, in a "
                "background process; rank the combinations and apply the best."
            )
            self.tune_params: dict[str, Any] = {}
            with gui.add_folder("Parameters to sweep") as sweep_folder:
                for path in TUNE_PARAMS:
                    info = param_info(path)
                    self.tune_params[path] = gui.add_checkbox(
                        info.name, path in TUNE_DEFAULT, hint=param_hint(info)
                    )
            self.tune_choices = TuneChoices(gui, sweep_folder, self.tune_params)
            self.tune_step = gui.add_slider(
                "relative step",
                min=TUNE_STEP_MIN,
                max=TUNE_STEP_MAX,
                step=TUNE_STEP_STEP,
                initial_value=TUNE_STEP_DEFAULT,
                hint="step = this fraction of the current value (clipped to the bounds)",
            )
            self.tune_repeats = gui.add_slider(
                "repeats",
                min=1,
                max=TUNE_REPEATS_MAX,
                step=1,
                initial_value=2,
                hint="runs per combination with different seeds (laser noise, obstacles)",
            )
            self.run_sweep = gui.add_button("Run sweep", icon=viser.Icon.PLAYER_PLAY)
            self.cancel_sweep = gui.add_button(
                "Cancel",
                icon=viser.Icon.X,
                disabled=True,
                hint="stop after the runs in progress; the finished runs are ranked",
            )
            self.sweep_progress = gui.add_progress_bar(0.0)
            self.sweep_status = gui.add_markdown("*no sweep yet*")
            self.apply_best = gui.add_button(
                "Apply best",
                icon=viser.Icon.CHECK,
                color="green",
                disabled=True,
                hint="set the swept parameters to the best combination",
            )
            self.sweep_table = gui.add_markdown("")

        self.run_sweep.on_click(
            _calls(lambda e: st.start_sweep(**self.tune_request(), client=e.client))
        )
        self.cancel_sweep.on_click(_calls(lambda e: st.cancel_sweep(e.client)))
        self.apply_best.on_click(_calls(lambda e: st.apply_best(e.client)))

    def tune_request(self) -> dict[str, Any]:
        """The Tune tab's choices (unvalidated: the studio checks them)."""
        return {
            "names": [p for p, h in self.tune_params.items() if bool(h.value)],
            "rel_step": self.tune_step.value,
            "repeats": self.tune_repeats.value,
            "rank_by": self.tune_choices.rank_by(),
        }

    def set_sweep_running(self, running: bool) -> None:
        self.run_sweep.disabled = running
        self.cancel_sweep.disabled = not running
        self.sweep_progress.animated = running
        if running:
            self.apply_best.disabled = True

    def set_sweep_progress(self, fraction: float, text: str) -> None:
        f = fraction if math.isfinite(fraction) else 0.0
        self.sweep_progress.value = float(min(max(100.0 * f, 0.0), 100.0))  # type: ignore[misc]
        self.sweep_status.content = text

    def set_sweep_table(self, markdown: str, *, can_apply: bool) -> None:
        self.sweep_table.content = markdown
        self.apply_best.disabled = not can_apply

    # ------------------------------------------------------------------ files tab

    def _build_files(self, tab: Any) -> None:
        gui = self.server.gui
        st = self.actions
        with tab:
            labels = st.entry_labels()
            self.scenario = gui.add_dropdown(
                "map / scenario",
                labels,
                initial_value=st.current_entry_label(),
                hint="bundled scenarios (maps/scenarios) and bare maps (maps/)",
            )
            self.session = SessionPanel(gui, st)
            self.map_semantics = gui.add_dropdown(
                "map semantics",
                SEMANTICS,
                initial_value=DEFAULT_SEMANTICS,
                hint="how an uploaded map's image is read: as ROS 1 map_server, Nav2 Humble "
                "or Nav2 Jazzy (1.3.7+) does (see the README's map semantics)",
            )
            self.upload_map = gui.add_upload_button(
                "Upload map or session (.zip, or .yaml then image)",
                icon=viser.Icon.UPLOAD,
                hint=f"map_server YAML + PGM/PNG/BMP, at most {st.max_upload_bytes:,} bytes",
            )
            with gui.add_folder("Export"):
                self.export_ros1 = gui.add_button(
                    "Parameters (ROS 1 YAML)", icon=viser.Icon.DOWNLOAD
                )
                self.export_ros2 = gui.add_button(
                    "Parameters (ROS 2 YAML)", icon=viser.Icon.DOWNLOAD
                )
                self.export_scenario = gui.add_button("Scenario (YAML)", icon=viser.Icon.DOWNLOAD)
                self.session.add_export(gui, st)
            self.import_params = gui.add_upload_button(
                "Import parameters (YAML)",
                icon=viser.Icon.FILE,
                mime_type="*/*",
                hint="ROS 1 or ROS 2 layout; keys not in the file keep their current values",
            )
            note = (
                f"Exports are also saved in `{html.escape(str(st.export_dir))}`."
                if st.export_dir is not None
                else "Exports download in the browser."
            )
            gui.add_markdown(note)

        @self.scenario.on_update
        def _(event: Any) -> None:
            if self.quiet.active:
                return
            if not st.load_entry(event.target.value, event.client):
                self.quiet.set(self.scenario, st.current_entry_label())

        @self.upload_map.on_upload
        def _(event: Any) -> None:
            f = event.target.value
            st.upload_map(
                f.name, f.content, event.client, map_semantics=str(self.map_semantics.value)
            )

        @self.import_params.on_upload
        def _(event: Any) -> None:
            f = event.target.value
            st.import_params(f.name, f.content, event.client)

        self.export_ros1.on_click(_calls(lambda e: st.export_params("ros1", e.client)))
        self.export_ros2.on_click(_calls(lambda e: st.export_params("ros2", e.client)))
        self.export_scenario.on_click(_calls(lambda e: st.export_scenario(e.client)))

    def set_entries(self, labels: tuple[str, ...], current: str) -> None:
        with self.quiet.writing():
            self.scenario.options = labels
            self.scenario.value = current  # type: ignore[misc]  # (viser generic setter)

    # ------------------------------------------------------------------ view tab

    def _build_view(self, tab: Any) -> None:
        gui = self.server.gui
        st = self.actions
        v = st.view
        toggles = (
            ("costmap", "inflated costmap", "translucent costmap overlay"),
            ("expansions", "A* expanded cells", "cells A* expanded (recomputed on replan)"),
            ("trajectory", "trajectory", "the driven trajectory"),
            ("laser_hits", "laser hits", "valid laser returns"),
            ("laser_beams", "laser beams", "rays from the sensor to each hit"),
            ("forces", "forces at robot", "attractive, repulsive and total force"),
            ("force_field", "force field", "total force on a 15 x 15 grid within 1.5 m"),
            ("ghost", "pure APF ghost", "a second robot with follow_path off (pure APF)"),
        )
        self.toggles: dict[str, Any] = {}
        with tab:
            for attr, label, hint in toggles:
                h = gui.add_checkbox(label, bool(getattr(v, attr)), hint=hint)
                self.toggles[attr] = h

                def cb(event: Any, attr: str = attr) -> None:
                    st.set_view(attr, bool(event.target.value))

                h.on_update(cb)
            with gui.add_folder("Legend"):
                gui.add_markdown(L.legend_markdown())
                gui.add_markdown(
                    "Force arrows at the robot: length = 0.8 m x tanh(|F|); field arrows "
                    "0.17 m x tanh(|F| / 1.5). Drag the goal gizmo or click on the map "
                    "(see *click sets* in the Run tab). While the goal is dragged the path is a "
                    "quick preview (A* with a raised heuristic weight and a bounded search, "
                    "marked *preview* in the status); releasing it plans with the real "
                    "parameters."
                )

    # ------------------------------------------------------------------ status and plots

    def set_status(self, text: str) -> None:
        self.status.content = text

    def set_plots(self, t: np.ndarray, v: np.ndarray, clearance: np.ndarray) -> None:
        if t.shape[0] == 0:
            return
        if t.shape[0] == 1:
            t, v, clearance = (np.repeat(a, 2) for a in (t, v, clearance))
        self.speed_plot.data = (t, v)
        self.clearance_plot.data = (t, clearance)

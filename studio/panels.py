"""The GUI: parameter folders generated from the params tree, run controls (with bag
recording), the Tune tab (small sweeps around the current parameters), files, view toggles,
status and plots.

Every control only calls a :class:`studio.app.Studio` method (which posts a command to the
simulation thread). Controls are shared by all tabs/clients; :meth:`Panels.sync_params` writes
the parameters in force back into every control. Writes made by the studio itself run with a
per-thread "quiet" flag so they do not re-enter the callbacks (no feedback loops), while a
browser's change arriving on another thread is still handled.
"""

from __future__ import annotations

import contextlib
import html
import math
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import viser
import viser.uplot

from planner.config.params import ParamInfo, Params, get_value, iter_params, param_info
from planner.sim.simulator import Snapshot
from studio import layers as L

if TYPE_CHECKING:
    from studio.app import Studio

SECTION_TITLES: dict[str, str] = {
    "global_planner": "Global planner (A*)",
    "costmap": "Costmap (inflation)",
    "local_planner": "Local planner (APF)",
    "recovery": "Recovery",
    "robot": "Robot",
    "laser": "Laser",
    "simulation": "Simulation",
}
CLICK_MODES = ("goal", "start", "obstacle")
#: Bag formats of the Record button: label -> BagRecorder storage.
BAG_FORMATS: dict[str, str] = {
    "ROS 2 (mcap)": "mcap",
    "ROS 2 (sqlite3)": "sqlite3",
    "ROS 1 (.bag)": "ros1",
}
#: Parameters the Tune tab can sweep, and the ones ticked by default.
TUNE_PARAMS = (
    "local_planner.att_gain",
    "local_planner.rep_gain",
    "local_planner.rho0",
    "local_planner.lookahead",
    "global_planner.weight",
)
TUNE_DEFAULT = ("local_planner.att_gain", "local_planner.rep_gain")
TUNE_STEP_MIN, TUNE_STEP_MAX, TUNE_STEP_STEP, TUNE_STEP_DEFAULT = 0.05, 0.5, 0.05, 0.2
TUNE_REPEATS_MAX = 5
TUNE_TABLE_ROWS = 10
SPEED_MIN, SPEED_MAX, SPEED_STEP = 0.5, 20.0, 0.5
MAX_SLIDER_STEPS = 10_000


def _calls(fn: Callable[[Any], object]) -> Callable[[Any], None]:
    """A GUI callback that runs ``fn(event)`` and returns None (viser treats a returned
    coroutine specially)."""

    def cb(event: Any) -> None:
        fn(event)

    return cb


def _fmt(x: float) -> str:
    return f"{x:g}"


def param_hint(info: ParamInfo) -> str:
    s = info.spec
    parts = [f"[{s.unit}] {s.doc}" if s.unit else s.doc]
    if s.choices is not None:
        parts.append("one of " + ", ".join(str(c) for c in s.choices))
    elif s.min is not None and s.max is not None:
        parts.append(f"range {_fmt(s.min)} .. {_fmt(s.max)}")
    parts.append(f"({info.path}, ROS node {info.node})")
    return " ".join(parts)


def param_label(info: ParamInfo) -> str:
    """The control's label: the parameter's YAML key (the unit is in the hint)."""
    return info.name


def control_kind(info: ParamInfo) -> str:
    """``checkbox``, ``dropdown``, ``slider`` or ``number`` for a parameter."""
    s = info.spec
    if s.kind is bool:
        return "checkbox"
    if s.choices is not None:
        return "dropdown"
    if s.min is not None and s.max is not None and s.step:
        if (s.max - s.min) / s.step <= MAX_SLIDER_STEPS:
            return "slider"
    return "number"


def control_value(info: ParamInfo, value: Any) -> Any:
    """A parameter value as its control holds it (dropdowns hold strings, floats stay
    floats)."""
    if info.spec.choices is not None and info.spec.kind is not bool:
        return str(value)
    if info.spec.kind is float:
        return float(value)
    return value


@dataclass
class ParamControl:
    info: ParamInfo
    handle: Any
    kind: str


class QuietWrites:
    """Writes the studio makes to its own controls, marked per thread.

    viser runs a control's callbacks when its value is assigned; a callback that sees
    ``active`` knows the write came from the studio (a revert, a sync from the simulator or
    the ROS graph), not from the user, and ignores it.
    """

    def __init__(self) -> None:
        self._local = threading.local()

    @contextlib.contextmanager
    def writing(self) -> Iterator[None]:
        prev = getattr(self._local, "active", False)
        self._local.active = True
        try:
            yield
        finally:
            self._local.active = prev

    @property
    def active(self) -> bool:
        return bool(getattr(self._local, "active", False))

    def set(self, handle: Any, value: Any) -> None:
        """Set ``handle.value`` (only if it differs) as a studio write."""
        with self.writing():
            if handle.value != value:
                handle.value = value


def make_param_handle(gui: Any, info: ParamInfo, value: Any) -> Any:
    """The GUI control for one parameter: checkbox, dropdown, slider or number box, with the
    label, hint, bounds and step from the parameter tree (ints stay ints, floats floats)."""
    s = info.spec
    kind = control_kind(info)
    label, hint = param_label(info), param_hint(info)
    if kind == "checkbox":
        return gui.add_checkbox(label, bool(value), hint=hint)
    if kind == "dropdown":
        opts = tuple(str(c) for c in (s.choices or ()))
        return gui.add_dropdown(label, opts, initial_value=str(value), hint=hint)
    num: Any = int if s.kind is int else float
    if kind == "slider":
        assert s.min is not None and s.max is not None and s.step is not None
        return gui.add_slider(
            label,
            min=num(s.min),
            max=num(s.max),
            step=num(s.step),
            initial_value=num(value),
            hint=hint,
        )
    step = 1 if s.kind is int else s.step
    return gui.add_number(label, num(value), min=s.min, max=s.max, step=step, hint=hint)


class Panels:
    """Builds the GUI on ``studio.server`` and wires it to ``studio``'s methods."""

    def __init__(self, studio: Studio) -> None:
        self.studio = studio
        self.server: viser.ViserServer = studio.server  # type: ignore[assignment]
        #: Control writes the studio makes itself (callbacks ignore them).
        self.quiet = QuietWrites()
        self.params: dict[str, ParamControl] = {}
        gui = self.server.gui
        self.tabs = gui.add_tab_group()
        self._build_run(self.tabs.add_tab("Run", viser.Icon.PLAYER_PLAY))
        self._build_params(self.tabs.add_tab("Parameters", viser.Icon.ADJUSTMENTS))
        self._build_tune(self.tabs.add_tab("Tune", viser.Icon.CHART_DOTS))
        self._build_files(self.tabs.add_tab("Files", viser.Icon.FOLDER))
        self._build_view(self.tabs.add_tab("View", viser.Icon.EYE))

    # ------------------------------------------------------------------ run tab

    def _build_run(self, tab: Any) -> None:
        gui = self.server.gui
        st = self.studio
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
                hint="then click on the map: a small disc moving back and forth",
            )
            self.clear_obstacles = gui.add_button("Clear obstacles", icon=viser.Icon.TRASH)
            with gui.add_folder("Record"):
                self.bag_format = gui.add_dropdown(
                    "bag format",
                    tuple(BAG_FORMATS),
                    initial_value=next(iter(BAG_FORMATS)),
                    hint="ROS 2 bag directory (downloaded as a zip) or a ROS 1 .bag file",
                )
                self.record = gui.add_button(
                    "Record bag",
                    icon=viser.Icon.PLAYER_RECORD,
                    hint="record every simulation step (/scan, /odom, /tf, /cmd_vel, "
                    "/global_path, /goal) until Stop recording; reset or a map switch stops it",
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

        @self.speed.on_update
        def _(event: Any) -> None:
            if self.quiet.active:
                return
            v = event.target.value
            if not st.set_speed(v, event.client):
                self.quiet.set(self.speed, float(st.runner_rtf()))

        @self.click_mode.on_update
        def _(event: Any) -> None:
            if self.quiet.active:
                return
            if event.target.value not in CLICK_MODES:
                self.quiet.set(self.click_mode, "goal")

    def set_recording(self, active: bool) -> None:
        """The Record button as a toggle: "Stop recording" (red) while a bag is recorded."""
        with self.quiet.writing():
            self.record.label = "Stop recording" if active else "Record bag"
            self.record.color = "red" if active else None
            self.record.icon = viser.Icon.PLAYER_STOP if active else viser.Icon.PLAYER_RECORD
            self.bag_format.disabled = active

    def _arm_obstacle(self, client: Any) -> None:
        self.quiet.set(self.click_mode, "obstacle")
        self.studio.notify(client, "Add obstacle", "Click on the map to place a moving obstacle.")

    # ------------------------------------------------------------------ parameters tab

    def _build_params(self, tab: Any) -> None:
        gui = self.server.gui
        current = self.studio.current_params()
        folders: dict[str, Any] = {}
        with tab:
            for info in iter_params():
                if info.section not in folders:
                    folders[info.section] = gui.add_folder(
                        SECTION_TITLES.get(info.section, info.section),
                        expand_by_default=info.section in ("local_planner",),
                    )
                with folders[info.section]:
                    self._add_param_control(info, get_value(current, info.path))

    def _add_param_control(self, info: ParamInfo, value: Any) -> None:
        h = make_param_handle(self.server.gui, info, value)
        kind = control_kind(info)
        ctl = ParamControl(info, h, kind)
        self.params[info.path] = ctl

        @h.on_update
        def _(event: Any) -> None:
            if self.quiet.active:
                return
            self.studio.set_param(info.path, event.target.value, event.client)

    def revert_param(self, path: str) -> None:
        """Put a control back to the value in force (or the newest one still on its way)."""
        ctl = self.params[path]
        self.quiet.set(ctl.handle, control_value(ctl.info, self.studio.shown_value(path)))

    def sync_params(self, params: Params, *, skip: set[str] | frozenset[str] = frozenset()) -> None:
        """Write ``params`` into every control that differs (except those in ``skip``)."""
        with self.quiet.writing():
            for path, ctl in self.params.items():
                if path in skip:
                    continue
                want = control_value(ctl.info, get_value(params, path))
                if ctl.handle.value != want:
                    ctl.handle.value = want

    # ------------------------------------------------------------------ tune tab

    def _build_tune(self, tab: Any) -> None:
        gui = self.server.gui
        st = self.studio
        with tab:
            gui.add_markdown(
                "Sweep the ticked parameters around their current values (current - step, "
                "current, current + step; all combinations) on the current scenario, in a "
                "background process; rank the combinations and apply the best."
            )
            self.tune_params: dict[str, Any] = {}
            with gui.add_folder("Parameters to sweep"):
                for path in TUNE_PARAMS:
                    info = param_info(path)
                    self.tune_params[path] = gui.add_checkbox(
                        info.name, path in TUNE_DEFAULT, hint=param_hint(info)
                    )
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
        st = self.studio
        with tab:
            labels = st.entry_labels()
            self.scenario = gui.add_dropdown(
                "map / scenario",
                labels,
                initial_value=st.current_entry_label(),
                hint="bundled scenarios (maps/scenarios) and bare maps (maps/)",
            )
            self.upload_map = gui.add_upload_button(
                "Upload map (.zip, or .yaml then image)",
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
            st.upload_map(f.name, f.content, event.client)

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
        st = self.studio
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


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    m, sec = divmod(s, 60)
    return f"{m} min {sec:02d} s" if m else f"{sec} s"


def sweep_progress_text(done: int, total: int, elapsed: float, *, state: str = "running") -> str:
    """``"running: 3 / 9 runs, 0.85 runs/s, ETA 7 s"`` (no ETA before the first run)."""
    rate = done / elapsed if elapsed > 0 and done > 0 else 0.0
    left = max(total - done, 0)
    parts = [f"**{html.escape(state)}**: {done} / {total} runs"]
    if rate > 0:
        parts.append(f"{rate:.2f} runs/s")
        if state == "running":
            parts.append(f"ETA {_duration(left / rate)}")
    parts.append(f"elapsed {_duration(elapsed)}")
    return ", ".join(parts)


def _cell(v: Any, fmt: str) -> str:
    if v is None or isinstance(v, str):
        return "-" if v is None else html.escape(v)
    if isinstance(v, bool):
        return str(v).lower()
    f = float(v)
    return format(f, fmt) if math.isfinite(f) else "-"


def tune_table_markdown(
    summary: Sequence[Mapping[str, Any]], swept: Sequence[str], *, limit: int = 10
) -> str:
    """The ranked sweep summary as a table narrow enough for the control panel: rank, the
    swept values, success, mean time to goal, mean minimum clearance and replans."""
    names = [p.rsplit(".", 1)[-1] for p in swept]
    if len(set(names)) != len(names):
        names = list(swept)
    head = ["#", *(html.escape(n) for n in names), "success", "time s", "clear m", "replans"]
    lines = [
        "| " + " | ".join(head) + " |",
        "|" + "|".join("---:" for _ in head) + "|",
    ]
    for e in summary[:limit]:
        values = e.get("params", {})
        cells = [
            str(e["rank"]),
            *(_cell(values.get(p), "g") for p in swept),
            f"{100 * float(e['success_rate']):.0f}%",
            _cell(e.get("time_to_goal_mean"), ".2f"),
            _cell(e.get("min_clearance_mean"), ".3f"),
            _cell(e.get("replans_mean"), ".1f"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    if len(summary) > limit:
        lines += ["", f"({len(summary) - limit} more combinations in summary.md)"]
    lines += [
        "",
        "time: mean time to goal of the runs that reached it; clear: mean of each run's "
        "minimum clearance; replans: mean per run.",
    ]
    return "\n".join(lines)


def _num(x: float, fmt: str = ".2f") -> str:
    return format(x, fmt) if math.isfinite(x) else "-"


def status_markdown(
    snap: Snapshot,
    *,
    paused: bool,
    rtf: float,
    steps_per_second: float,
    scenario: str,
    messages: list[str],
    ghost: Snapshot | None = None,
    notes: list[str] | None = None,
) -> str:
    """The status panel (all dynamic text HTML-escaped: markdown renders raw HTML)."""
    e = html.escape
    state = "paused" if paused and snap.status in ("running", "planning") else snap.status
    lines = [
        f"**{e(state)}** &nbsp; t = {snap.t:.2f} s &nbsp; "
        f"({rtf:g}x, {steps_per_second:.0f} steps/s)",
        "",
        "| | |",
        "|---|---|",
        f"| scenario | {e(scenario)} |",
        f"| distance | {_num(snap.distance)} m |",
        f"| clearance | {_num(snap.clearance)} m (min {_num(snap.min_clearance)} m) |",
        f"| speed | {snap.twist.v:.2f} m/s, {snap.twist.w:.2f} rad/s |",
        f"| replans | {snap.replans} (stuck events {snap.stuck_events}) |",
        f"| mode | {e(snap.mode)} |",
    ]
    if ghost is not None:
        lines.append(
            f"| APF ghost | {e(ghost.status)}, {ghost.distance:.2f} m, "
            f"min clearance {_num(ghost.min_clearance)} m |"
        )
    if snap.message:
        lines += ["", f"*{e(snap.message)}*"]
    for note in notes or ():
        lines += ["", f"*{e(note)}*"]
    events = [ev for ev in snap.events if ev.kind != "params"][-5:]
    if events:
        lines += ["", "**events**", ""]
        for ev in reversed(events):
            text = ev.message or ev.reason
            lines.append(f"- {ev.t:.1f} s {e(ev.kind)}: {e(text)}")
    if messages:
        lines += ["", "**messages**", ""]
        lines += [f"- {e(m)}" for m in messages[-3:]]
    return "\n".join(lines)

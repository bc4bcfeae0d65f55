"""The studio server: viser on loopback with an origin guard and no share tunnel, a
:class:`planner.sim.runner.SimRunner` that owns the simulator, and a ~30 Hz render loop.

:class:`Studio` is a facade over one module per job:

==========================  ===========================================================
:mod:`studio.server`        the viser server: loopback bind, origin guard, no share link,
                            upload cap; :func:`run_until_signal` for the command line
:mod:`studio.core`          the state the parts share (settings, runner, scene, locks)
:mod:`studio.targets`       map / scenario files and the bundled entries
:mod:`studio.scenarios`     switching the map / scenario
:mod:`studio.goals`         goal drag and click, start, obstacles, drag previews
:mod:`studio.live_params`   parameter changes from the controls
:mod:`studio.tune`          the Tune tab's background sweep
:mod:`studio.autotune`      the Tune tab's Auto-tune (a background Optuna study)
:mod:`studio.recording`     the Record bag button
:mod:`studio.render`        the render loop (scene, status, plots)
:mod:`studio.file_actions`  upload, import, export
:mod:`studio.panels`        the GUI (it calls the studio through :class:`PanelActions`)
==========================  ===========================================================

Threads:

* the runner's thread owns the simulator; everything that touches it is posted with
  ``runner.call`` (viser callbacks never touch simulation state);
* the render loop reads ``runner.latest()`` and updates existing scene handles inside
  ``server.atomic()`` (see :mod:`studio.scene`);
* viser's event loop and its callback pool; callbacks validate, post and return;
* a sweep thread while a Tune-tab sweep runs (:func:`planner.tuning.sweep.execute` with local worker
  processes; progress through ``on_row``, cancel by raising KeyboardInterrupt from it);
* an auto-tune thread while a study runs (:func:`planner.tuning.tune.tune`; progress through
  ``on_trial``, cancel through ``should_stop``);
* a bag recorder lives on the simulation thread (a step listener); a short-lived thread
  zips / delivers a finished bag.

Goal drags: each "update" is planned on the simulation thread as a bounded preview (weighted
A*, see :func:`studio.goals.plan_goal`) that the simulator adopts (``set_goal(plan=...)``, no
second search); the drag's "end" and a click plan once with the real parameters.

Example::

    studio = Studio("maps/scenarios/u_trap.yaml", port=0)
    studio.start()
    print(studio.url)
    ...
    studio.stop()
"""

from __future__ import annotations

import logging
import math
import shutil
import sys
import tempfile
from collections.abc import Mapping, Sequence
from concurrent.futures import CancelledError, Future
from pathlib import Path
from typing import Any

import viser

from planner.config.params import Params
from planner.errors import HybridPlannerError
from planner.sim.runner import SimRunner
from planner.sim.scenario import Scenario
from planner.sim.simulator import Simulator, Snapshot
from planner.tuning.sweep import SweepResult
from studio import files as F
from studio.autotune import AutoTuner
from studio.big_map import DetailViews
from studio.clients import CoreFacade, fit_camera
from studio.core import RenderStats, StudioCore
from studio.file_actions import FileActions
from studio.goals import GoalResult, Goals, plan_goal
from studio.live_params import LiveParams
from studio.map_edit import MapEditor
from studio.obstacle_drag import ObstacleDrag
from studio.panels import Panels
from studio.param_history import ParamHistory
from studio.poster import LivePoster
from studio.recording import BagRecording, Recording, RecordingResult
from studio.render import RenderLoop
from studio.replay import Replay, RunHistory
from studio.scenarios import Scenarios
from studio.scene import Scene, ViewOptions
from studio.server import (
    check_port,
    create_server,
    install_upload_cap,
    is_loopback,
    origin_guard,
    request_allowed,
    run_until_signal,
    server_url,
    stop_server,
)
from studio.sessions import Sessions
from studio.targets import DEFAULT_SCENARIO, Entry, bundled_entries, load_target, resolve_target
from studio.tune import SweepJob, Tuner
from studio.video_panel import VideoExport
from studio.view_tools import ViewTools

log = logging.getLogger(__name__)

RECORDING_STOP_TIMEOUT = 15.0


class Studio(CoreFacade):
    """Hybrid Planner Studio: one viser server, one simulation runner, one render loop.

    Args:
        target: a scenario YAML, a bare map YAML, or None for the bundled house scenario.
        host: bind address (loopback by default; anything else exposes the studio).
        port: TCP port, 0 to 65535 (0 picks a free one; a busy port is refused at
            :meth:`start` with an OSError, never replaced by another one).
        export_dir: if given, exports are also saved there (atomically, sanitised names).
        real_time_factor: initial simulation speed (0.5 to 20 in the GUI).
        max_upload_bytes: uploads larger than this are refused.

    Raises:
        HybridPlannerError: the target cannot be loaded (the message says why).
    """

    _core: StudioCore

    def __init__(
        self,
        target: str | Path | None = None,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        export_dir: Path | str | None = None,
        real_time_factor: float = 1.0,
        max_upload_bytes: int = 20_000_000,
    ) -> None:
        rtf = float(real_time_factor)
        if not (math.isfinite(rtf) and 0.0 < rtf <= 1000.0):
            raise ValueError(f"real_time_factor must be in (0, 1000], got {real_time_factor!r}")
        scenario, entry = resolve_target(target)
        entries = bundled_entries()
        if entry not in entries:
            entries.insert(0, entry)
        self._core = core = StudioCore(
            scenario,
            entry,
            entries,
            host=str(host),
            port=check_port(port),
            export_dir=Path(export_dir).expanduser().resolve() if export_dir else None,
            real_time_factor=rtf,
            max_upload_bytes=int(max_upload_bytes),
        )
        self._goals = Goals(core)
        self._params = LiveParams(core)
        self._bags = BagRecording(core)
        self._history = ParamHistory(self._params.set_values, core.current_params, core.notify)
        self._tuner = Tuner(core, self._history.set_values)
        self._autotune = AutoTuner(core, self._history.set_values)
        self._render = RenderLoop(core, self._goals, self._params, self._bags)
        self._scenarios = Scenarios(core, self._goals, self._bags, self._render)
        self._files = FileActions(core, self._scenarios)
        self._tools = ViewTools(core, self, undo=self._history.undo, redo=self._history.redo)
        self._runs = RunHistory(core)
        self._replay = Replay(core, self._runs)
        self._sessions = Sessions(core)
        self._scenarios.sessions = self._files.sessions = self._sessions
        self._scenarios.history = self._files.history = self._sessions.history = self._history
        self._video = VideoExport(core, self._replay)
        self._map_edit = MapEditor(core, self._scenarios.switch)
        self._started = False
        self._detail: DetailViews | None = None
        self._obstacle_drag: ObstacleDrag | None = None
        # the page's first picture until viser's client draws the scene (studio.poster)
        self._poster = LivePoster(core, self._render)

    # ------------------------------------------------------------------ settings and state

    @property
    def real_time_factor(self) -> float:
        """The initial simulation speed (the runner's current one: :meth:`runner_rtf`)."""
        return self._core.real_time_factor

    @property
    def max_upload_bytes(self) -> int:
        return self._core.max_upload_bytes

    @max_upload_bytes.setter
    def max_upload_bytes(self, value: int) -> None:
        self._core.max_upload_bytes = int(value)

    @property
    def scenario(self) -> Scenario:
        """The loaded scenario as loaded (see :meth:`current_scenario` for the live one)."""
        return self._core.scenario

    @property
    def view(self) -> ViewOptions:
        return self._core.view

    @property
    def runner(self) -> SimRunner | None:
        return self._core.runner

    @property
    def scene(self) -> Scene | None:
        return self._core.scene

    @property
    def panels(self) -> Panels | None:
        return self._core.panels

    @property
    def stats(self) -> RenderStats:
        return self._core.stats

    # internals the tests look at
    @property
    def _tmpdir(self) -> Path | None:
        return self._core.tmpdir

    @property
    def _recording(self) -> Recording | None:
        return self._bags.current

    @property
    def _ghost_snap(self) -> Snapshot | None:
        return self._render.ghost_snap

    @property
    def _ghost_sim(self) -> Simulator | None:
        return self._render.ghost_sim

    @property
    def _field(self) -> Any:
        return self._render.field

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> Studio:
        if self._started:
            raise RuntimeError("studio already started")
        self._started = True
        core = self._core
        if core.export_dir is not None:
            core.export_dir.mkdir(parents=True, exist_ok=True)
        core.tmpdir = Path(tempfile.mkdtemp(prefix="hybrid-planner-studio-"))
        try:
            server = create_server(
                core.host,
                core.requested_port,
                label="Hybrid Planner Studio",
                page=self._poster.page,
            )
        except BaseException:
            self.stop()
            raise
        core.server = server
        try:
            install_upload_cap(server, lambda: core.max_upload_bytes, self._upload_refused)

            @server.on_client_disconnect
            def _(client: viser.ClientHandle) -> None:
                self._files.forget_client(client.client_id)

            sim = core.scenario.make_simulator()
            core.runner = runner = SimRunner(sim, real_time_factor=core.real_time_factor)
            core.scene = scene = Scene(server)
            scene.set_map(core.scenario.map.grid)
            # big maps: full resolution where a client zooms in (studio.big_map)
            self._detail = DetailViews(server, lambda: scene.grid)
            self._scenarios.on_switch.append(self._detail.forget)
            self._scenarios.on_switch.append(self._map_edit.forget_overlay)
            fit_camera(server, core.scenario.map.grid.geometry)
            core.panels = panels = Panels(server, self)
            self._tools.build(server, panels.view_tab)
            self._autotune.build(server, panels.tune_tab)
            self._tools.build_history(panels.params_tab, self._history)
            runner.add_step_listener(self._runs.on_step)
            self._replay.build(server, panels.tabs)
            self._video.build(server)
            assert self._tools.bridge is not None
            self._map_edit.build(server, panels.tabs, self._tools.bridge)
            core.replay_frame = self._replay.frame
            self._goals.wire(server, scene)
            # obstacle mode: a click-drag on the map draws a moving obstacle's waypoints
            self._obstacle_drag = drag = ObstacleDrag(core, [scene.map_image, scene.costmap_image])
            click_mode = core.panels.click_mode

            @click_mode.on_update
            def _(event: Any) -> None:
                drag.arm(event.target.value == "obstacle")

            runner.start()
            self._render.start()
            self._poster.start()
        except BaseException:
            self.stop()
            raise
        return self

    def stop(self) -> None:
        """Stop the render loop, then the runner (joined), then the server. Idempotent."""
        core = self._core
        if core.stopped:
            return
        core.stopped = True
        self._poster.close()
        self._render.stop()
        self._tools.stop()
        self._replay.stop()
        self._video.stop()
        self._tuner.stop()
        self._autotune.stop()
        if core.runner is not None:
            fut = self._bags.stop(None)
            if fut is not None:
                try:
                    fut.result(RECORDING_STOP_TIMEOUT)
                except (CancelledError, TimeoutError):
                    log.warning("the recording did not finish in time")
            core.runner.stop()
        if core.server is not None:
            stop_server(core.server)
        if core.tmpdir is not None:
            shutil.rmtree(core.tmpdir, ignore_errors=True)

    def __enter__(self) -> Studio:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _upload_refused(self, client: Any, filename: str, size: int, cap: int) -> None:
        self.notify(
            client,
            "Upload refused",
            f"{F.base_name(filename)}: {size:,} bytes is more than the upload limit of "
            f"{cap:,} bytes",
            error=True,
        )

    # ------------------------------------------------------------------ helpers

    def current_params(self) -> Params:
        return self._core.current_params()

    def runner_rtf(self) -> float:
        return self._core.sim().real_time_factor

    def notify(self, client: Any, title: str, body: str, *, error: bool = False) -> None:
        """A notification to the client that caused it (and the status panel's message list)."""
        self._core.notify(client, title, body, error=error)

    def current_scenario(self, timeout: float = 5.0) -> Scenario:
        """The scenario as it stands (start, goal, parameters, obstacles from the simulator)."""
        return self._core.current_scenario(timeout)

    # ------------------------------------------------------------------ run controls

    def play(self) -> Future[Any]:
        """Resume (a finished run restarts from the start; a replay goes back to live)."""
        self._replay.back_to_live()
        r = self._core.sim()
        r.call(lambda s: s.reset() if s.done else None)
        return r.resume()

    def pause(self) -> Future[Any]:
        return self._core.sim().pause()

    def step(self) -> Future[Any]:
        """Pause and advance one control period."""
        r = self._core.sim()
        r.pause()
        return r.step(1)

    def reset(self, client: Any = None) -> Future[Any]:
        """Back to t = 0, paused, with the scenario's goal (a dragged goal is dropped) and its
        path planned, so the paused run shows where it will go. Parameters stay."""
        self._replay.back_to_live()
        self._bags.stop(client)  # finalised before the run restarts
        self._goals.clear_preview()
        r = self._core.sim()
        r.pause()
        goal = self._core.scenario.goal

        def restart(s: Simulator) -> None:
            s.set_goal(goal)
            s.reset()
            s.plan_now()

        return r.call(restart)

    def set_speed(self, value: Any, client: Any = None) -> bool:
        try:
            v = float(value)
        except (TypeError, ValueError):
            v = math.nan
        if not (math.isfinite(v) and 0.5 <= v <= 20.0):
            self.notify(
                client, "Invalid speed", f"speed must be 0.5x to 20x, got {value!r}", error=True
            )
            return False
        self._core.sim().set_real_time_factor(v)
        return True

    def set_view(self, attr: str, value: bool) -> None:
        self._render.set_view(attr, value)

    # ------------------------------------------------------------------ goals (studio.goals)

    def handle_click(self, xy: tuple[float, float], client: Any = None) -> Future[Any] | None:
        """A click on the map at ``xy`` (world metres): acts per the "click sets" mode."""
        return self._goals.handle_click(xy, client)

    def request_goal(
        self, xy: tuple[float, float], *, client: Any = None, final: bool = True
    ) -> Future[GoalResult]:
        """Plan to ``xy`` and make it the goal (see :meth:`studio.goals.Goals.request_goal`)."""
        return self._goals.request_goal(xy, client=client, final=final)

    def set_start(self, xy: tuple[float, float], client: Any = None) -> Future[Any]:
        return self._goals.set_start(xy, client)

    def add_obstacle(self, xy: tuple[float, float], client: Any = None) -> Future[Any]:
        return self._goals.add_obstacle(xy, client)

    def clear_obstacles(self, client: Any = None) -> Future[Any]:
        return self._goals.clear_obstacles(client)

    # ------------------------------------------------------------------ parameters

    def set_param(self, path: str, value: Any, client: Any = None) -> Future[Any] | None:
        """Validate one parameter change and post it to the simulation thread. Invalid values
        notify the client and put the control back; returns the command's future (or None)."""
        return self._history.set_values({path: value}, client)

    def set_values(self, values: Mapping[str, Any], client: Any = None) -> Future[Any] | None:
        """Validate and post a set of changes together (:meth:`LiveParams.set_values`), as one
        undoable step (:class:`studio.param_history.ParamHistory`)."""
        return self._history.set_values(values, client)

    @property
    def history(self) -> ParamHistory:
        return self._history

    @property
    def tools(self) -> ViewTools:
        return self._tools

    @property
    def replay(self) -> Replay:
        return self._replay

    @property
    def runs(self) -> RunHistory:
        return self._runs

    @property
    def video(self) -> VideoExport:
        return self._video

    @property
    def map_editor(self) -> MapEditor:
        return self._map_edit

    def shown_value(self, path: str) -> Any:
        """What a parameter's control should show (:meth:`LiveParams.shown_value`)."""
        return self._params.shown_value(path)

    def set_params(self, params: Params, client: Any = None) -> Future[Any]:
        return self._core.sim().set_params(params)

    # ------------------------------------------------------------------ tune (studio.tune)

    @property
    def sweep_running(self) -> bool:
        return self._tuner.running is not None

    @property
    def sweep_job(self) -> SweepJob | None:
        """The newest sweep (running or finished)."""
        return self._tuner.job

    @property
    def sweep_result(self) -> SweepResult | None:
        """The newest finished sweep's result."""
        return self._tuner.result

    @property
    def sweep_workers(self) -> int:
        return self._tuner.workers

    @sweep_workers.setter
    def sweep_workers(self, value: int) -> None:
        self._tuner.workers = max(1, int(value))

    def start_sweep(
        self,
        names: Sequence[str],
        rel_step: Any = 0.2,
        repeats: Any = 2,
        client: Any = None,
        rank_by: Sequence[str] | None = None,
    ) -> SweepJob | None:
        """Start a small sweep in the background (:meth:`studio.tune.Tuner.start`)."""
        return self._tuner.start(names, rel_step, repeats, client, rank_by=rank_by)

    def cancel_sweep(self, client: Any = None) -> bool:
        return self._tuner.cancel(client)

    def apply_best(self, client: Any = None) -> Future[Any] | None:
        return self._tuner.apply_best(client)

    @property
    def autotune(self) -> AutoTuner:
        """The Tune tab's Auto-tune (:class:`studio.autotune.AutoTuner`)."""
        return self._autotune

    # ------------------------------------------------------------------ bags (studio.recording)

    @property
    def recording(self) -> bool:
        return self._bags.active

    @property
    def last_recording(self) -> Future[RecordingResult | None] | None:
        """The newest stopped recording's future."""
        return self._bags.last

    def toggle_recording(self, fmt: str, client: Any = None) -> Future[Any] | None:
        return self._bags.toggle(fmt, client)

    def start_recording(self, fmt: str = "ROS 2 (mcap)", client: Any = None) -> Future[Any] | None:
        """Record every step into a bag (:meth:`studio.recording.BagRecording.start`)."""
        return self._bags.start(fmt, client)

    def stop_recording(self, client: Any = None) -> Future[RecordingResult | None] | None:
        return self._bags.stop(client)

    # ------------------------------------------------------------------ maps and files

    def entry_labels(self) -> tuple[str, ...]:
        return self._scenarios.entry_labels()

    def current_entry_label(self) -> str:
        return self._scenarios.current_entry_label()

    def load_entry(self, label: str, client: Any = None) -> bool:
        """Switch to a bundled (or previously uploaded) map / scenario by its label."""
        return self._scenarios.load_entry(label, client)

    def switch_scenario(self, sc: Scenario, entry: Entry, client: Any = None) -> bool:
        """Replace the simulator with one for ``sc`` (the current map stays on any error)."""
        return self._scenarios.switch(sc, entry, client)

    def upload_map(
        self, name: str, content: bytes, client: Any = None, *, map_semantics: str | None = None
    ) -> bool:
        """One uploaded file (:meth:`studio.file_actions.FileActions.upload_map`)."""
        return self._files.upload_map(name, content, client, map_semantics=map_semantics)

    def import_params(self, name: str, content: bytes, client: Any = None) -> Future[Any] | None:
        return self._files.import_params(name, content, client)

    def export_params(self, layout: str = "ros1", client: Any = None) -> tuple[str, bytes]:
        return self._files.export_params(layout, client)

    def export_scenario(self, client: Any = None) -> tuple[str, bytes] | None:
        return self._files.export_scenario(client)

    # ------------------------------------------------------------------ sessions

    def export_session(self, client: Any = None) -> tuple[str, bytes] | None:
        """Download the session zip (:meth:`studio.sessions.Sessions.export_session`)."""
        return self._sessions.export_session(client)

    def set_keep_params(self, choice: str) -> bool:
        """What a switch does with the tuned parameters (:data:`studio.sessions.SWITCH_CHOICES`)."""
        return self._sessions.set_keep_params(choice)

    def use_scenario_params(self, client: Any = None) -> Future[Any]:
        return self._sessions.use_scenario_params(client)


# ============================================================================================
# command-line entry


def serve(
    target: str | Path | None = None,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    export_dir: Path | str | None = None,
) -> int:
    """Run the studio until Ctrl-C / SIGTERM. Returns 0, or 2 for a bad target."""
    try:
        studio = Studio(target, host=host, port=port, export_dir=export_dir)
    except (HybridPlannerError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        return 2
    return run_until_signal(
        studio, host=host, banner=lambda: [f"Hybrid Planner Studio: {studio.url}"]
    )


__all__ = [
    "DEFAULT_SCENARIO",
    "Entry",
    "GoalResult",
    "RecordingResult",
    "RenderStats",
    "Studio",
    "SweepJob",
    "bundled_entries",
    "create_server",
    "is_loopback",
    "load_target",
    "origin_guard",
    "plan_goal",
    "request_allowed",
    "resolve_target",
    "run_until_signal",
    "serve",
    "server_url",
    "stop_server",
]

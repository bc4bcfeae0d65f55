"""The studio server: viser on loopback with an origin guard and no share tunnel, a
:class:`planner.sim.runner.SimRunner` that owns the simulator, and a ~30 Hz render loop.

Threads:

* the runner's thread owns the simulator; everything that touches it is posted with
  ``runner.call`` (viser callbacks never touch simulation state);
* the render loop reads ``runner.latest()`` and updates existing scene handles inside
  ``server.atomic()`` (see :mod:`studio.scene`);
* viser's event loop and its callback pool; callbacks validate, post and return;
* a sweep thread while a Tune-tab sweep runs (:func:`planner.tuning.sweep.execute` with local worker
  processes; progress through ``on_row``, cancel by raising KeyboardInterrupt from it);
* a bag recorder lives on the simulation thread (a step listener); a short-lived thread
  zips / delivers a finished bag.

Goal drags: each "update" is planned on the simulation thread as a bounded preview (weighted
A*, see :func:`plan_goal`) that the simulator adopts (``set_goal(plan=...)``, no second
search); the drag's "end" and a click plan once with the real parameters.

Example::

    studio = Studio("maps/scenarios/u_trap.yaml", port=0)
    studio.start()
    print(studio.url)
    ...
    studio.stop()
"""

from __future__ import annotations

import contextlib
import dataclasses
import html
import io
import ipaddress
import logging
import math
import os
import re
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import CancelledError, Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np
import viser
import websockets.asyncio.server
import yaml
from numpy.typing import NDArray

import planner
from planner.bag.record import BagRecorder
from planner.config.params import (
    Params,
    coerce_value,
    from_yaml,
    get_value,
    param_info,
    to_yaml,
    with_values,
)
from planner.errors import (
    HybridPlannerError,
    ParameterError,
    PlannerError,
    PlannerTimedOut,
    ScenarioError,
)
from planner.planning.astar import GlobalPlanner, Plan
from planner.sim.runner import SimRunner
from planner.sim.scenario import Scenario, load_scenario, save_scenario, scenario_for_map
from planner.sim.simulator import Simulator, Snapshot, planner_options
from planner.tuning.sweep import Sweep, SweepResult, describe, execute, small_sweep_around
from planner.types import Pose2D
from planner.world.obstacles import DynamicObstacleSpec
from studio import files as F
from studio import layers as L
from studio.panels import (
    BAG_FORMATS,
    TUNE_REPEATS_MAX,
    TUNE_STEP_MAX,
    TUNE_STEP_MIN,
    TUNE_TABLE_ROWS,
    Panels,
    status_markdown,
    sweep_progress_text,
    tune_table_markdown,
)
from studio.scene import Extras, Scene, ViewOptions

log = logging.getLogger(__name__)

REPO_ROOT = Path(planner.__file__).resolve().parent.parent
MAPS_DIR = REPO_ROOT / "maps"
SCENARIOS_DIR = MAPS_DIR / "scenarios"
DEFAULT_SCENARIO = SCENARIOS_DIR / "house.yaml"

RENDER_HZ = 30.0
STATUS_PERIOD = 0.2
PLOT_PERIOD = 0.25
FIELD_PERIOD = 0.1
PLOT_POINTS = 600
MAX_OBSTACLES = 50
DEFAULT_OBSTACLE = {"radius": 0.2, "half_travel": 0.75, "speed": 0.3}
# Goal-drag previews ("update" phase): weighted A* with an expansion budget, so a drag on a
# 1000 x 1000 map replans within ~50 ms; a second, greedier try if the first one runs out of
# budget. The drag's "end" (and a click) plans once with the real parameters.
PREVIEW_WEIGHT = 1.5
PREVIEW_MAX_EXPANSIONS = 80_000
PREVIEW_FALLBACK_WEIGHT = 3.0
PREVIEW_FALLBACK_EXPANSIONS = 60_000
MAX_DOWNLOAD_BYTES = 200_000_000  # larger bags stay on the server (export folder)
SWEEP_JOIN_TIMEOUT = 20.0
RECORDING_STOP_TIMEOUT = 15.0

_LOOPBACK_ORIGIN = re.compile(r"https?://(localhost|127\.0\.0\.1|\[::1\])(:\d+)?")
_LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "::1")


# ============================================================================================
# security helpers: origin guard, quiet viser banner


def is_loopback(host: str) -> bool:
    h = host.strip("[]")
    if h == "localhost":
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


def _split_host(value: str) -> str:
    """Host part of a ``Host`` header or an origin's netloc (lower case, no port/brackets)."""
    v = value.strip().lower()
    if v.startswith("["):
        return v[1 : v.find("]")] if "]" in v else v
    return v.rsplit(":", 1)[0] if v.count(":") == 1 else v


def request_allowed(origin: str | None, host_header: str | None, bind_host: str) -> bool:
    """Whether a request may reach the studio.

    Loopback binding (the default): the ``Host`` header must name a loopback host (defeats DNS
    rebinding) and a browser's ``Origin`` must be a loopback page (defeats cross-site
    websocket hijacking). Other bindings (explicit LAN use): the ``Origin``, when present,
    must be the page's own origin (same host and port as ``Host``).
    """
    host = _split_host(host_header or "")
    if is_loopback(bind_host):
        if host not in _LOOPBACK_HOSTS:
            return False
        return origin is None or _LOOPBACK_ORIGIN.fullmatch(origin.strip().lower()) is not None
    if origin is None:
        return True
    try:
        netloc = urlsplit(origin.strip()).netloc.lower()
    except ValueError:
        return False
    return bool(netloc) and netloc == (host_header or "").strip().lower()


_serve_lock = threading.Lock()


@contextlib.contextmanager
def origin_guard(bind_host: str) -> Iterator[None]:
    """While viser builds its server, wrap ``websockets.asyncio.server.serve`` so every HTTP
    and websocket request passes :func:`request_allowed` (403 otherwise)."""
    original = websockets.asyncio.server.serve

    def guarded_serve(handler: Any, *args: Any, **kwargs: Any) -> Any:
        inner = kwargs.get("process_request")

        def process_request(connection: Any, request: Any) -> Any:
            origin = request.headers.get("Origin")
            if not request_allowed(origin, request.headers.get("Host"), bind_host):
                log.warning(
                    "refused request from origin %r (Host %r)", origin, request.headers.get("Host")
                )
                return connection.respond(403, "Forbidden: foreign origin\n")
            return inner(connection, request) if inner is not None else None

        kwargs["process_request"] = process_request
        if is_loopback(bind_host):
            kwargs["origins"] = [None, _LOOPBACK_ORIGIN]
        return original(handler, *args, **kwargs)

    with _serve_lock:
        websockets.asyncio.server.serve = guarded_serve  # type: ignore[misc,assignment]
        try:
            yield
        finally:
            websockets.asyncio.server.serve = original  # type: ignore[misc]


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Swallow viser's banner / "Server stopped" prints (the studio prints its own line)."""
    with contextlib.redirect_stdout(io.StringIO()):
        yield


def create_server(host: str, port: int, *, label: str) -> viser.ViserServer:
    """The viser server of a studio (simulator or ROS): foreign origins refused
    (:func:`origin_guard`), no share link, the studio's theme, no shadows."""
    with origin_guard(host), _quiet_stdout():
        server = viser.ViserServer(host=host, port=port, verbose=False)
    try:
        server.request_share_url = lambda *a, **k: None  # type: ignore[method-assign]
        server.gui.configure_theme(
            show_share_button=False, control_width="large", brand_color=(25, 100, 255)
        )
        server.gui.set_panel_label(label)
        # a flat top-down view needs no shadows (and software WebGL is much faster without)
        server.scene.configure_default_lights(enabled=True, cast_shadow=False)
    except BaseException:
        stop_server(server)
        raise
    return server


def stop_server(server: viser.ViserServer) -> None:
    """Stop a studio's server without viser's "Server stopped" print."""
    with _quiet_stdout():
        server.stop()


# ============================================================================================
# targets and bundled entries


@dataclass(frozen=True)
class Entry:
    """One item of the map / scenario dropdown."""

    label: str
    path: Path
    kind: str  # "scenario", "map" or "upload"


def bundled_entries() -> list[Entry]:
    out = [
        Entry(f"scenario: {p.stem}", p, "scenario") for p in sorted(SCENARIOS_DIR.glob("*.yaml"))
    ]
    out += [Entry(f"map: {p.stem}", p, "map") for p in sorted(MAPS_DIR.glob("*.yaml"))]
    return out


def _looks_like_map_yaml(path: Path) -> bool:
    try:
        if path.stat().st_size > 1_000_000:
            return False
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return False
    return isinstance(doc, dict) and "image" in doc and "map" not in doc


def load_target(path: Path, *, params: Params | None = None) -> tuple[Scenario, str]:
    """A scenario YAML or a bare map YAML -> (scenario, kind). Raises HybridPlannerError."""
    p = Path(path)
    if not p.exists():
        raise ScenarioError(f"{p}: no such file")
    if p.is_dir():
        raise ScenarioError(f"{p}: is a directory, expected a map or scenario YAML")
    if p.suffix.lower() not in F.YAML_SUFFIXES:
        raise ScenarioError(f"{p}: expected a map YAML or a scenario YAML (.yaml)")
    if _looks_like_map_yaml(p):
        return scenario_for_map(p, params=params), "map"
    return load_scenario(p), "scenario"


def resolve_target(target: str | Path | None) -> tuple[Scenario, Entry]:
    path = DEFAULT_SCENARIO if target is None else Path(target)
    sc, kind = load_target(path)
    resolved = path.resolve()
    for e in bundled_entries():
        if e.path.resolve() == resolved:
            return sc, e
    return sc, Entry(f"file: {path.name}", resolved, kind)


def _goal_tuple(goal: NDArray[np.float64], yaw: float | None) -> tuple[float, ...]:
    g = (float(goal[0]), float(goal[1]))
    return g if yaw is None else (*g, float(yaw))


def ghost_params(params: Params) -> Params:
    """The pure-APF comparison: same parameters with ``follow_path`` off."""
    return dataclasses.replace(
        params, local_planner=dataclasses.replace(params.local_planner, follow_path=False)
    )


def plan_goal(s: Simulator, goal: tuple[float, float], *, preview: bool) -> tuple[Plan, float]:
    """Plan from the robot's pose to ``goal`` with ``s.planner`` (on the simulation thread).

    ``preview`` (a goal-drag "update"): a bounded search with the heuristic weight raised to
    at least :data:`PREVIEW_WEIGHT` (at most :data:`PREVIEW_MAX_EXPANSIONS` expansions), and if
    that runs out, to :data:`PREVIEW_FALLBACK_WEIGHT`; the path may be a little longer than the
    real parameters' (weighted A* stays within ``weight`` x the optimum). Otherwise the real
    options. Returns ``(plan, weight used)``; raises PlannerError.
    """
    base = s.planner
    if not preview:
        return base.create_plan(s.robot.pose, goal), base.options.weight
    o = base.options
    stages = (
        (max(o.weight, PREVIEW_WEIGHT), PREVIEW_MAX_EXPANSIONS),
        (max(o.weight, PREVIEW_FALLBACK_WEIGHT), PREVIEW_FALLBACK_EXPANSIONS),
    )
    for i, (weight, budget) in enumerate(stages):
        cap = budget if o.max_expansions <= 0 else min(budget, o.max_expansions)
        opts = dataclasses.replace(o, weight=weight, max_expansions=cap, record_expansions=False)
        try:
            return base.with_options(opts).create_plan(s.robot.pose, goal), weight
        except PlannerTimedOut:
            if i == len(stages) - 1:
                raise
    raise AssertionError("unreachable")  # pragma: no cover


# ============================================================================================
# small concurrency helpers


class LatestWins:
    """At most one command in flight; while one runs, only the newest request is kept."""

    def __init__(
        self,
        launch: Callable[[Any], Future[Any] | None],
        drop: Callable[[Any], None] | None = None,
    ) -> None:
        self._launch_fn = launch
        self._drop_fn = drop
        self._lock = threading.Lock()
        self._busy = False
        self._pending: Any = None
        self._has_pending = False

    def post(self, item: Any) -> None:
        launch = False
        dropped, has_dropped = None, False
        with self._lock:
            if self._busy:
                dropped, has_dropped = self._pending, self._has_pending
                self._pending, self._has_pending = item, True
            else:
                self._busy = launch = True
        if launch:
            self._launch(item)
        elif has_dropped and self._drop_fn is not None:
            self._drop_fn(dropped)

    def _launch(self, item: Any) -> None:
        fut = None
        try:
            fut = self._launch_fn(item)
        finally:
            if fut is None:
                self._next()
        if fut is not None:
            fut.add_done_callback(lambda _f: self._next())

    def _next(self) -> None:
        with self._lock:
            if not self._has_pending:
                self._busy = False
                return
            item, self._pending, self._has_pending = self._pending, None, False
        self._launch(item)

    @property
    def busy(self) -> bool:
        with self._lock:
            return self._busy


class _Slot:
    """One in-flight query of the render loop."""

    def __init__(self) -> None:
        self.future: Future[Any] | None = None
        self.tag: Any = None

    @property
    def free(self) -> bool:
        return self.future is None

    def post(self, fut: Future[Any], tag: Any = None) -> None:
        self.future, self.tag = fut, tag

    def take(self) -> tuple[bool, Any, Any]:
        """(done, result or None, tag); the slot frees up once done."""
        f = self.future
        if f is None or not f.done():
            return False, None, None
        self.future = None
        if f.cancelled() or f.exception() is not None:
            if not f.cancelled():
                log.debug("studio query failed: %r", f.exception())
            return True, None, self.tag
        return True, f.result(), self.tag


@dataclass
class GoalResult:
    ok: bool
    goal: tuple[float, float]
    message: str = ""
    path: NDArray[np.float64] | None = None
    plan_version: int = -1
    planning_time: float = 0.0
    latency: float = 0.0  # posting -> result on the simulation thread (s)
    approximate: bool = False  # a drag preview planned with a raised heuristic weight
    weight: float = 0.0  # the heuristic weight the path was planned with
    adopted_version: int = -1  # the simulator's plan_version once it adopted this path


@dataclass
class SweepJob:
    """One Tune-tab sweep, run by a background thread."""

    names: tuple[str, ...]
    rel_step: float
    repeats: int
    client: Any = None
    sweep: Sweep | None = None
    out_dir: Path | None = None
    total: int = 0
    done: int = 0
    started: float = dataclasses.field(default_factory=time.perf_counter)
    cancel: threading.Event = dataclasses.field(default_factory=threading.Event)
    finished: threading.Event = dataclasses.field(default_factory=threading.Event)
    thread: threading.Thread | None = None
    result: SweepResult | None = None
    error: str | None = None


@dataclass(frozen=True)
class RecordingResult:
    """A finished recording: ``path`` where it was saved (None without an export folder),
    the download's file name, messages per topic and the simulation steps recorded."""

    path: Path | None
    filename: str
    counts: dict[str, int]
    steps: int


@dataclass(eq=False)
class Recording:
    """A bag being recorded. ``active``, ``steps`` and ``last_key`` belong to the simulation
    thread (the step listener)."""

    recorder: BagRecorder | None  # opened on the simulation thread
    label: str
    client: Any = None
    steps: int = 0
    last_key: tuple[int, float] | None = None
    active: bool = True
    listener: Callable[[Snapshot], None] | None = None
    future: Future[RecordingResult | None] = dataclasses.field(default_factory=Future)


@dataclass
class RenderStats:
    """Render-loop timing (for the benchmark)."""

    frames: int = 0
    started: float = 0.0
    frame_times: deque[float] = dataclasses.field(default_factory=lambda: deque(maxlen=600))
    frame_starts: deque[float] = dataclasses.field(default_factory=lambda: deque(maxlen=600))
    goal_latencies: deque[float] = dataclasses.field(default_factory=lambda: deque(maxlen=600))

    def rate(self) -> float:
        s = list(self.frame_starts)
        if len(s) < 2:
            return 0.0
        return (len(s) - 1) / (s[-1] - s[0])


# ============================================================================================
# the studio


def server_url(host: str, port: int) -> str:
    """The URL a browser on this machine opens for a server bound to ``host``:``port``."""
    h = host
    if h in ("0.0.0.0", "", "::"):
        h = "127.0.0.1"
    if ":" in h:
        h = f"[{h}]"
    return f"http://{h}:{port}"


class Studio:
    """Hybrid Planner Studio: one viser server, one simulation runner, one render loop.

    Args:
        target: a scenario YAML, a bare map YAML, or None for the bundled house scenario.
        host: bind address (loopback by default; anything else exposes the studio).
        port: TCP port (0 picks a free one; a busy port moves to the next free one).
        export_dir: if given, exports are also saved there (atomically, sanitised names).
        real_time_factor: initial simulation speed (0.5 to 20 in the GUI).
        max_upload_bytes: uploads larger than this are refused.

    Raises:
        HybridPlannerError: the target cannot be loaded (the message says why).
    """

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
        self.host = str(host)
        self._requested_port = int(port)
        self.export_dir = Path(export_dir).expanduser().resolve() if export_dir else None
        self.real_time_factor = rtf
        self.max_upload_bytes = int(max_upload_bytes)
        self.scenario, entry = resolve_target(target)
        self._entries: list[Entry] = bundled_entries()
        if entry not in self._entries:
            self._entries.insert(0, entry)
        self._entry = entry
        self.view = ViewOptions()
        self.server: viser.ViserServer | None = None
        self.runner: SimRunner | None = None
        self.scene: Scene | None = None
        self.panels: Panels | None = None
        self.messages: deque[str] = deque(maxlen=50)
        self.last_download: tuple[str, bytes] | None = None
        self.last_saved: Path | None = None
        self.stats = RenderStats()
        self._frame_lock = threading.RLock()
        self._state_lock = threading.Lock()
        self._stop_evt = threading.Event()
        self._render_thread: threading.Thread | None = None
        self._started = False
        self._stopped = False
        self._generation = 0
        self._tmpdir: Path | None = None
        self._pending_uploads: dict[Any, tuple[str, bytes]] = {}
        self._pending_params: dict[str, int] = {}
        self._requested: dict[str, Any] = {}  # last valid value posted per parameter
        # render-loop state
        self._synced_params: Params | None = None
        self._last_version = -1
        self._view_dirty = True
        self._preview: GoalResult | None = None
        self._preview_gen = -1
        self._dragging = False
        self._gizmo_goal: tuple[float, float] | None = None
        self._costmap_slot = _Slot()
        self._plot_slot = _Slot()
        self._ghost_slot = _Slot()
        self._expand_slot = _Slot()
        self._expand_key: Any = None
        self._ghost_snap: Snapshot | None = None
        self._ghost_sim: Simulator | None = None  # touched only on the simulation thread
        self._expand_planner: tuple[Any, GlobalPlanner] | None = None  # simulation thread
        self._costmap: tuple[Any, NDArray[np.uint8]] | None = None
        self._field: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self._last_status = 0.0
        self._last_plot = 0.0
        self._last_field = 0.0
        self._goal_queue = LatestWins(self._launch_goal, self._drop_goal)
        self._last_goal: GoalResult | None = None
        # Tune tab: at most one sweep at a time (local worker processes)
        self.sweep_workers = max(1, min(2, (os.cpu_count() or 1) - 1))
        self._sweep_job: SweepJob | None = None
        self.sweep_job: SweepJob | None = None  # the newest one (running or finished)
        self.sweep_result: SweepResult | None = None  # the newest finished one
        # bag recording
        self._recording: Recording | None = None
        self.last_recording: Future[RecordingResult | None] | None = None

    # ------------------------------------------------------------------ lifecycle

    @property
    def port(self) -> int:
        if self.server is None:
            return self._requested_port
        return int(self.server.get_port())

    @property
    def url(self) -> str:
        return server_url(self.host, self.port)

    def start(self) -> Studio:
        if self._started:
            raise RuntimeError("studio already started")
        self._started = True
        if self.export_dir is not None:
            self.export_dir.mkdir(parents=True, exist_ok=True)
        self._tmpdir = Path(tempfile.mkdtemp(prefix="hybrid-planner-studio-"))
        server = create_server(self.host, self._requested_port, label="Hybrid Planner Studio")
        self.server = server
        try:
            self._install_upload_cap()

            @server.on_client_disconnect
            def _(client: viser.ClientHandle) -> None:
                self._pending_uploads.pop(client.client_id, None)

            sim = self.scenario.make_simulator()
            self.runner = SimRunner(sim, real_time_factor=self.real_time_factor)
            self.scene = Scene(server)
            self.scene.set_map(self.scenario.map.grid)
            self._set_camera(self.scenario)
            self.panels = Panels(self)
            self._wire_scene()
            self.runner.start()
            self._render_thread = threading.Thread(
                target=self._render_loop, name="studio-render", daemon=True
            )
            self._render_thread.start()
        except BaseException:
            self.stop()
            raise
        return self

    def stop(self) -> None:
        """Stop the render loop, then the runner (joined), then the server. Idempotent."""
        if self._stopped:
            return
        self._stopped = True
        self._stop_evt.set()
        t = self._render_thread
        if t is not None and t is not threading.current_thread():
            t.join(5.0)
        job = self._sweep_job
        if job is not None:
            job.cancel.set()
            if job.thread is not None and job.thread is not threading.current_thread():
                job.thread.join(SWEEP_JOIN_TIMEOUT)
        if self.runner is not None:
            fut = self.stop_recording(None)
            if fut is not None:
                try:
                    fut.result(RECORDING_STOP_TIMEOUT)
                except (CancelledError, TimeoutError):
                    log.warning("the recording did not finish in time")
            self.runner.stop()
        if self.server is not None:
            stop_server(self.server)
        if self._tmpdir is not None:
            shutil.rmtree(self._tmpdir, ignore_errors=True)

    def __enter__(self) -> Studio:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def closing(self) -> bool:
        return self._stopped

    def _install_upload_cap(self) -> None:
        """Refuse an oversized upload as soon as its size is announced (viser itself buffers
        any size); the callbacks check the size again."""
        assert self.server is not None
        try:
            from viser import _messages

            states = self.server.gui._current_file_upload_states  # internal (viser 1.1)
            ws = self.server._websock_server  # internal (viser 1.1)
        except AttributeError:
            log.warning("viser internals changed: upload size is checked after the upload only")
            return

        def on_start(client_id: Any, message: Any) -> None:
            if message.size_bytes <= self.max_upload_bytes:
                return
            states.pop(message.transfer_uuid, None)
            client = self.server.get_clients().get(client_id) if self.server else None
            self.notify(
                client,
                "Upload refused",
                f"{F.base_name(message.filename)}: {message.size_bytes:,} bytes is more than the "
                f"upload limit of {self.max_upload_bytes:,} bytes",
                error=True,
            )

        ws.register_handler(_messages.FileTransferStartUpload, on_start)

    # ------------------------------------------------------------------ helpers

    def _runner(self) -> SimRunner:
        assert self.runner is not None, "studio not started"
        return self.runner

    def current_params(self) -> Params:
        if self.runner is None:
            return self.scenario.params
        return self.runner.params

    def runner_rtf(self) -> float:
        return self._runner().real_time_factor

    def notify(self, client: Any, title: str, body: str, *, error: bool = False) -> None:
        """A notification to the client that caused it (and the status panel's message list)."""
        self.messages.append(f"{title}: {body}")
        (log.info if not error else log.warning)("%s: %s", title, body)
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
        except Exception:  # the client may be gone
            log.debug("notification to a closed client dropped")

    def _set_camera(self, sc: Scenario) -> None:
        assert self.server is not None
        g = sc.map.grid.geometry
        cx, cy, wm, hm = L.map_extent(g.width, g.height, g.resolution, g.origin_x, g.origin_y)
        fov = math.radians(45.0)
        t = math.tan(0.5 * fov)
        aspect = 1.6  # a typical browser window
        # fit the map (10 % margin) into the ~70 % of the window left of the control panel
        h = max(1.1 * hm / (2.0 * t), 1.1 * wm / (2.0 * t * aspect * 0.68), 1.0)
        # ... by looking at a point right of the map centre
        cx_view = cx + 0.15 * (2.0 * h * t * aspect)
        pos, look = (cx_view, cy, h), (cx_view, cy, 0.0)
        cam = self.server.initial_camera
        cam.position = pos
        cam.look_at = look
        cam.up = (0.0, 1.0, 0.0)
        cam.fov = fov
        for client in self.server.get_clients().values():
            try:
                client.camera.position = pos
                client.camera.look_at = look
            except Exception:
                log.debug("camera update for a closed client dropped")

    # ------------------------------------------------------------------ scene interaction

    def _wire_scene(self) -> None:
        assert self.server is not None and self.scene is not None
        gizmo = self.scene.goal_gizmo

        @gizmo.on_update
        def _(event: Any) -> None:
            if self.closing:
                return
            x, y = float(event.target.position[0]), float(event.target.position[1])
            phase = getattr(event, "phase", "update")
            if phase == "start":
                self._dragging = True
                return
            final = phase == "end"
            if final:
                self._dragging = False
            self.request_goal((x, y), client=event.client, final=final)

        @self.server.scene.on_click()
        def _(event: Any) -> None:
            if self.closing:
                return
            xy = L.ray_ground_intersection(event.ray_origin, event.ray_direction)
            if xy is None:
                return
            self.handle_click(xy, event.client)

    def _in_map(self, xy: tuple[float, float]) -> bool:
        return bool(self.scenario.map.grid.geometry.contains_world(np.asarray(xy, np.float64)))

    def handle_click(self, xy: tuple[float, float], client: Any = None) -> Future[Any] | None:
        """A click on the map at ``xy`` (world metres): acts per the "click sets" mode."""
        mode = self.panels.click_mode.value if self.panels is not None else "goal"
        if not self._in_map(xy):
            self.notify(
                client,
                "Outside the map",
                f"({xy[0]:.2f}, {xy[1]:.2f}) is outside the map",
                error=True,
            )
            return None
        if mode == "start":
            return self.set_start(xy, client)
        if mode == "obstacle":
            return self.add_obstacle(xy, client)
        return self.request_goal(xy, client=client, final=True)

    def request_goal(
        self, xy: tuple[float, float], *, client: Any = None, final: bool = True
    ) -> Future[GoalResult]:
        """Plan to ``xy`` on the simulation thread and, if a path exists, make it the goal
        (the drag/click code path; at most one in flight, the latest request wins). The
        returned future resolves when this request was applied or superseded."""
        fut: Future[GoalResult] = Future()
        x, y = float(xy[0]), float(xy[1])
        if not (math.isfinite(x) and math.isfinite(y)):
            fut.set_result(GoalResult(False, (x, y), "the goal must be a finite position"))
            return fut
        self._goal_queue.post((x, y, client, final, fut, time.perf_counter(), self._generation))
        return fut

    @staticmethod
    def _drop_goal(item: Any) -> None:
        x, y, _client, _final, outer, _t, _gen = item
        outer.set_result(GoalResult(False, (x, y), "superseded by a newer goal"))

    def _launch_goal(self, item: Any) -> Future[Any] | None:
        x, y, client, final, outer, t_post, gen = item
        if self.closing or self.runner is None:
            outer.cancel()
            return None

        def fn(s: Simulator) -> GoalResult:
            t0 = time.perf_counter()
            try:
                plan, weight = plan_goal(s, (x, y), preview=not final)
            except PlannerError as exc:
                return GoalResult(False, (x, y), f"{type(exc).__name__}: {exc}")
            pv = s.plan_version
            # the simulator adopts this plan instead of planning the same goal again
            s.set_goal(_goal_tuple(np.array([x, y]), s.goal_yaw), plan=plan)
            return GoalResult(
                True,
                (x, y),
                "",
                plan.path,
                pv,
                time.perf_counter() - t0,
                approximate=weight > s.planner.options.weight,
                weight=weight,
                adopted_version=s.plan_version,
            )

        inner = self.runner.call(fn)

        def done(f: Future[Any]) -> None:
            if f.cancelled():
                outer.cancel()
                return
            exc = f.exception()
            if exc is not None:
                res = GoalResult(False, (x, y), f"{type(exc).__name__}: {exc}")
            else:
                res = f.result()
            self._goal_done(res, client, final, gen, t_post)
            outer.set_result(res)

        inner.add_done_callback(done)
        return inner

    def _goal_done(
        self, res: GoalResult, client: Any, final: bool, gen: int, t_post: float
    ) -> None:
        if gen != self._generation:
            return
        if res.ok and res.path is not None:
            with self._state_lock:
                self._preview = res
                self._preview_gen = gen
                self._last_goal = res
            if self.scene is not None:
                self.scene.show_path(res.path)
            # posting -> path handle updated (the server side of a drag step)
            res.latency = time.perf_counter() - t_post
            self.stats.goal_latencies.append(res.latency)
            if final:
                self._gizmo_goal = None  # re-place the gizmo on the goal
        elif final:
            self.notify(client, "Goal not set", res.message, error=True)
            self._gizmo_goal = None  # snap the gizmo back to the goal in force

    def set_start(self, xy: tuple[float, float], client: Any = None) -> Future[Any]:
        x, y = float(xy[0]), float(xy[1])

        def fn(s: Simulator) -> str:
            if not bool(s.planner.is_traversable(np.array([x, y]))):
                return f"start ({x:.2f}, {y:.2f}) is inside an obstacle or its inflation"
            s.set_start(Pose2D(x, y, s.start.theta))
            return ""

        fut = self._runner().call(fn)

        def done(f: Future[Any]) -> None:
            if f.cancelled():
                return
            msg = f.result() if f.exception() is None else str(f.exception())
            if msg:
                self.notify(client, "Start not set", msg, error=True)

        fut.add_done_callback(done)
        return fut

    def add_obstacle(self, xy: tuple[float, float], client: Any = None) -> Future[Any]:
        x, y = float(xy[0]), float(xy[1])
        d = DEFAULT_OBSTACLE
        spec = DynamicObstacleSpec(
            radius=d["radius"],
            waypoints=((x - d["half_travel"], y), (x + d["half_travel"], y)),
            speed=d["speed"],
            loop=False,
        )

        def fn(s: Simulator) -> str:
            if len(s.obstacles) >= MAX_OBSTACLES:
                return f"at most {MAX_OBSTACLES} dynamic obstacles"
            s.set_obstacles(s.obstacles.with_added(spec))
            return ""

        fut = self._runner().call(fn)

        def done(f: Future[Any]) -> None:
            if not f.cancelled() and f.exception() is None and f.result():
                self.notify(client, "Obstacle not added", f.result(), error=True)

        fut.add_done_callback(done)
        return fut

    def clear_obstacles(self, client: Any = None) -> Future[Any]:
        return self._runner().call(lambda s: s.set_obstacles(s.obstacles.cleared()))

    # ------------------------------------------------------------------ run controls

    def play(self) -> Future[Any]:
        """Resume (a finished run restarts from the start)."""
        r = self._runner()
        r.call(lambda s: s.reset() if s.done else None)
        return r.resume()

    def pause(self) -> Future[Any]:
        return self._runner().pause()

    def step(self) -> Future[Any]:
        """Pause and advance one control period."""
        r = self._runner()
        r.pause()
        return r.step(1)

    def reset(self, client: Any = None) -> Future[Any]:
        self.stop_recording(client)  # finalised before the run restarts
        with self._state_lock:
            self._preview = None
        return self._runner().reset()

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
        self._runner().set_real_time_factor(v)
        return True

    def set_view(self, attr: str, value: bool) -> None:
        if not hasattr(self.view, attr):
            return
        setattr(self.view, attr, bool(value))
        self._view_dirty = True
        if attr == "ghost" and not value and self.runner is not None:
            self.runner.call(self._drop_ghost)
        if attr == "expansions":
            self._expand_key = None

    # ------------------------------------------------------------------ parameters

    def set_param(self, path: str, value: Any, client: Any = None) -> Future[Any] | None:
        """Validate one parameter change and post it to the simulation thread. Invalid values
        notify the client and put the control back; returns the command's future (or None)."""
        return self.set_values({path: value}, client)

    def set_values(self, values: Mapping[str, Any], client: Any = None) -> Future[Any] | None:
        """Validate a set of parameter changes together (cross-field rules included) and post
        them as one command (the path of every slider change and of *Apply best*). Invalid
        values notify the client and put the controls back; returns the command's future."""
        if self.closing:
            return None
        values = dict(values)
        paths = list(values)
        try:
            with_values(self.current_params(), values)
        except ParameterError as exc:
            self.notify(client, "Invalid parameter", str(exc), error=True)
            if self.panels is not None:
                for path in paths:
                    if path in self.panels.params:
                        self.panels.revert_param(path)
            return None
        with self._state_lock:
            for path in paths:
                self._pending_params[path] = self._pending_params.get(path, 0) + 1
                self._requested[path] = values[path]

        def fn(s: Simulator) -> Any:
            return s.set_params(with_values(s.params, values))

        fut = self._runner().call(fn)

        def done(f: Future[Any]) -> None:
            with self._state_lock:
                for path in paths:
                    n = self._pending_params.get(path, 1) - 1
                    if n <= 0:
                        self._pending_params.pop(path, None)
                    else:
                        self._pending_params[path] = n
            if f.cancelled():
                return
            exc = f.exception()
            if exc is not None:
                self.notify(client, "Invalid parameter", str(exc), error=True)
                if self.panels is not None and not self.closing:
                    for path in paths:
                        if path in self.panels.params:
                            self.panels.revert_param(path)

        fut.add_done_callback(done)
        return fut

    def shown_value(self, path: str) -> Any:
        """What a parameter's control should show: the newest value still on its way to the
        simulator, else the value in force (so reverting never shows a stale value)."""
        with self._state_lock:
            if self._pending_params.get(path, 0) > 0 and path in self._requested:
                return coerce_value(param_info(path), self._requested[path])
        return get_value(self.current_params(), path)

    def set_params(self, params: Params, client: Any = None) -> Future[Any]:
        return self._runner().set_params(params)

    def import_params(self, name: str, content: bytes, client: Any = None) -> Future[Any] | None:
        """Restore parameters from an uploaded ROS 1 / ROS 2 YAML (over the current values)."""
        try:
            F.check_size(name, content, min(self.max_upload_bytes, F.MAX_PARAMS_BYTES))
            new = from_yaml(content, base=self.current_params(), source=F.base_name(name))
        except HybridPlannerError as exc:
            self.notify(client, "Parameters not imported", str(exc), error=True)
            return None
        fut = self._runner().set_params(new)

        def done(f: Future[Any]) -> None:
            if f.cancelled():
                return
            if f.exception() is not None:
                self.notify(client, "Parameters not imported", str(f.exception()), error=True)
            else:
                self.notify(client, "Parameters imported", F.base_name(name))

        fut.add_done_callback(done)
        return fut

    # ------------------------------------------------------------------ tune: sweeps

    @property
    def sweep_running(self) -> bool:
        return self._sweep_job is not None

    def start_sweep(
        self,
        names: Sequence[str],
        rel_step: Any = 0.2,
        repeats: Any = 2,
        client: Any = None,
    ) -> SweepJob | None:
        """Start a small sweep around the current parameters on the current scenario, in a
        background thread (returns at once; None if refused). Progress, the ranked table and
        *Apply best* appear in the Tune tab; ``job.finished`` is set at the end."""
        if self.closing:
            return None
        err = ""
        try:
            step = float(rel_step)
        except (TypeError, ValueError):
            step = math.nan
        try:
            reps = float(repeats)
        except (TypeError, ValueError):
            reps = math.nan
        picked = tuple(str(n) for n in names)
        if not picked:
            err = "tick at least one parameter to sweep"
        elif not (math.isfinite(step) and TUNE_STEP_MIN - 1e-9 <= step <= TUNE_STEP_MAX + 1e-9):
            err = (
                f"the relative step must be {TUNE_STEP_MIN:g} to {TUNE_STEP_MAX:g}, "
                f"got {rel_step!r}"
            )
        elif not (math.isfinite(reps) and reps == int(reps) and 1 <= reps <= TUNE_REPEATS_MAX):
            err = f"repeats must be a whole number 1 to {TUNE_REPEATS_MAX}, got {repeats!r}"
        if err:
            self.notify(client, "Sweep not started", err, error=True)
            return None
        job = SweepJob(picked, step, int(reps), client)
        with self._state_lock:
            if self._sweep_job is not None:
                busy = True
            else:
                busy = False
                self._sweep_job = self.sweep_job = job
        if busy:
            self.notify(client, "Sweep not started", "a sweep is already running", error=True)
            return None
        if self.panels is not None:
            self.panels.set_sweep_running(True)
            self.panels.set_sweep_progress(0.0, "**preparing** the sweep...")
            self.panels.set_sweep_table("", can_apply=False)
        job.thread = threading.Thread(
            target=self._sweep_main, args=(job,), name="studio-sweep", daemon=True
        )
        job.thread.start()
        return job

    def cancel_sweep(self, client: Any = None) -> bool:
        """Interrupt the running sweep: runs in progress finish, the rest are dropped and the
        finished ones are ranked. False if no sweep runs."""
        job = self._sweep_job
        if job is None:
            return False
        job.cancel.set()
        if self.panels is not None:
            self.panels.cancel_sweep.disabled = True
            self._sweep_progress(job)
        return True

    def apply_best(self, client: Any = None) -> Future[Any] | None:
        """Set the swept parameters to the newest sweep's best combination (validated like a
        slider change; every control follows)."""
        res = self.sweep_result
        best = res.best if res is not None else None
        if res is None or best is None:
            self.notify(client, "Nothing to apply", "run a sweep first", error=True)
            return None
        combo = res.sweep.combos[int(best["combo"])]
        fut = self.set_values(dict(combo), client)
        if fut is None:
            return None

        def done(f: Future[Any]) -> None:
            if not f.cancelled() and f.exception() is None:
                self.notify(client, "Applied best", describe(combo))

        fut.add_done_callback(done)
        return fut

    def _sweep_scenario_path(self, sc: Scenario) -> Path:
        """The scenario file the sweep runs: the loaded one if start, goal and obstacles are
        unchanged, else ``sc`` saved into a temporary folder (uploads, bare maps, edits)."""
        src = self.scenario
        if (
            self._entry.kind == "scenario"
            and src.path is not None
            and src.path.is_file()
            and src.map_path == sc.map_path
            and (src.start, tuple(src.goal), tuple(src.obstacles))
            == (sc.start, tuple(sc.goal), tuple(sc.obstacles))
        ):
            return src.path
        assert self._tmpdir is not None
        folder = Path(tempfile.mkdtemp(prefix="sweep-scenario-", dir=self._tmpdir))
        return save_scenario(sc, folder / F.sanitize_filename(f"{sc.name}.yaml"))

    def _sweep_out_dir(self, name: str) -> Path:
        assert self._tmpdir is not None
        root = self.export_dir if self.export_dir is not None else self._tmpdir / "sweeps"
        root.mkdir(parents=True, exist_ok=True)
        out = F.unique_target(root, f"sweep_{name}_{time.strftime('%Y%m%d-%H%M%S')}")
        out.mkdir()
        return out

    def _sweep_progress(self, job: SweepJob) -> None:
        if self.panels is None or self.closing:
            return
        state = "cancelling" if job.cancel.is_set() else "running"
        frac = job.done / job.total if job.total else 0.0
        elapsed = time.perf_counter() - job.started
        text = sweep_progress_text(job.done, job.total, elapsed, state=state)
        if state == "cancelling":
            text += " (the runs in progress finish first)"
        self.panels.set_sweep_progress(frac, text)

    def _sweep_main(self, job: SweepJob) -> None:
        try:
            sc = self.current_scenario(timeout=10.0)
            if job.cancel.is_set():
                return
            sweep = small_sweep_around(
                sc.params,
                self._sweep_scenario_path(sc),
                names=job.names,
                rel_step=job.rel_step,
                repeats=job.repeats,
            )
            job.sweep, job.total = sweep, sweep.total_runs
            job.out_dir = self._sweep_out_dir(sc.name)
            job.started = time.perf_counter()
            self._sweep_progress(job)

            def on_row(_row: Any) -> None:
                job.done += 1
                self._sweep_progress(job)
                if job.cancel.is_set():
                    raise KeyboardInterrupt  # execute() stops cleanly and keeps the rows

            if job.cancel.is_set():
                return
            job.result = execute(
                sweep,
                out_dir=job.out_dir,
                workers=max(1, min(self.sweep_workers, sweep.total_runs)),
                progress=None,
                on_row=on_row,
            )
        except (CancelledError, TimeoutError):
            job.error = "the simulator did not answer (busy or stopping)"
        except (HybridPlannerError, OSError) as exc:
            job.error = str(exc)
        except Exception as exc:
            log.exception("sweep failed")
            job.error = f"{type(exc).__name__}: {exc}"
        finally:
            try:
                self._sweep_finished(job)
            finally:
                job.finished.set()

    def _sweep_finished(self, job: SweepJob) -> None:
        with self._state_lock:
            if self._sweep_job is job:
                self._sweep_job = None
        res = job.result
        if res is not None:
            self.sweep_result = res
        if self.closing:
            return
        panels = self.panels
        elapsed = time.perf_counter() - job.started
        if job.error is not None:
            if panels is not None:
                panels.set_sweep_running(False)
                panels.set_sweep_progress(0.0, f"**failed**: {html.escape(job.error)}")
            self.notify(job.client, "Sweep failed", job.error, error=True)
            return
        if res is None:  # cancelled before any run started
            if panels is not None:
                panels.set_sweep_running(False)
                panels.set_sweep_progress(0.0, "**cancelled** before any run")
            self.notify(job.client, "Sweep cancelled", "no run was started")
            return
        state = "cancelled" if res.interrupted else "done"
        best = res.best
        text = sweep_progress_text(len(res.rows), res.total, elapsed, state=state)
        where = (
            f"results in {res.out_dir}"
            if self.export_dir is not None
            else "results in a temporary folder (start the studio with an export folder to keep "
            "them)"
        )
        if panels is not None:
            table = tune_table_markdown(res.summary, res.sweep.swept, limit=TUNE_TABLE_ROWS)
            head = ""
            if best is not None:
                combo = describe(res.sweep.combos[best["combo"]])
                rate = 100 * float(best["success_rate"])
                head = f"**Best**: combination {best['combo']} ({combo}), success {rate:.0f}%\n\n"
            panels.set_sweep_running(False)
            panels.set_sweep_progress(len(res.rows) / res.total if res.total else 1.0, text)
            panels.set_sweep_table(
                html.escape(head, quote=False) + table + f"\n\n{html.escape(where)}\n",
                can_apply=best is not None,
            )
        body = f"{len(res.rows)} of {res.total} runs in {res.wall_time:.1f} s"
        if best is not None:
            body += f"; best: {describe(res.sweep.combos[best['combo']])}"
        self.notify(job.client, f"Sweep {state}", f"{body}; {where}")

    # ------------------------------------------------------------------ bag recording

    @property
    def recording(self) -> bool:
        return self._recording is not None

    def toggle_recording(self, fmt: str, client: Any = None) -> Future[Any] | None:
        """The Record button: start recording in ``fmt`` or stop the recording."""
        if self._recording is not None:
            return self.stop_recording(client)
        return self.start_recording(fmt, client)

    def start_recording(self, fmt: str = "ROS 2 (mcap)", client: Any = None) -> Future[Any] | None:
        """Record every simulation step into a bag (``fmt``: a :data:`BAG_FORMATS` label or a
        storage, ``mcap``, ``sqlite3`` or ``ros1``) until :meth:`stop_recording`. The bag goes
        into the export folder (or a temporary one) under a new name. Returns the future of
        opening the bag and recording the current state (None if refused).

        The recorder lives on the simulation thread: it is opened, written and closed there
        (an sqlite3 bag may only be used by the thread that opened it)."""
        if self.closing or self.runner is None:
            return None
        storage = BAG_FORMATS.get(fmt, fmt if fmt in BAG_FORMATS.values() else None)
        if storage is None:
            self.notify(client, "Recording not started", f"unknown bag format {fmt!r}", error=True)
            return None
        assert self._tmpdir is not None
        folder = self.export_dir if self.export_dir is not None else self._tmpdir / "bags"
        name = f"{self.scenario.name}_{time.strftime('%Y%m%d-%H%M%S')}"
        if storage == "ros1":
            name += ".bag"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            target = F.unique_target(folder, name)
        except (HybridPlannerError, OSError) as exc:
            self.notify(client, "Recording not started", str(exc), error=True)
            return None
        rec = Recording(None, target.name, client)
        with self._state_lock:
            taken = self._recording is not None
            if not taken:
                self._recording = rec
        if taken:
            self.notify(client, "Recording not started", "already recording", error=True)
            return None
        rec.listener = lambda snap: self._record_step(rec, snap)
        if self.panels is not None:
            self.panels.set_recording(True)

        def open_bag(s: Simulator) -> None:
            rec.recorder = BagRecorder(target, storage=storage)
            # the state when recording starts (a step since the listener was added is in it)
            self._record_step(rec, s.snapshot)

        runner = self._runner()
        runner.add_step_listener(rec.listener)  # skips steps until the bag is open
        fut = runner.call(open_bag)

        def opened(f: Future[Any]) -> None:
            if f.cancelled():
                return
            exc = f.exception()
            if exc is not None:
                rec.active = False
                self._recording_failed(rec, exc, title="Recording not started")
            else:
                self.notify(client, "Recording", f"{rec.label} ({storage})")

        fut.add_done_callback(opened)
        return fut

    def _record_step(self, rec: Recording, snap: Snapshot) -> None:
        """Step listener (simulation thread)."""
        recorder = rec.recorder
        if not rec.active or recorder is None:
            return
        try:
            recorder.record(snap)
        except Exception as exc:  # BagError or anything else: drop the recording
            rec.active = False
            recorder.abort()
            self._recording_failed(rec, exc)
            return
        key = (int(snap.step), float(snap.t))
        if key != rec.last_key:
            rec.steps += 1
            rec.last_key = key

    def _recording_failed(
        self, rec: Recording, exc: BaseException, *, title: str = "Recording failed"
    ) -> None:
        with self._state_lock:
            mine = self._recording is rec
            if mine:
                self._recording = None
        if mine and self.panels is not None and not self.closing:
            self.panels.set_recording(False)
        if rec.listener is not None and self.runner is not None:
            self.runner.remove_step_listener(rec.listener)
        self.notify(rec.client, title, f"{exc}; nothing was saved", error=True)
        if not rec.future.done():
            rec.future.set_result(None)

    def stop_recording(self, client: Any = None) -> Future[RecordingResult | None] | None:
        """Stop recording: the bag is closed on the simulation thread (every step so far is in
        it, none after), then saved in the export folder and offered as a download (a ROS 2
        bag folder zipped) by a background thread. None if not recording; the future
        resolves with the :class:`RecordingResult` (None if the recording failed)."""
        with self._state_lock:
            rec, self._recording = self._recording, None
        if rec is None:
            return None
        self.last_recording = rec.future
        if self.panels is not None and not self.closing:
            self.panels.set_recording(False)
        runner = self._runner()

        def close_bag(_s: Simulator) -> Path | None:
            rec.active = False
            recorder = rec.recorder
            if recorder is None or recorder.closed:  # never opened, or failed (notified)
                return None
            return recorder.close()

        fut = runner.call(close_bag)
        if rec.listener is not None:
            runner.remove_step_listener(rec.listener)
        who = client if client is not None else rec.client

        def closed(f: Future[Any]) -> None:
            threading.Thread(
                target=self._finish_recording, args=(rec, who, f), name="studio-bag", daemon=True
            ).start()

        fut.add_done_callback(closed)
        return rec.future

    def _finish_recording(self, rec: Recording, client: Any, closed: Future[Any]) -> None:
        result: RecordingResult | None = None
        try:
            if closed.cancelled():  # the simulation thread stopped first
                if rec.recorder is not None:
                    rec.recorder.abort()
                self.notify(client, "Recording lost", "the studio stopped first", error=True)
                return
            exc = closed.exception()
            if exc is not None:
                self.notify(client, "Recording failed", str(exc), error=True)
                return
            path = closed.result()
            if path is None or rec.recorder is None:
                return
            counts = {t: n for t, n in rec.recorder.counts.items() if n}
            saved = self.export_dir is not None
            name, note = path.name, ""
            try:
                name, data = F.download_of(path, max_bytes=MAX_DOWNLOAD_BYTES)
            except (OSError, F.UploadError) as err:
                data, note = None, f" (not downloaded: {err})"
            if data is not None:
                self.last_download = (name, data)
                if client is not None:
                    try:
                        client.send_file_download(name, data, save_immediately=True)
                    except Exception:
                        log.debug("download to a closed client dropped")
                if not saved and path.is_dir():  # delivered: drop the temporary copy
                    shutil.rmtree(path, ignore_errors=True)
                elif not saved:
                    path.unlink(missing_ok=True)
            where = f"saved {path}" if saved else f"downloaded as {name}"
            topics = ", ".join(f"{t} {n}" for t, n in counts.items())
            self.notify(
                client,
                "Recording saved" if saved else "Recording finished",
                f"{where}{note}: {rec.steps} step{'s' if rec.steps != 1 else ''}; "
                f"messages: {topics}",
            )
            result = RecordingResult(path if saved else None, name, counts, rec.steps)
        except Exception as err:
            log.exception("finishing the recording failed")
            self.notify(client, "Recording failed", f"{type(err).__name__}: {err}", error=True)
        finally:
            if not rec.future.done():
                rec.future.set_result(result)

    # ------------------------------------------------------------------ exports

    def _deliver(self, client: Any, filename: str, data: bytes) -> None:
        self.last_download = (filename, data)
        if client is not None:
            try:
                client.send_file_download(filename, data, save_immediately=True)
            except Exception:
                log.debug("download to a closed client dropped")
        if self.export_dir is not None:
            try:
                path = F.save_export(self.export_dir, filename, data)
            except (OSError, F.UploadError) as exc:
                self.notify(client, "Export not saved", str(exc), error=True)
                return
            self.last_saved = path
            self.notify(client, "Exported", f"saved {path}")

    def export_params(self, layout: str = "ros1", client: Any = None) -> tuple[str, bytes]:
        if layout not in ("ros1", "ros2"):
            raise ValueError(f"layout must be 'ros1' or 'ros2', got {layout!r}")
        params = self.current_params()
        text = to_yaml(params, layout=layout)  # type: ignore[arg-type]
        name = F.sanitize_filename(f"{self.scenario.name}_params_{layout}.yaml")
        data = text.encode("utf-8")
        self._deliver(client, name, data)
        return name, data

    def current_scenario(self, timeout: float = 5.0) -> Scenario:
        """The scenario as it stands (start, goal, parameters, obstacles from the simulator)."""

        def fn(s: Simulator) -> Any:
            return s.start, _goal_tuple(s.goal, s.goal_yaw), s.params, tuple(s.obstacles.specs)

        start, goal, params, obstacles = self._runner().call(fn).result(timeout)
        return self.scenario.with_changes(
            start=start, goal=goal, params=params, obstacles=obstacles
        )

    def export_scenario(self, client: Any = None) -> tuple[str, bytes] | None:
        try:
            sc = self.current_scenario()
        except (CancelledError, TimeoutError) as exc:
            self.notify(client, "Scenario not exported", f"simulator busy ({exc!r})", error=True)
            return None
        if self.export_dir is not None and self._entry.kind == "upload":
            # keep the uploaded map next to the exported scenario
            for src in (sc.map_path, *self._map_images(sc)):
                try:
                    F.save_export(self.export_dir, src.name, src.read_bytes())
                except (OSError, F.UploadError) as exc:
                    self.notify(client, "Map not saved", str(exc), error=True)
            doc = sc.to_dict(relative_to=self.export_dir)
            doc["map"] = F.sanitize_filename(sc.map_path.name)
        elif self.export_dir is not None:
            doc = sc.to_dict(relative_to=self.export_dir)
        else:
            doc = sc.to_dict()
            doc["map"] = sc.map_path.name if self._entry.kind == "upload" else str(sc.map_path)
        text = yaml.safe_dump(doc, sort_keys=False)
        name = F.sanitize_filename(f"{sc.name}_scenario.yaml")
        data = text.encode("utf-8")
        self._deliver(client, name, data)
        return name, data

    @staticmethod
    def _map_images(sc: Scenario) -> list[Path]:
        img = sc.map.meta.get("image") if isinstance(sc.map.meta, dict) else None
        if isinstance(img, str):
            p = sc.map_path.parent / img
            if p.is_file():
                return [p]
        return []

    # ------------------------------------------------------------------ maps and scenarios

    def entry_labels(self) -> tuple[str, ...]:
        return tuple(e.label for e in self._entries)

    def current_entry_label(self) -> str:
        return self._entry.label

    def load_entry(self, label: str, client: Any = None) -> bool:
        """Switch to a bundled (or previously uploaded) map / scenario by its label."""
        entry = next((e for e in self._entries if e.label == label), None)
        if entry is None:
            self.notify(client, "Unknown map", str(label), error=True)
            return False
        if entry == self._entry:
            return True
        try:
            if entry.kind == "upload":
                sc = scenario_for_map(entry.path, params=self.current_params())
            else:
                sc, _ = load_target(entry.path)
        except HybridPlannerError as exc:
            self.notify(client, "Map not loaded", str(exc), error=True)
            return False
        return self.switch_scenario(sc, entry, client)

    def switch_scenario(self, sc: Scenario, entry: Entry, client: Any = None) -> bool:
        """Replace the simulator with one for ``sc`` (the current map stays on any error)."""
        try:
            sim = sc.make_simulator()
        except HybridPlannerError as exc:
            self.notify(client, "Map not loaded", str(exc), error=True)
            return False
        self.stop_recording(client)  # finalised before the simulator is replaced
        with self._frame_lock:
            fut = self._runner().replace_simulator(sim)
            try:
                fut.result(10.0)
            except (CancelledError, TimeoutError):
                return False
            self._runner().call(self._drop_ghost)
            self.scenario = sc
            self._entry = entry
            if entry not in self._entries:
                self._entries.insert(0, entry)
            self._generation += 1
            with self._state_lock:
                self._preview = None
            self._costmap = None
            self._field = None
            self._ghost_snap = None
            self._expand_key = None
            self._gizmo_goal = None
            self._last_version = -1
            self._view_dirty = True
            assert self.scene is not None
            self.scene.set_map(sc.map.grid)
            self._set_camera(sc)
            if self.panels is not None:
                self.panels.set_entries(self.entry_labels(), entry.label)
        self.notify(client, "Loaded", f"{entry.label} ({sc.description or sc.name})")
        return True

    def upload_map(self, name: str, content: bytes, client: Any = None) -> bool:
        """Handle one uploaded file: a zip (YAML + image), a YAML (kept until its image
        arrives) or an image (paired with the YAML uploaded before). A bad upload notifies
        the client and leaves the current map untouched."""
        fname = F.base_name(name)
        key = getattr(client, "client_id", None)
        try:
            F.check_size(fname, content, self.max_upload_bytes)
            kind = F.kind_of(fname)
            if kind == "zip":
                upload = F.split_zip(fname, content, self.max_upload_bytes)
            elif kind == "yaml":
                F.check_size(fname, content, 1 << 20)
                self._pending_uploads[key] = (fname, bytes(content))
                want = F.image_key(content)
                self.notify(
                    client,
                    "Map YAML received",
                    f"now upload its image{f' ({F.base_name(want)})' if want else ''}",
                )
                return False
            elif kind == "image":
                pending = self._pending_uploads.pop(key, None)
                if pending is None:
                    raise F.UploadError(
                        f"{fname}: upload the map YAML first (or one .zip with YAML and image)"
                    )
                upload = F.MapUpload(pending[0], pending[1], fname, bytes(content))
            else:
                raise F.UploadError(
                    f"{fname}: expected a map .zip, a map .yaml or its .pgm/.png/.bmp image"
                )
            loaded = F.load_upload(upload)
            assert self._tmpdir is not None
            folder = Path(tempfile.mkdtemp(prefix="upload-", dir=self._tmpdir))
            ypath = F.write_uploaded_map(folder, upload)
            sc = scenario_for_map(ypath, params=self.current_params())
        except HybridPlannerError as exc:
            self.notify(client, "Map not loaded", str(exc), error=True)
            return False
        except OSError as exc:
            self.notify(client, "Map not loaded", f"{fname}: {exc}", error=True)
            return False
        entry = Entry(f"upload: {ypath.stem}", ypath, "upload")
        self._entries = [e for e in self._entries if e.label != entry.label]
        ok = self.switch_scenario(sc, entry, client)
        if ok and loaded.warnings:
            self.notify(client, "Map warnings", "; ".join(w.message for w in loaded.warnings))
        return ok

    # ------------------------------------------------------------------ simulation-thread helpers

    def _drop_ghost(self, _s: Simulator) -> None:
        self._ghost_sim = None

    def _ghost_step(self, s: Simulator) -> Snapshot | None:
        """Keep the pure-APF ghost in lock-step (same simulated time) with ``s``."""
        g = self._ghost_sim
        gp = ghost_params(s.params)
        if g is None or g.grid is not s.grid:
            g = Simulator(
                s.grid,
                start=s.start,
                goal=_goal_tuple(s.goal, s.goal_yaw),
                params=gp,
                obstacles=s.obstacles,
            )
            self._ghost_sim = g
        if g.start != s.start:
            g.set_start(s.start)
        if g.params != gp:
            g.set_params(gp)
        if g.obstacles is not s.obstacles:
            g.set_obstacles(s.obstacles)
        if not np.array_equal(g.goal, s.goal) or g.goal_yaw != s.goal_yaw:
            g.set_goal(_goal_tuple(s.goal, s.goal_yaw))
        if s.t + 1e-9 < g.t:
            g.reset()
        n = 0
        while g.t + 1e-9 < s.t and not g.done and n < 2000:
            g.step()
            n += 1
        return g.snapshot

    def _expansions(self, s: Simulator) -> Any:
        opts = dataclasses.replace(planner_options(s.params), record_expansions=True)
        key = (id(s.costmap), opts)
        cached = self._expand_planner
        if cached is None or cached[0] != key:
            cached = (key, GlobalPlanner(s.costmap, opts))
            self._expand_planner = cached
        try:
            plan = cached[1].create_plan(s.robot.pose, s.goal)
        except PlannerError:
            return None
        return plan.expanded

    # ------------------------------------------------------------------ render loop

    def _render_loop(self) -> None:
        period = 1.0 / RENDER_HZ
        nxt = time.perf_counter()
        self.stats.started = nxt
        while not self._stop_evt.is_set():
            t0 = time.perf_counter()
            try:
                with self._frame_lock:
                    self._frame(t0)
            except Exception:
                log.exception("studio render frame failed")
            t1 = time.perf_counter()
            self.stats.frames += 1
            self.stats.frame_starts.append(t0)
            self.stats.frame_times.append(t1 - t0)
            nxt += period
            if nxt < t1:
                nxt = t1
            self._stop_evt.wait(max(0.0, nxt - time.perf_counter()))

    def _frame(self, now: float) -> None:
        runner, scene, panels = self.runner, self.scene, self.panels
        if runner is None or scene is None or panels is None:
            return
        gen = self._generation
        snap = runner.latest()
        version = runner.version
        params = runner.params
        # costmap overlay: fetch the cost array when (map, costmap_version) changed
        want_key = (gen, snap.costmap_version)
        done, res, tag = self._costmap_slot.take()
        if done and res is not None and tag[0] == gen:
            cost, cv = res
            self._costmap = ((gen, cv), cost)
            scene.set_costmap(cost, (gen, cv))
        if scene.costmap_key() != want_key and self._costmap_slot.free:
            self._costmap_slot.post(
                runner.call(lambda s: (s.costmap.cost, s.snapshot.costmap_version)), (gen,)
            )
        # parameters -> controls (skipping controls with a change in flight). Read the
        # pending set and then the parameters under one lock: every change not pending any
        # more is already in those parameters, so no control is set back to a stale value.
        with self._state_lock:
            skip = set(self._pending_params)
            in_force = runner.params
        if in_force is not self._synced_params:
            panels.sync_params(in_force, skip=skip)
            if not skip:
                self._synced_params = in_force
        # goal preview: shown until the simulator has replanned
        with self._state_lock:
            pv = self._preview
            if pv is not None and (
                self._preview_gen != gen or snap.plan_version != pv.plan_version
            ):
                self._preview = pv = None
        # A* expansions (on replan / goal change only)
        extras = Extras(preview_path=pv.path if pv is not None else None)
        if self.view.expansions:
            done, res, tag = self._expand_slot.take()
            if done and tag is not None and tag[0] == gen:
                scene.set_expanded(res, tag)
                self._view_dirty = True
            key = (gen, snap.plan_version, snap.goal, snap.costmap_version)
            if key != self._expand_key and self._expand_slot.free:
                self._expand_key = key
                self._expand_slot.post(runner.call(self._expansions), key)
        # ghost (lock-step on the simulation thread)
        if self.view.ghost:
            done, res, tag = self._ghost_slot.take()
            if done and tag == gen:
                self._ghost_snap = res
            if self._ghost_slot.free:
                self._ghost_slot.post(runner.call(self._ghost_step), gen)
            extras.ghost = self._ghost_snap
        # force field around the robot
        if self.view.force_field:
            if now - self._last_field >= FIELD_PERIOD and snap.scan is not None:
                self._last_field = now
                self._field = self._compute_field(snap, params, gen)
            if self._field is not None:
                extras.field_points, extras.field_forces = self._field
        changed = version != self._last_version or self._view_dirty or self.view.ghost
        if changed or pv is not None or self.view.force_field:
            scene.update(snap, params, self.view, extras)
            self._last_version = version
            self._view_dirty = False
        # goal gizmo follows the goal unless the user is dragging it
        if not self._dragging and self._gizmo_goal != snap.goal:
            scene.move_goal_gizmo(snap.goal)
            self._gizmo_goal = snap.goal
        # status (5 Hz) and plots (4 Hz)
        if now - self._last_status >= STATUS_PERIOD:
            self._last_status = now
            panels.set_status(
                status_markdown(
                    snap,
                    paused=runner.paused,
                    rtf=runner.real_time_factor,
                    steps_per_second=runner.steps_per_second,
                    scenario=self._entry.label,
                    messages=list(self.messages),
                    ghost=self._ghost_snap if self.view.ghost else None,
                    notes=self._status_notes(snap, gen),
                )
            )
            panels.quiet.set(panels.speed, float(min(max(runner.real_time_factor, 0.5), 20.0)))
        done, res, tag = self._plot_slot.take()
        if done and res is not None and tag == gen:
            t, v, c = L.downsample_series((res[:, 0], res[:, 4], res[:, 6]), PLOT_POINTS)
            panels.set_plots(t, v, c)
        if now - self._last_plot >= PLOT_PERIOD and self._plot_slot.free:
            self._last_plot = now
            self._plot_slot.post(runner.call(lambda s: s.history()), gen)

    def _status_notes(self, snap: Snapshot, gen: int) -> list[str]:
        notes = []
        with self._state_lock:
            lg, pgen = self._last_goal, self._preview_gen
        if (
            lg is not None
            and lg.approximate
            and pgen == gen
            and lg.adopted_version == snap.plan_version
        ):
            notes.append(
                f"goal drag preview: approximate path (A* weight {lg.weight:g}, bounded "
                "search); planned with the real parameters when the goal is released"
            )
        rec = self._recording
        if rec is not None:
            notes.append(f"recording {rec.label}: {rec.steps} steps")
        return notes

    def _compute_field(
        self, snap: Snapshot, params: Params, gen: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        scan = snap.scan
        if scan is None:
            return None
        pts = L.field_grid((snap.pose.x, snap.pose.y), half_size=1.5, n=15)
        cm = self._costmap
        if cm is not None and cm[0][0] == gen:
            g = self.scenario.map.grid.geometry
            ix, iy = g.world_to_grid(pts)
            inside = g.in_bounds(ix, iy)
            keep = np.zeros(pts.shape[0], bool)
            keep[inside] = cm[1][iy[inside], ix[inside]] < 253
            pts = pts[keep]
        if pts.shape[0] == 0:
            return None
        forces = L.force_field(
            pts,
            params=params,
            target=snap.lookahead,
            goal=snap.goal,
            obstacles=scan.points_world(snap.pose),
            angle_increment=scan.angle_increment,
        )
        return pts, forces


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


def run_until_signal(studio: Any, *, host: str, banner: list[str], on_stop: Any = None) -> int:
    """Start ``studio``, print the banner, block until Ctrl-C / SIGTERM, stop it cleanly.

    Shared by the simulator studio and the ROS studio. Returns 0, or 2 if the server cannot
    start. ``on_stop`` runs after ``studio.stop()``.
    """
    try:
        studio.start()
    except OSError as exc:
        print(f"error: cannot start the studio server: {exc}", file=sys.stderr, flush=True)
        return 2
    stop = threading.Event()
    previous: Any = None
    in_main = threading.current_thread() is threading.main_thread()
    if in_main:
        previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    if not is_loopback(host):
        print(
            f"warning: listening on {host}: anyone who can reach this address can use the studio",
            file=sys.stderr,
            flush=True,
        )
    for line in banner():
        print(line, flush=True)
    try:
        while not stop.wait(0.25):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        studio.stop()
        if on_stop is not None:
            on_stop()
        if in_main and previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return 0


__all__ = ["Studio", "serve", "request_allowed", "origin_guard", "GoalResult"]

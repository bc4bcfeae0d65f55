"""Replay and compare: a timeline over the current and the previous run, the previous run's
trajectory as a faint overlay with both runs' figures side by side, and the replay of any bag
(ours or a real robot's) in the same scene.

* :class:`RunHistory` is a step listener on the simulation thread: it keeps every snapshot of
  the current run (they are immutable and share the trajectory buffer, so this is cheap) and,
  when the run starts again (reset, a new map: simulated time goes back), keeps the finished
  run as the previous one, with the parameters in force at its end.
* :class:`Replay` builds the Replay tab (source, time scrubber, play, back to live, compare
  table, bag upload) and gives the render loop the frame to draw instead of the live one
  (:meth:`Replay.frame`): the scene shows the robot, laser, forces, path and trajectory of
  the chosen run at time t.

Bags are read with :func:`planner.bag.playback.read_playback`; a bag with a ``/map`` is drawn
on that map (the live map comes back with *Back to live*).
"""

from __future__ import annotations

import bisect
import dataclasses
import html
import logging
import math
import shutil
import tempfile
import threading
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import viser
from numpy.typing import NDArray

from planner.bag.playback import Playback, read_playback
from planner.config.params import Params, get_value, iter_params
from planner.control.apf import Forces
from planner.errors import BagError
from planner.sim.simulator import TERMINAL, Snapshot
from planner.types import Pose2D, Twist2D
from planner.world.cost_translation import occupancy_to_costmap
from studio import layers as L
from studio.core import StudioCore
from studio.scene import ViewOptions

log = logging.getLogger(__name__)

MAX_FRAMES = 40_000  # per run (2000 s at the default 0.05 s step)
CURRENT, PREVIOUS = "current run", "previous run"
Z_PREVIOUS = 0.017  # above the path (the runs often drive along it)
PREVIOUS_RGB = (150, 150, 160)
TICK = 0.25
SLOW_TICK = 1.0
MAX_BAG_BYTES = 500_000_000


@dataclass
class RunRecord:
    """One run: its snapshots in time order, the map generation it ran on, its parameters."""

    generation: int
    params: Params
    frames: list[Snapshot] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    params_changed: list[float] = field(default_factory=list)
    dropped: int = 0

    @property
    def duration(self) -> float:
        return self.times[-1] if self.times else 0.0

    def at(self, t: float) -> Snapshot | None:
        if not self.frames:
            return None
        i = bisect.bisect_right(self.times, t + 1e-9) - 1
        return self.frames[max(0, i)]

    @property
    def last(self) -> Snapshot | None:
        return self.frames[-1] if self.frames else None


class RunHistory:
    """The current and the previous run (see the module docstring). ``on_step`` runs on the
    simulation thread; the other methods from any thread."""

    def __init__(self, core: StudioCore) -> None:
        self.core = core
        self._lock = threading.Lock()
        self.current: RunRecord | None = None
        self.previous: RunRecord | None = None
        self.version = 0  # +1 when a run is archived

    def on_step(self, snap: Snapshot) -> None:
        runner = self.core.runner
        params = runner.params if runner is not None else Params()
        gen = self.core.generation
        with self._lock:
            cur = self.current
            if cur is not None and (snap.t + 1e-9 < cur.duration or gen != cur.generation):
                if len(cur.frames) >= 2:
                    self.previous = cur
                    self.version += 1
                cur = None
            if cur is None:
                cur = self.current = RunRecord(gen, params)
            if params is not cur.params:
                if params != cur.params:
                    cur.params_changed.append(snap.t)
                cur.params = params
            if len(cur.frames) < MAX_FRAMES:
                cur.frames.append(snap)
                cur.times.append(snap.t)
            else:
                cur.dropped += 1

    def run(self, which: str) -> RunRecord | None:
        with self._lock:
            return (
                self.current if which == CURRENT else self.previous if which == PREVIOUS else None
            )


# ============================================================================================
# figures


def _fmt(x: float, unit: str, digits: int = 2) -> str:
    return f"{x:.{digits}f} {unit}" if math.isfinite(x) else "-"


def run_figures(run: RunRecord | None) -> dict[str, str]:
    """The figures of a run, as shown side by side (time to goal only when reached)."""
    s = run.last if run is not None else None
    if run is None or s is None:
        return {}
    reached = s.status == "reached"
    if reached:
        outcome = f"reached in {s.t:.2f} s"
    else:
        gx, gy = s.goal
        short = math.hypot(gx - s.pose.x, gy - s.pose.y)
        if s.status in TERMINAL:
            outcome = f"{s.status} at {s.t:.2f} s, not reached ({short:.2f} m short)"
        else:
            outcome = f"{s.status} (t = {s.t:.2f} s), {short:.2f} m to go"
    out = {
        "outcome": outcome,
        "time to goal": f"{s.t:.2f} s" if reached else "-",
        "distance": _fmt(s.distance, "m"),
        "min clearance (surface)": _fmt(s.min_clearance, "m", 3),
        "replans": str(s.replans),
        "stuck events": str(s.stuck_events),
    }
    if run.params_changed:
        out["parameters changed"] = "at " + ", ".join(f"{t:.1f} s" for t in run.params_changed[:4])
    return out


def params_diff(a: Params, b: Params, limit: int = 8) -> list[tuple[str, str, str]]:
    """(path, value in a, value in b) for the parameters that differ."""
    rows = []
    for info in iter_params():
        va, vb = get_value(a, info.path), get_value(b, info.path)
        if va != vb:
            rows.append(
                (
                    info.path,
                    f"{va:g}" if isinstance(va, float) else str(va),
                    f"{vb:g}" if isinstance(vb, float) else str(vb),
                )
            )
    return rows[:limit]


def compare_markdown(current: RunRecord | None, previous: RunRecord | None) -> str:
    """Both runs' figures side by side and the parameters that differ (HTML-escaped)."""
    if previous is None:
        return (
            "*No previous run yet: reset (or let the run finish and play again) after a "
            "parameter change to compare.*"
        )
    e = html.escape
    a, b = run_figures(previous), run_figures(current)
    lines = ["| | previous run | current run |", "|---|---|---|"]
    for k in a:
        lines.append(f"| {e(k)} | {e(a.get(k, '-'))} | {e(b.get(k, '-'))} |")
    for k in b:
        if k not in a:
            lines.append(f"| {e(k)} | - | {e(b[k])} |")
    if current is not None:
        diff = params_diff(previous.params, current.params)
        if diff:
            lines.append("| **parameters** | | |")
            lines += [f"| {e(p)} | {e(x)} | {e(y)} |" for p, x, y in diff]
        else:
            lines.append("| parameters | same | same |")
    return "\n".join(lines)


# ============================================================================================
# bag frames


def _compose(p: Pose2D, off: tuple[float, float, float]) -> Pose2D:
    c, s = math.cos(p.theta), math.sin(p.theta)
    return Pose2D(p.x + c * off[0] - s * off[1], p.y + s * off[0] + c * off[1], p.theta + off[2])


def bag_snapshot(pb: Playback, t: float) -> Snapshot:
    """The bag at time ``t`` as a :class:`Snapshot` the scene can draw (no forces: a bag has
    none; clearance unknown)."""
    i = pb.index_at(t)
    x, y, yaw = (float(v) for v in pb.pose[i])
    pose = Pose2D(x, y, yaw)
    start = Pose2D(*(float(v) for v in pb.pose[0]))
    goal = pb.goal if pb.goal is not None else (x, y)
    z = np.zeros(2)
    return Snapshot(
        t=float(pb.t[i]),
        step=i,
        status="bag replay",
        message=str(pb.source.name),
        pose=pose,
        twist=Twist2D(float(pb.twist[i, 0]), float(pb.twist[i, 1])),
        start=start,
        goal=(float(goal[0]), float(goal[1])),
        goal_yaw=None,
        path=pb.path_at(t),
        plan_version=pb.replans_at(t),
        lookahead=np.array([x, y]),
        forces=Forces(z, z.copy(), z.copy()),
        scan=pb.scan_at(t),
        obstacles_xy=np.zeros((0, 2)),
        obstacles_r=np.zeros(0),
        trajectory=pb.pose[: i + 1, :2],
        clearance=math.nan,
        min_clearance=math.nan,
        distance=pb.distance_to(i),
        replans=pb.replans_at(t),
        stuck_events=0,
        events=(),
        costmap_version=-1,
        mode="bag",
        scan_pose=pose,
        sensor_pose=_compose(pose, pb.laser),
    )


def _unpack_bag(name: str, content: bytes, into: Path) -> Path:
    """An uploaded bag on disk: a ``.bag`` / ``.mcap`` / ``.db3`` file as is, a ``.zip`` of a
    ROS 2 bag folder unpacked (the folder holding ``metadata.yaml``)."""
    base = Path(name).name or "bag"
    low = base.lower()
    if low.endswith(".zip"):
        try:
            with zipfile.ZipFile(__import__("io").BytesIO(content)) as zf:
                for m in zf.infolist():
                    target = (into / m.filename).resolve()
                    if not str(target).startswith(str(into.resolve())):
                        raise BagError(f"{base}: unsafe path in the zip: {m.filename}")
                zf.extractall(into)
        except zipfile.BadZipFile as exc:
            raise BagError(f"{base}: not a zip file ({exc})") from exc
        metas = sorted(into.rglob("metadata.yaml"))
        if metas:
            return metas[0].parent
        files = sorted(p for p in into.rglob("*") if p.suffix in (".bag", ".mcap", ".db3"))
        if files:
            return files[0]
        raise BagError(f"{base}: the zip holds no bag (no metadata.yaml, .bag, .mcap or .db3)")
    if not low.endswith((".bag", ".mcap", ".db3")):
        raise BagError(f"{base}: not a bag (.bag, .mcap, .db3, or a .zip of a ROS 2 bag folder)")
    p = into / base
    p.write_bytes(content)
    return p


# ============================================================================================
# the Replay tab


@dataclass
class ReplayFrame:
    snap: Snapshot
    key: object
    view: ViewOptions | None = None
    #: ``(key, cost (H, W) uint8)``: a costmap to draw instead of the live one (a bag's
    #: ``/global_costmap`` on the bag's map), or None
    costmap: tuple[object, NDArray[np.uint8]] | None = None


class Replay:
    """The Replay tab and the frame override of the render loop (see the module docstring)."""

    def __init__(self, core: StudioCore, history: RunHistory) -> None:
        self.core = core
        self.history = history
        self._lock = threading.Lock()
        self.active = False
        self.source = CURRENT
        self.t = 0.0
        self.bag: Playback | None = None
        self.bag_label: str | None = None
        self._bag_map_shown = False
        self._bag_cost: tuple[Playback, NDArray[np.uint8]] | None = None
        self._playing = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._overlay_key: object = None
        self._last_slow = 0.0
        self.previous_line: Any = None

    # ------------------------------------------------------------------ GUI

    def build(self, server: viser.ViserServer, tabs: Any) -> None:
        gui = server.gui
        self.tab = tabs.add_tab("Replay", viser.Icon.HISTORY)
        with self.tab:
            self.source_dd = gui.add_dropdown(
                "replay",
                (CURRENT, PREVIOUS),
                initial_value=CURRENT,
                hint="the run (or bag) the timeline scrubs",
            )
            self.t_slider = gui.add_slider(
                "timeline [s]",
                min=0.0,
                max=1.0,
                step=0.05,
                initial_value=0.0,
                hint="simulated time of the replayed frame (moving it pauses the simulation)",
            )
            self.play_btn = gui.add_button("Play replay", icon=viser.Icon.PLAYER_PLAY)
            self.live_btn = gui.add_button(
                "Back to live",
                icon=viser.Icon.BROADCAST,
                color="green",
                hint="show the live simulation again (it stays paused)",
            )
            self.state_md = gui.add_markdown("*live*")
            self.overlay_cb = gui.add_checkbox(
                "previous run overlay", True, hint="the previous run's trajectory, faint grey"
            )
            with gui.add_folder("Compare runs"):
                self.compare_md = gui.add_markdown(compare_markdown(None, None))
            with gui.add_folder("Replay a bag"):
                self.upload = gui.add_upload_button(
                    "Open bag (.bag, .mcap, .db3, .zip)",
                    icon=viser.Icon.UPLOAD,
                    mime_type="*/*",
                    hint="ours or a real robot's: /odom, /scan, /tf, /map, paths, goal",
                )
                self.bag_md = gui.add_markdown("*no bag opened*")
        self.previous_line = server.scene.add_line_segments(
            "/compare/previous",
            np.zeros((0, 2, 3), np.float32),
            PREVIOUS_RGB,
            thickness=2.0,
            thickness_units="screen",
            visible=False,
        )

        @self.t_slider.on_update
        def _(event: Any) -> None:
            if self._quiet():
                return
            self.seek(float(event.target.value))

        @self.source_dd.on_update
        def _(event: Any) -> None:
            if self._quiet():
                return
            self.select(str(event.target.value), event.client)

        @self.play_btn.on_click
        def _(event: Any) -> None:
            self.toggle_play()

        @self.live_btn.on_click
        def _(event: Any) -> None:
            self.back_to_live()

        @self.overlay_cb.on_update
        def _(event: Any) -> None:
            self._overlay_key = None

        @self.upload.on_upload
        def _(event: Any) -> None:
            f = event.target.value
            self.open_bag(f.name, f.content, event.client)

        self._thread = threading.Thread(target=self._loop, name="studio-replay", daemon=True)
        self._thread.start()

    def _quiet(self) -> bool:
        panels = self.core.panels
        return panels is not None and panels.quiet.active

    def _set_quiet(self, handle: Any, value: Any) -> None:
        panels = self.core.panels
        if panels is not None:
            panels.quiet.set(handle, value)
        else:
            handle.value = value

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(2.0)

    # ------------------------------------------------------------------ actions

    def duration(self) -> float:
        if self.source == "bag" or (self.bag_label and self.source == self.bag_label):
            return self.bag.duration if self.bag is not None else 0.0
        run = self.history.run(self.source)
        return run.duration if run is not None else 0.0

    def _is_bag(self) -> bool:
        return self.bag is not None and self.source == self.bag_label

    def seek(self, t: float) -> None:
        """Show the chosen run at time ``t`` (pauses the simulation)."""
        if not math.isfinite(t):
            return
        runner = self.core.runner
        if runner is not None and not self.active:
            runner.pause()
        with self._lock:
            self.t = float(min(max(t, 0.0), self.duration()))
            self.active = True
        self._enter_bag_map()

    def select(self, source: str, client: Any = None) -> bool:
        options = (CURRENT, PREVIOUS) + ((self.bag_label,) if self.bag_label else ())
        if source not in options:
            return False
        if source == PREVIOUS and self.history.previous is None:
            self.core.notify(client, "Replay", "no previous run yet (reset after a run)")
            self._set_quiet(self.source_dd, self.source)
            return False
        with self._lock:
            self.source = source
        if not self._is_bag():
            self._leave_bag_map()
        self._update_slider_range()
        self.seek(0.0)
        self._set_quiet(self.t_slider, 0.0)
        return True

    def toggle_play(self) -> None:
        with self._lock:
            self._playing = not self._playing
            if self._playing and self.t >= self.duration() - 1e-6:
                self.t = 0.0
        if self._playing:
            self.seek(self.t)
        self._sync_play_label()

    def _sync_play_label(self) -> None:
        self.play_btn.label = "Pause replay" if self._playing else "Play replay"

    def back_to_live(self) -> None:
        with self._lock:
            self.active = False
            self._playing = False
        self._leave_bag_map()
        self._sync_play_label()
        self.state_md.content = "*live*"

    def open_bag(self, name: str, content: bytes, client: Any = None) -> bool:
        """Read an uploaded bag and replay it (see :func:`_unpack_bag`)."""
        if len(content) > MAX_BAG_BYTES:
            self.core.notify(
                client, "Bag refused", f"{name}: larger than {MAX_BAG_BYTES:,} bytes", error=True
            )
            return False
        tmp = Path(tempfile.mkdtemp(prefix="hp-replay-", dir=self.core.tmpdir))
        try:
            pb = read_playback(_unpack_bag(name, content, tmp))
        except (BagError, OSError) as exc:
            self.core.notify(client, "Cannot replay the bag", str(exc), error=True)
            return False
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        label = f"bag: {Path(name).name}"
        with self.core.frame_lock, self._lock:
            self._leave_bag_map_locked()
            self.bag, self.bag_label = pb, label
        self.source_dd.options = (CURRENT, PREVIOUS, label)
        self._set_quiet(self.source_dd, label)
        with self._lock:
            self.source = label
        m = pb.grid
        lines = [
            f"**{html.escape(label)}**: {pb.duration:.1f} s, {pb.t.size} odometry samples, "
            f"{len(pb.scans)} scans, {len(pb.paths)} paths"
            + (f", map {m.width} x {m.height} cells" if m is not None else "")
            + f" (frame {html.escape(pb.frame or '?')})",
        ]
        lines += [f"- {html.escape(n)}" for n in pb.notes]
        self.bag_md.content = "\n".join(lines)
        self._update_slider_range()
        self.seek(0.0)
        self._set_quiet(self.t_slider, 0.0)
        self.core.notify(client, "Bag opened", f"{label}: {pb.duration:.1f} s; scrub or play it")
        return True

    # ------------------------------------------------------------------ bag map

    def _bag_costmap(self, pb: Playback) -> NDArray[np.uint8] | None:
        """The bag's ``/global_costmap`` as costs, when it is drawn on the bag's own map (same
        cells); converted once per bag."""
        c, g = pb.costmap, pb.grid
        if c is None or g is None or not self._bag_map_shown or c.data.shape != g.data.shape:
            return None
        cached = self._bag_cost
        if cached is None or cached[0] is not pb:
            cached = self._bag_cost = (pb, occupancy_to_costmap(c.data))
        return cached[1]

    # Lock order: ``core.frame_lock`` before ``self._lock``, as the render loop takes them
    # (it holds the frame lock for a whole frame and calls :meth:`frame`). A map switch holds
    # both, so the shown map and ``_bag_map_shown`` change together.

    def _enter_bag_map(self) -> None:
        with self.core.frame_lock, self._lock:
            pb = self.bag if self._is_bag() else None
            if pb is None or pb.grid is None or self._bag_map_shown:
                return
            self._bag_map_shown = True
            scene = self.core.scene
            if scene is not None:
                scene.set_map(pb.grid)

    def _leave_bag_map_locked(self) -> None:
        """Back to the live map; the caller holds ``core.frame_lock``, then ``self._lock``."""
        if not self._bag_map_shown:
            return
        self._bag_map_shown = False
        scene = self.core.scene
        if scene is not None:
            scene.set_map(self.core.scenario.map.grid)

    def _leave_bag_map(self) -> None:
        with self.core.frame_lock, self._lock:
            self._leave_bag_map_locked()

    # ------------------------------------------------------------------ the render loop's frame

    def frame(self, view: ViewOptions) -> ReplayFrame | None:
        """The frame to draw instead of the live one, or None (live)."""
        with self._lock:
            if not self.active:
                return None
            t, source, pb = self.t, self.source, self.bag if self._is_bag() else None
        if pb is not None:
            cost = self._bag_costmap(pb)
            v = dataclasses.replace(
                view,
                costmap=view.costmap and cost is not None,
                expansions=False,
                ghost=False,
                force_field=False,
                forces=False,
            )
            return ReplayFrame(
                bag_snapshot(pb, t),
                ("bag", id(pb), round(t, 4)),
                v,
                costmap=(("bag", id(pb)), cost) if cost is not None else None,
            )
        run = self.history.run(source)
        snap = run.at(t) if run is not None else None
        if snap is None:
            return None
        return ReplayFrame(
            snap, (source, id(run), snap.step), dataclasses.replace(view, ghost=False)
        )

    # ------------------------------------------------------------------ background

    def _update_slider_range(self) -> None:
        d = max(self.duration(), 0.05)
        if abs(float(self.t_slider.max) - d) > 1e-6:
            self.t_slider.max = d

    def _update_overlay(self) -> None:
        prev = self.history.previous
        show = (
            bool(self.overlay_cb.value)
            and prev is not None
            and prev.generation == self.core.generation
            and not self._is_bag()
        )
        key = (show, id(prev))
        if key == self._overlay_key:
            return
        self._overlay_key = key
        if show and prev is not None and prev.last is not None:
            traj = L.decimate_polyline(prev.last.trajectory, 4000)
            self.previous_line.points = L.polyline_segments(traj, Z_PREVIOUS)
        self.previous_line.visible = show

    @staticmethod
    def _set_content(handle: Any, text: str) -> None:
        if handle.content != text:
            handle.content = text

    def _loop(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(TICK / 5):
            now = time.monotonic()
            dt, last = now - last, now
            try:
                with self._lock:
                    playing = self._playing and self.active
                    if playing:
                        self.t = min(self.t + dt, self.duration())
                        if self.t >= self.duration():
                            self._playing = False
                    t, active = self.t, self.active
                if playing:
                    self._set_quiet(self.t_slider, float(round(t / 0.05) * 0.05))
                    if not self._playing:
                        self._sync_play_label()
                if now - self._last_slow >= SLOW_TICK:  # the panel re-renders on each change
                    self._last_slow = now
                    self._update_slider_range()
                    self._update_overlay()
                    self._set_content(
                        self.compare_md,
                        compare_markdown(self.history.current, self.history.previous),
                    )
                if active and int(now / TICK) != int((now - dt) / TICK):
                    self._set_content(
                        self.state_md,
                        f"**replaying** {html.escape(self.source)} at t = {t:.2f} s of "
                        f"{self.duration():.2f} s (the simulation is paused)",
                    )
            except Exception:
                log.exception("replay tick failed")

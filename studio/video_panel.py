"""The Replay tab's *Video* folder: export the replayed run (current, previous or a bag) as an
MP4 or GIF rendered on the server (:func:`studio.video.render_video`) in a background thread,
with a progress bar; the file downloads in the browser (and is saved in the export folder)."""

from __future__ import annotations

import logging
import re
import threading
from typing import Any

import viser

from studio.core import StudioCore
from studio.replay import CURRENT, PREVIOUS, Replay, bag_snapshot
from studio.video import FORMATS, VideoError, render_video

log = logging.getLogger(__name__)


class VideoExport:
    """One studio's video export (one at a time)."""

    def __init__(self, core: StudioCore, replay: Replay) -> None:
        self.core = core
        self.replay = replay
        self._lock = threading.Lock()
        self.thread: threading.Thread | None = None
        self._cancel = threading.Event()
        self.last: tuple[str, bytes] | None = None

    def build(self, server: viser.ViserServer) -> None:
        gui = server.gui
        with self.replay.tab, gui.add_folder("Video"):
            self.fmt = gui.add_dropdown(
                "video format",
                FORMATS,
                initial_value=FORMATS[0],
                hint="MP4 (H.264, the ffmpeg of the imageio-ffmpeg wheel) or an animated GIF",
            )
            self.button = gui.add_button(
                "Export video",
                icon=viser.Icon.MOVIE,
                hint="the run chosen under 'replay' (current, previous or a bag), drawn on the map",
            )
            self.progress = gui.add_progress_bar(0.0)
            self.status = gui.add_markdown("*no video yet*")

        @self.button.on_click
        def _(event: Any) -> None:
            self.start(str(self.fmt.value), event.client)

    @property
    def running(self) -> bool:
        t = self.thread
        return t is not None and t.is_alive()

    def start(self, fmt: str, client: Any = None) -> threading.Thread | None:
        """Start exporting the replayed run; None if refused (one is running, nothing to film)."""
        with self._lock:
            if self.running:
                self.core.notify(client, "Video", "a video is being made; wait for it", error=True)
                return None
            job = self._job()
            if job is None:
                self.core.notify(client, "Video", "nothing to film: play a run first", error=True)
                return None
            self._cancel.clear()
            self.thread = threading.Thread(
                target=self._run, args=(fmt, client, *job), name="studio-video", daemon=True
            )
            self.button.disabled = True
            self.thread.start()
            return self.thread

    def _job(self) -> tuple[list[Any], Any, Any, str] | None:
        """(snapshots, grid, costmap or None, name) of the replayed run."""
        rp = self.replay
        core = self.core
        pb = rp.bag if rp.bag is not None and rp.source == rp.bag_label else None
        if pb is not None:
            snaps = [bag_snapshot(pb, float(t)) for t in pb.t]
            grid = pb.grid or core.scenario.map.grid
            return snaps, grid, None, pb.source.stem
        run = rp.history.run(rp.source if rp.source in (CURRENT, PREVIOUS) else CURRENT)
        if run is None or len(run.frames) < 2:
            return None
        cost = None
        runner = core.runner
        if runner is not None and run.generation == core.generation:
            try:
                cost = runner.call(lambda s: s.costmap.cost.copy()).result(5.0)
            except Exception:  # drawn without the costmap then
                cost = None
        name = "previous_run" if rp.source == PREVIOUS else "run"
        return list(run.frames), core.scenario.map.grid, cost, name

    def _run(
        self, fmt: str, client: Any, snaps: list[Any], grid: Any, cost: Any, name: str
    ) -> None:
        core = self.core
        runner = core.runner
        params = runner.params if runner is not None else None
        radius = float(params.robot.robot_radius) if params is not None else 0.2
        tol = float(params.local_planner.xy_goal_tolerance) if params is not None else 0.2
        self.progress.value = 0.0  # type: ignore[misc]
        self.progress.animated = True
        self.status.content = f"rendering {len(snaps)} steps as {fmt}..."

        def progress(f: float) -> None:
            self.progress.value = float(min(max(100.0 * f, 0.0), 100.0))  # type: ignore[misc]

        try:
            data = render_video(
                snaps,
                grid,
                fmt=fmt,
                robot_radius=radius,
                goal_tolerance=tol,
                cost=cost,
                on_progress=progress,
                cancelled=lambda: self._cancel.is_set() or core.closing,
            )
        except VideoError as exc:
            self.status.content = f"**video failed**: {exc}"
            core.notify(client, "Video failed", str(exc), error=True)
            return
        except Exception as exc:  # never a dead thread without a word
            log.exception("video export failed")
            self.status.content = f"**video failed**: {exc}"
            core.notify(client, "Video failed", str(exc), error=True)
            return
        finally:
            self.progress.animated = False
            self.button.disabled = False
        stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", name) or "run"
        filename = f"{stem}.{fmt.lower()}"
        self.last = (filename, data)
        self.progress.value = 100.0  # type: ignore[misc]
        self.status.content = f"**{filename}**: {len(data) / 1e6:.2f} MB ({len(snaps)} steps)"
        core.deliver(client, filename, data)
        core.notify(client, "Video ready", f"{filename} ({len(data) / 1e6:.2f} MB)")

    def stop(self) -> None:
        self._cancel.set()
        t = self.thread
        if t is not None and t is not threading.current_thread():
            t.join(10.0)

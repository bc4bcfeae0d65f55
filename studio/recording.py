"""The Record button: every simulation step into a bag (ROS 1, ROS 2 mcap or sqlite3), saved
into the export folder (or a temporary one) and offered as a download when it stops.

The recorder lives on the simulation thread: it is opened, written (a step listener) and
closed there (an sqlite3 bag may only be used by the thread that opened it); a short-lived
thread zips / delivers a finished bag. Reset and a map switch stop a recording first.
"""

from __future__ import annotations

import dataclasses
import logging
import shutil
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner.bag.record import BagRecorder
from planner.errors import HybridPlannerError
from planner.sim.simulator import Simulator, Snapshot
from planner.world.grid import OccupancyGrid
from studio import clients
from studio import files as F
from studio.core import StudioCore
from studio.panels import BAG_FORMATS

log = logging.getLogger(__name__)

MAX_DOWNLOAD_BYTES = 200_000_000  # larger bags stay on the server (export folder)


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
    #: the map of the run, written to /map (set on the simulation thread when the bag opens)
    grid: OccupancyGrid | None = None
    #: the simulator recorded, for /global_costmap (set on the simulation thread), or None
    costmap_of: Simulator | None = None
    future: Future[RecordingResult | None] = dataclasses.field(default_factory=Future)


class BagRecording:
    """The Record button of one studio. ``current`` (the recording in progress, guarded by
    ``core.state_lock``) and ``last`` (the newest stopped one's future)."""

    def __init__(self, core: StudioCore) -> None:
        self.core = core
        self.current: Recording | None = None
        self.last: Future[RecordingResult | None] | None = None
        self._serial = 0
        self._serial_lock = threading.Lock()
        self._toggle_lock = threading.Lock()

    def next_name(self, storage: str) -> str:
        """A new bag name: scenario, time and a per-studio counter (two recordings started in
        the same second never share a name, even before either file exists)."""
        with self._serial_lock:
            self._serial += 1
            n = self._serial
        name = f"{self.core.scenario.name}_{time.strftime('%Y%m%d-%H%M%S')}_{n:03d}"
        return name + ".bag" if storage == "ros1" else name

    @property
    def active(self) -> bool:
        return self.current is not None

    def toggle(self, fmt: str, client: Any = None) -> Future[Any] | None:
        """The Record button: start recording in ``fmt`` or stop the recording (one toggle at a
        time: concurrent calls are handled one after the other, none is lost)."""
        with self._toggle_lock:
            if self.current is not None:
                return self.stop(client)
            return self.start(fmt, client)

    def start(self, fmt: str = "ROS 2 (mcap)", client: Any = None) -> Future[Any] | None:
        """Record every simulation step into a bag (``fmt``: a :data:`BAG_FORMATS` label or a
        storage, ``mcap``, ``sqlite3`` or ``ros1``) until :meth:`stop`. The bag goes into the
        export folder (or a temporary one) under a new name. Returns the future of opening the
        bag and recording the current state (None if refused)."""
        core = self.core
        if core.closing or core.runner is None:
            return None
        storage = BAG_FORMATS.get(fmt, fmt if fmt in BAG_FORMATS.values() else None)
        if storage is None:
            core.notify(client, "Recording not started", f"unknown bag format {fmt!r}", error=True)
            return None
        folder = core.export_dir if core.export_dir is not None else core.temp_dir() / "bags"
        name = self.next_name(storage)
        try:
            folder.mkdir(parents=True, exist_ok=True)
            target = F.unique_target(folder, name)
        except (HybridPlannerError, OSError) as exc:
            core.notify(client, "Recording not started", str(exc), error=True)
            return None
        rec = Recording(None, target.name, client)
        with core.state_lock:
            taken = self.current is not None
            if not taken:
                self.current = rec
        if taken:
            core.notify(client, "Recording not started", "already recording", error=True)
            return None
        rec.listener = lambda snap: self._record_step(rec, snap)
        if core.panels is not None:
            core.panels.set_recording(True)

        panels = core.panels
        from_start = bool(panels.record_from_start.value) if panels is not None else False
        with_costmap = bool(panels.record_costmap.value) if panels is not None else False

        def open_bag(s: Simulator) -> None:
            if from_start and s.t > 0.0:  # the whole run: back to t = 0 (goal, params kept)
                s.reset()
                s.plan_now()
            rec.recorder = BagRecorder(target, storage=storage, global_costmap=with_costmap)
            rec.grid = s.grid
            rec.costmap_of = s if with_costmap else None
            # the state when recording starts (a step since the listener was added is in it)
            self._record_step(rec, s.snapshot)

        runner = core.sim()
        runner.add_step_listener(rec.listener)  # skips steps until the bag is open
        fut = runner.call(open_bag)

        def opened(f: Future[Any]) -> None:
            if f.cancelled():
                return
            exc = f.exception()
            if exc is not None:
                rec.active = False
                self._failed(rec, exc, title="Recording not started")
            else:
                core.notify(client, "Recording", f"{rec.label} ({storage})")

        fut.add_done_callback(opened)
        return fut

    def _record_step(self, rec: Recording, snap: Snapshot) -> None:
        """Step listener (simulation thread)."""
        recorder = rec.recorder
        if not rec.active or recorder is None:
            return
        try:
            sim = rec.costmap_of
            recorder.record(snap, rec.grid, sim.costmap if sim is not None else None)
        except Exception as exc:  # BagError or anything else: drop the recording
            rec.active = False
            recorder.abort()
            self._failed(rec, exc)
            return
        key = (int(snap.step), float(snap.t))
        if key != rec.last_key:
            rec.steps += 1
            rec.last_key = key

    def _failed(
        self, rec: Recording, exc: BaseException, *, title: str = "Recording failed"
    ) -> None:
        core = self.core
        with core.state_lock:
            mine = self.current is rec
            if mine:
                self.current = None
        if mine and core.panels is not None and not core.closing:
            core.panels.set_recording(False)
        if rec.listener is not None and core.runner is not None:
            core.runner.remove_step_listener(rec.listener)
        core.notify(rec.client, title, f"{exc}; nothing was saved", error=True)
        if not rec.future.done():
            rec.future.set_result(None)

    def stop(self, client: Any = None) -> Future[RecordingResult | None] | None:
        """Stop recording: the bag is closed on the simulation thread (every step so far is in
        it, none after), then saved in the export folder and offered as a download (a ROS 2
        bag folder zipped) by a background thread. None if not recording; the future
        resolves with the :class:`RecordingResult` (None if the recording failed)."""
        core = self.core
        with core.state_lock:
            rec, self.current = self.current, None
        if rec is None:
            return None
        self.last = rec.future
        if core.panels is not None and not core.closing:
            core.panels.set_recording(False)
        runner = core.sim()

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
                target=self._finish, args=(rec, who, f), name="studio-bag", daemon=True
            ).start()

        fut.add_done_callback(closed)
        return rec.future

    def _finish(self, rec: Recording, client: Any, closed: Future[Any]) -> None:
        core = self.core
        result: RecordingResult | None = None
        try:
            if closed.cancelled():  # the simulation thread stopped first
                if rec.recorder is not None:
                    rec.recorder.abort()
                core.notify(client, "Recording lost", "the studio stopped first", error=True)
                return
            exc = closed.exception()
            if exc is not None:
                core.notify(client, "Recording failed", str(exc), error=True)
                return
            path = closed.result()
            if path is None or rec.recorder is None:
                return
            counts = {t: n for t, n in rec.recorder.counts.items() if n}
            saved = core.export_dir is not None
            name, note = path.name, ""
            try:
                name, data = F.download_of(path, max_bytes=MAX_DOWNLOAD_BYTES)
            except (OSError, F.UploadError) as err:
                data, note = None, f" (not downloaded: {err})"
            if data is not None:
                core.last_download = (name, data)
                clients.send_download(client, name, data)
                if not saved and path.is_dir():  # delivered: drop the temporary copy
                    shutil.rmtree(path, ignore_errors=True)
                elif not saved:
                    path.unlink(missing_ok=True)
            where = f"saved {path}" if saved else f"downloaded as {name}"
            topics = ", ".join(f"{t} {n}" for t, n in counts.items())
            core.notify(
                client,
                "Recording saved" if saved else "Recording finished",
                f"{where}{note}: {rec.steps} step{'s' if rec.steps != 1 else ''}; "
                f"messages: {topics}",
            )
            result = RecordingResult(path if saved else None, name, counts, rec.steps)
        except Exception as err:
            log.exception("finishing the recording failed")
            core.notify(client, "Recording failed", f"{type(err).__name__}: {err}", error=True)
        finally:
            if not rec.future.done():
                rec.future.set_result(result)

    def status_note(self) -> str | None:
        rec = self.current
        if rec is None:
            return None
        return f"recording {rec.label}: {rec.steps} steps"

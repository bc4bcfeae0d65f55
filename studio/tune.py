"""The Tune tab: a small sweep around the current parameters on the current scenario, run by a
background thread (:func:`planner.tuning.sweep.execute` with local worker processes).

Progress comes through ``on_row``; cancelling raises KeyboardInterrupt from it (the runs in
progress finish, the finished ones are ranked). At most one sweep at a time; *Apply best*
sets the best combination like a slider change.
"""

from __future__ import annotations

import dataclasses
import html
import logging
import math
import os
import tempfile
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import CancelledError, Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner.errors import HybridPlannerError
from planner.fileio import write_bytes_atomic
from planner.sim.scenario import Scenario, save_scenario
from planner.sim.session import session_bytes
from planner.tuning.spec import RANK_METRICS
from planner.tuning.sweep import Sweep, SweepResult, describe, execute, small_sweep_around
from studio import files as F
from studio.core import StudioCore
from studio.panel_text import best_text, sweep_progress_text, tune_table_markdown
from studio.panels import TUNE_REPEATS_MAX, TUNE_STEP_MAX, TUNE_STEP_MIN, TUNE_TABLE_ROWS

log = logging.getLogger(__name__)

SWEEP_JOIN_TIMEOUT = 20.0


def scenario_file_for_runs(core: StudioCore, sc: Scenario, *, prefix: str) -> Path:
    """The scenario file a sweep or a tuning study runs: the loaded one if start, goal and
    obstacles are unchanged, else ``sc`` saved into a temporary folder (uploads, bare maps,
    edits); a map held in memory (an opened session) goes into a session zip."""
    src = core.scenario
    if (
        core.entry.kind == "scenario"
        and src.path is not None
        and src.path.is_file()
        and src.map_path == sc.map_path
        and (src.start, tuple(src.goal), tuple(src.obstacles))
        == (sc.start, tuple(sc.goal), tuple(sc.obstacles))
    ):
        return src.path
    folder = Path(tempfile.mkdtemp(prefix=f"{prefix}-scenario-", dir=core.temp_dir()))
    if sc.map.yaml_path is None or not Path(sc.map_path).is_file():
        target = folder / F.sanitize_filename(f"{sc.name}_session.zip")
        write_bytes_atomic(target, session_bytes(sc))
        return target
    return save_scenario(sc, folder / F.sanitize_filename(f"{sc.name}.yaml"))


def runs_out_dir(core: StudioCore, name: str, *, prefix: str, folder: str) -> Path:
    """A new output folder ``{prefix}_{name}_{time}`` in the export folder (or the studio's
    temporary ``folder``)."""
    root = core.export_dir if core.export_dir is not None else core.temp_dir() / folder
    root.mkdir(parents=True, exist_ok=True)
    out = F.unique_target(root, f"{prefix}_{name}_{time.strftime('%Y%m%d-%H%M%S')}")
    out.mkdir()
    return out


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
    #: the ranking (summary keys, ``-`` = higher is better); None: the sweep's default
    rank_by: tuple[str, ...] | None = None


class Tuner:
    """The Tune tab's sweeps of one studio. ``running`` (the sweep in progress, guarded by
    ``core.state_lock``), ``job`` (the newest one, running or finished) and ``result`` (the
    newest finished one). ``set_values`` applies a combination like a slider change."""

    def __init__(
        self,
        core: StudioCore,
        set_values: Callable[[Mapping[str, Any], Any], Future[Any] | None],
    ) -> None:
        self.core = core
        self._set_values = set_values
        self.workers = max(1, min(2, (os.cpu_count() or 1) - 1))
        self.running: SweepJob | None = None
        self.job: SweepJob | None = None
        self.result: SweepResult | None = None

    def start(
        self,
        names: Sequence[str],
        rel_step: Any = 0.2,
        repeats: Any = 2,
        client: Any = None,
        *,
        rank_by: Sequence[str] | None = None,
    ) -> SweepJob | None:
        """Start a small sweep around the current parameters on the current scenario, in a
        background thread (returns at once; None if refused). Progress, the ranked table and
        *Apply best* appear in the Tune tab; ``job.finished`` is set at the end."""
        core = self.core
        if core.closing:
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
            core.notify(client, "Sweep not started", err, error=True)
            return None
        ranking = tuple(str(r) for r in rank_by) if rank_by else None
        if ranking is not None and not all(r.lstrip("-") in RANK_METRICS for r in ranking):
            core.notify(client, "Sweep not started", f"unknown ranking {ranking!r}", error=True)
            return None
        job = SweepJob(picked, step, int(reps), client, rank_by=ranking)
        with core.state_lock:
            if self.running is not None:
                busy = True
            else:
                busy = False
                self.running = self.job = job
        if busy:
            core.notify(client, "Sweep not started", "a sweep is already running", error=True)
            return None
        if core.panels is not None:
            core.panels.set_sweep_running(True)
            core.panels.set_sweep_progress(0.0, "**preparing** the sweep...")
            core.panels.set_sweep_table("", can_apply=False)
        job.thread = threading.Thread(
            target=self._main, args=(job,), name="studio-sweep", daemon=True
        )
        job.thread.start()
        return job

    def cancel(self, client: Any = None) -> bool:
        """Interrupt the running sweep: runs in progress finish, the rest are dropped and the
        finished ones are ranked. False if no sweep runs."""
        job = self.running
        if job is None:
            return False
        job.cancel.set()
        if self.core.panels is not None:
            self.core.panels.cancel_sweep.disabled = True
            self._progress(job)
        return True

    def stop(self) -> None:
        """Cancel the running sweep and wait (bounded) for its thread."""
        job = self.running
        if job is not None:
            job.cancel.set()
            if job.thread is not None and job.thread is not threading.current_thread():
                job.thread.join(SWEEP_JOIN_TIMEOUT)

    def apply_best(self, client: Any = None) -> Future[Any] | None:
        """Set the swept parameters to the newest sweep's best combination (validated like a
        slider change; every control follows)."""
        res = self.result
        best = res.best if res is not None else None
        if res is None or best is None:
            self.core.notify(client, "Nothing to apply", "run a sweep first", error=True)
            return None
        combo = res.sweep.combos[int(best["combo"])]
        fut = self._set_values(dict(combo), client)
        if fut is None:
            return None

        def done(f: Future[Any]) -> None:
            if not f.cancelled() and f.exception() is None:
                self.core.notify(client, "Applied best", describe(combo))

        fut.add_done_callback(done)
        return fut

    # ------------------------------------------------------------------ the sweep thread

    def _scenario_path(self, sc: Scenario) -> Path:
        return scenario_file_for_runs(self.core, sc, prefix="sweep")

    def _out_dir(self, name: str) -> Path:
        return runs_out_dir(self.core, name, prefix="sweep", folder="sweeps")

    def _progress(self, job: SweepJob) -> None:
        panels = self.core.panels
        if panels is None or self.core.closing:
            return
        state = "cancelling" if job.cancel.is_set() else "running"
        frac = job.done / job.total if job.total else 0.0
        elapsed = time.perf_counter() - job.started
        text = sweep_progress_text(job.done, job.total, elapsed, state=state)
        if state == "cancelling":
            text += " (the runs in progress finish first)"
        panels.set_sweep_progress(frac, text)

    def _main(self, job: SweepJob) -> None:
        try:
            sc = self.core.current_scenario(timeout=10.0)
            if job.cancel.is_set():
                return
            sweep = small_sweep_around(
                sc.params,
                self._scenario_path(sc),
                names=job.names,
                rel_step=job.rel_step,
                repeats=job.repeats,
            )
            if job.rank_by is not None:
                sweep = dataclasses.replace(sweep, rank_by=job.rank_by)
            job.sweep, job.total = sweep, sweep.total_runs
            job.out_dir = self._out_dir(sc.name)
            job.started = time.perf_counter()
            self._progress(job)

            def on_row(_row: Any) -> None:
                job.done += 1
                self._progress(job)
                if job.cancel.is_set():
                    raise KeyboardInterrupt  # execute() stops cleanly and keeps the rows

            if job.cancel.is_set():
                return
            job.result = execute(
                sweep,
                out_dir=job.out_dir,
                workers=max(1, min(self.workers, sweep.total_runs)),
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
                self._finished(job)
            finally:
                job.finished.set()

    def _finished(self, job: SweepJob) -> None:
        core = self.core
        with core.state_lock:
            if self.running is job:
                self.running = None
        res = job.result
        if res is not None:
            self.result = res
        if core.closing:
            return
        panels = core.panels
        elapsed = time.perf_counter() - job.started
        if job.error is not None:
            if panels is not None:
                panels.set_sweep_running(False)
                panels.set_sweep_progress(0.0, f"**failed**: {html.escape(job.error)}")
            core.notify(job.client, "Sweep failed", job.error, error=True)
            return
        if res is None:  # cancelled before any run started
            if panels is not None:
                panels.set_sweep_running(False)
                panels.set_sweep_progress(0.0, "**cancelled** before any run")
            core.notify(job.client, "Sweep cancelled", "no run was started")
            return
        state = "cancelled" if res.interrupted else "done"
        best = res.best
        text = sweep_progress_text(len(res.rows), res.total, elapsed, state=state)
        where = (
            f"results in {res.out_dir}"
            if core.export_dir is not None
            else "results in a temporary folder (start the studio with an export folder to keep "
            "them)"
        )
        if panels is not None:
            table = tune_table_markdown(
                res.summary, res.sweep.swept, limit=TUNE_TABLE_ROWS, rank_by=res.sweep.rank_by
            )
            head = ""
            if best is not None:
                head = f"**Best** (rank 1): {best_text(best, res.sweep.combos[best['combo']])}\n\n"
            panels.set_sweep_running(False)
            panels.set_sweep_progress(len(res.rows) / res.total if res.total else 1.0, text)
            panels.set_sweep_table(
                html.escape(head, quote=False) + table + f"\n\n{html.escape(where)}\n",
                can_apply=best is not None,
            )
        body = f"{len(res.rows)} of {res.total} runs in {res.wall_time:.1f} s"
        if best is not None:
            body += f"; best (rank 1): {best_text(best, res.sweep.combos[best['combo']])}"
        core.notify(job.client, f"Sweep {state}", f"{body}; {where}")

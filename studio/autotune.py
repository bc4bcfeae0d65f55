"""The Tune tab's *Auto-tune*: a Bayesian tuning study (:func:`planner.tuning.tune.tune`)
around the current parameters on the current scenario, in a background thread.

Choose the parameters (gains, distances and the fixes' switches), the budget (trials) and
the spread of the search (numbers in ``[v / (1 + spread), v * (1 + spread)]``); watch the
trials done, the best so far and a live history plot; *Apply best* sets the best trial's
values like a slider change; the held-out score (the same scenario with seeds the study
never saw) of the best trial is shown next to the current values'. Cancel stops after the
runs in progress. At most one study at a time.
"""

from __future__ import annotations

import dataclasses
import html
import logging
import math
import os
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import CancelledError, Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import viser

from planner.config.params import param_info
from planner.errors import HybridPlannerError
from planner.sim.scenario import Scenario
from planner.tuning.spec import describe
from planner.tuning.study import TrialRecord
from planner.tuning.tune import TuneResult, tune
from planner.tuning.tune_report import candidate_entries
from planner.tuning.tune_spec import Objective, spec_around
from studio.core import StudioCore
from studio.panels import TUNE_PARAMS
from studio.param_controls import param_hint
from studio.tune import runs_out_dir, scenario_file_for_runs

log = logging.getLogger(__name__)

#: Parameters Auto-tune can search (the sweep's, plus two switches of the fixes).
AUTOTUNE_PARAMS = (*TUNE_PARAMS, "apf_local.use_lowpass", "apf_local.use_pid")
AUTOTUNE_DEFAULT = ("apf_local.att_gain", "apf_local.rep_gain", "apf_local.rho0")
TRIALS_MIN, TRIALS_MAX, TRIALS_DEFAULT = 2, 200, 16
SPREAD_MIN, SPREAD_MAX, SPREAD_DEFAULT = 0.1, 1.0, 0.5
REPEATS_MAX = 5
#: The objective menu: label -> what the study maximises.
OBJECTIVES = {
    "success, then time": Objective(),
    "BARN metric": Objective(kind="barn"),
}
OBJECTIVE_DEFAULT = "success, then time"
JOIN_TIMEOUT = 20.0


@dataclass
class AutoTuneJob:
    """One Auto-tune study, run by a background thread."""

    names: tuple[str, ...]
    trials: int
    spread: float
    repeats: int
    client: Any = None
    objective: str = "success, then time"
    out_dir: Path | None = None
    done: int = 0
    best_value: float | None = None
    best_number: int | None = None
    best_values: tuple[tuple[str, Any], ...] = ()
    history: list[tuple[int, float, float]] = dataclasses.field(default_factory=list)
    started: float = dataclasses.field(default_factory=time.perf_counter)
    cancel: threading.Event = dataclasses.field(default_factory=threading.Event)
    finished: threading.Event = dataclasses.field(default_factory=threading.Event)
    thread: threading.Thread | None = None
    result: TuneResult | None = None
    error: str | None = None


def _number(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


class AutoTuner:
    """Auto-tune of one studio: ``running`` (guarded by ``core.state_lock``), ``job`` (the
    newest) and ``result`` (the newest finished :class:`~planner.tuning.tune.TuneResult`).
    ``set_values`` applies values like a slider change."""

    def __init__(
        self,
        core: StudioCore,
        set_values: Callable[[Mapping[str, Any], Any], Future[Any] | None],
    ) -> None:
        self.core = core
        self._set_values = set_values
        self.workers = max(1, min(2, (os.cpu_count() or 1) - 1))
        self.running: AutoTuneJob | None = None
        self.job: AutoTuneJob | None = None
        self.result: TuneResult | None = None
        self.ui: dict[str, Any] = {}

    # ------------------------------------------------------------------ the panel

    def build(self, server: viser.ViserServer, tab: Any) -> None:
        """Add the *Auto-tune* folder to the Tune tab ``tab``."""
        gui = server.gui
        ui = self.ui
        with tab, gui.add_folder("Auto-tune", expand_by_default=True):
            gui.add_markdown(
                "Bayesian search (Optuna TPE, median pruning) around the current values on the "
                "current scenario; scored again on seeds it never saw (held out)."
            )
            ui["params"] = {}
            with gui.add_folder("Parameters to tune", expand_by_default=False):
                for path in AUTOTUNE_PARAMS:
                    info = param_info(path)
                    ui["params"][path] = gui.add_checkbox(
                        info.name, path in AUTOTUNE_DEFAULT, hint=param_hint(info)
                    )
            ui["trials"] = gui.add_slider(
                "trials",
                min=TRIALS_MIN,
                max=TRIALS_MAX,
                step=1,
                initial_value=TRIALS_DEFAULT,
                hint="the study's budget: parameter sets tried (bad ones are pruned early)",
            )
            ui["spread"] = gui.add_slider(
                "spread",
                min=SPREAD_MIN,
                max=SPREAD_MAX,
                step=0.05,
                initial_value=SPREAD_DEFAULT,
                hint="search each number in [v / (1 + spread), v x (1 + spread)]",
            )
            ui["repeats"] = gui.add_slider(
                "repeats",
                min=1,
                max=REPEATS_MAX,
                step=1,
                initial_value=2,
                hint="runs per trial with different seeds (and as many held-out seeds)",
            )
            ui["objective"] = gui.add_dropdown(
                "objective",
                tuple(OBJECTIVES),
                initial_value=OBJECTIVE_DEFAULT,
                hint="what a trial maximises: the success rate, then the mean time to goal; "
                "or BARN's metric, success x OT / clip(T, 2 OT, 8 OT) with OT = the first "
                "plan's length / 2 m/s (rewards speed, at most 0.5)",
            )
            ui["start"] = gui.add_button("Auto-tune", icon=viser.Icon.SPARKLES)
            ui["cancel"] = gui.add_button(
                "Cancel auto-tune",
                icon=viser.Icon.X,
                disabled=True,
                hint="stop after the runs in progress; the finished trials are kept",
            )
            ui["progress"] = gui.add_progress_bar(0.0)
            ui["status"] = gui.add_markdown("*no study yet*")
            z = np.zeros(1)
            ui["plot"] = gui.add_uplot(
                (z, z.copy(), z.copy()),
                (
                    viser.uplot.Series(label="trial"),
                    viser.uplot.Series(
                        label="objective",
                        stroke="#1964ff",
                        width=0,
                        points={"show": True, "size": 6},
                    ),
                    viser.uplot.Series(label="best so far", stroke="#d66e14", width=2),
                ),
                title="optimisation history",
                aspect=2.0,
                scales={"x": viser.uplot.Scale(time=False)},
            )
            ui["apply"] = gui.add_button(
                "Apply best trial",
                icon=viser.Icon.CHECK,
                color="green",
                disabled=True,
                hint="set the tuned parameters to the best trial's values",
            )
            ui["held_out"] = gui.add_markdown("")

        def on_start(e: Any) -> None:
            self.start(**self.request(), client=e.client)

        def on_cancel(e: Any) -> None:
            self.cancel(e.client)

        def on_apply(e: Any) -> None:
            self.apply_best(e.client)

        ui["start"].on_click(on_start)
        ui["cancel"].on_click(on_cancel)
        ui["apply"].on_click(on_apply)

    def request(self) -> dict[str, Any]:
        """The panel's choices (unvalidated: :meth:`start` checks them)."""
        ui = self.ui
        return {
            "names": [p for p, h in ui["params"].items() if bool(h.value)],
            "trials": ui["trials"].value,
            "spread": ui["spread"].value,
            "repeats": ui["repeats"].value,
            "objective": ui["objective"].value,
        }

    def _show(
        self,
        *,
        running: bool | None = None,
        status: str | None = None,
        fraction: float | None = None,
    ) -> None:
        ui = self.ui
        if not ui or self.core.closing:
            return
        if running is not None:
            ui["start"].disabled = running
            ui["cancel"].disabled = not running
            ui["progress"].animated = running
            if running:
                ui["apply"].disabled = True
                ui["held_out"].content = ""
        if fraction is not None:
            f = fraction if math.isfinite(fraction) else 0.0
            ui["progress"].value = float(min(max(100.0 * f, 0.0), 100.0))
        if status is not None:
            ui["status"].content = status

    # ------------------------------------------------------------------ actions

    def start(
        self,
        names: Sequence[str],
        trials: Any = TRIALS_DEFAULT,
        spread: Any = SPREAD_DEFAULT,
        repeats: Any = 2,
        client: Any = None,
        objective: str = OBJECTIVE_DEFAULT,
    ) -> AutoTuneJob | None:
        """Start a study in a background thread (returns at once; None if refused).
        ``objective``: a key of :data:`OBJECTIVES`."""
        core = self.core
        if core.closing:
            return None
        n, s, r = _number(trials), _number(spread), _number(repeats)
        picked = tuple(str(x) for x in names)
        err = ""
        if not picked:
            err = "tick at least one parameter to tune"
        elif not (math.isfinite(n) and n == int(n) and TRIALS_MIN <= n <= TRIALS_MAX):
            err = f"trials must be a whole number {TRIALS_MIN} to {TRIALS_MAX}, got {trials!r}"
        elif not (math.isfinite(s) and SPREAD_MIN - 1e-9 <= s <= SPREAD_MAX + 1e-9):
            err = f"the spread must be {SPREAD_MIN:g} to {SPREAD_MAX:g}, got {spread!r}"
        elif not (math.isfinite(r) and r == int(r) and 1 <= r <= REPEATS_MAX):
            err = f"repeats must be a whole number 1 to {REPEATS_MAX}, got {repeats!r}"
        elif objective not in OBJECTIVES:
            err = f"the objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}"
        if err:
            core.notify(client, "Auto-tune not started", err, error=True)
            return None
        job = AutoTuneJob(picked, int(n), s, int(r), client, objective=str(objective))
        with core.state_lock:
            busy = self.running is not None
            if not busy:
                self.running = self.job = job
        if busy:
            core.notify(client, "Auto-tune not started", "a study is already running", error=True)
            return None
        self._show(running=True, status="**preparing** the study...", fraction=0.0)
        self._plot(job)
        job.thread = threading.Thread(
            target=self._main, args=(job,), name="studio-autotune", daemon=True
        )
        job.thread.start()
        return job

    def cancel(self, client: Any = None) -> bool:
        """Stop the running study after the runs in progress. False if none runs."""
        job = self.running
        if job is None:
            return False
        job.cancel.set()
        if self.ui:
            self.ui["cancel"].disabled = True
            self._show(status=self._status(job, "cancelling") + " (the runs in progress finish)")
        return True

    def stop(self) -> None:
        """Cancel the running study and wait (bounded) for its thread."""
        job = self.running
        if job is not None:
            job.cancel.set()
            if job.thread is not None and job.thread is not threading.current_thread():
                job.thread.join(JOIN_TIMEOUT)

    def apply_best(self, client: Any = None) -> Future[Any] | None:
        """Set the tuned parameters to the newest study's best trial (validated like a
        slider change; every control follows)."""
        res = self.result
        best = res.best if res is not None else None
        if best is None:
            self.core.notify(client, "Nothing to apply", "run Auto-tune first", error=True)
            return None
        fut = self._set_values(dict(best.values), client)
        if fut is None:
            return None

        def done(f: Future[Any]) -> None:
            if not f.cancelled() and f.exception() is None:
                self.core.notify(client, "Applied best trial", describe(best.values))

        fut.add_done_callback(done)
        return fut

    # ------------------------------------------------------------------ the study thread

    def _scenario_path(self, sc: Scenario) -> Path:
        return scenario_file_for_runs(self.core, sc, prefix="autotune")

    def _out_dir(self, name: str) -> Path:
        return runs_out_dir(self.core, name, prefix="autotune", folder="autotune")

    def _status(self, job: AutoTuneJob, state: str) -> str:
        elapsed = time.perf_counter() - job.started
        best = (
            f"; best so far **{job.best_value:.4f}** ({job.objective}; trial {job.best_number}: "
            f"{html.escape(describe(job.best_values))})"
            if job.best_value is not None
            else ""
        )
        return f"**{state}**: {job.done} / {job.trials} trials, {elapsed:.0f} s{best}"

    def _plot(self, job: AutoTuneJob) -> None:
        if not self.ui or self.core.closing:
            return
        if job.history:
            h = np.asarray(job.history, dtype=float)
            data = (h[:, 0], h[:, 1], h[:, 2])
        else:
            z = np.zeros(1)
            data = (z, z.copy(), z.copy())
        self.ui["plot"].data = data

    def _on_trial(self, job: AutoTuneJob, rec: TrialRecord, study: Any) -> None:
        job.done += 1
        if rec.state == "COMPLETE" and rec.values:
            v = float(rec.values[0])
            if job.best_value is None or v > job.best_value:
                job.best_value, job.best_number = v, rec.number
                job.best_values = tuple(rec.params.items())
            job.history.append((rec.number, v, job.best_value))
            self._plot(job)
        state = "cancelling" if job.cancel.is_set() else "running"
        self._show(status=self._status(job, state), fraction=job.done / job.trials)

    def _main(self, job: AutoTuneJob) -> None:
        try:
            sc = self.core.current_scenario(timeout=10.0)
            if job.cancel.is_set():
                return
            spec = spec_around(
                sc.params,
                self._scenario_path(sc),
                names=job.names,
                spread=job.spread,
                repeats=job.repeats,
                held_out_repeats=job.repeats,
                objective=OBJECTIVES[job.objective],
            )
            job.out_dir = self._out_dir(sc.name)
            job.started = time.perf_counter()
            self._show(status=self._status(job, "running"))
            job.result = tune(
                spec,
                out_dir=job.out_dir,
                trials=job.trials,
                workers=self.workers,
                progress=None,
                on_trial=lambda rec, study: self._on_trial(job, rec, study),
                should_stop=job.cancel.is_set,
            )
        except (CancelledError, TimeoutError):
            job.error = "the simulator did not answer (busy or stopping)"
        except (HybridPlannerError, OSError) as exc:
            job.error = str(exc)
        except Exception as exc:
            log.exception("auto-tune failed")
            job.error = f"{type(exc).__name__}: {exc}"
        finally:
            try:
                self._finished(job)
            finally:
                job.finished.set()

    def held_out_markdown(self, res: TuneResult) -> str:
        """The held-out score of the best trial next to the current values'."""
        spec = res.run.spec
        if res.held_rows is None or res.best is None:
            return "*no held-out score (cancelled, or no trial completed)*"
        entries = candidate_entries(res.held_rows, res.candidates[:2], spec)
        lines = [
            "**Held out** (seeds the study never saw)",
            "",
            "| | success | time (s) | min clearance (m) | score |",
            "|---|---:|---:|---:|---:|",
        ]
        for i, c in enumerate(res.candidates[:2]):
            e = entries.get(i)
            if e is None:
                continue
            t = e.get("time_to_goal_mean")
            cl = e.get("min_clearance_mean")
            lines.append(
                f"| {c.label} | {100 * float(e['success_rate']):.0f}% | "
                f"{'-' if t is None else f'{t:.2f}'} | {'-' if cl is None else f'{cl:.3f}'} | "
                f"{float(e['score']):.4f} |"
            )
        return "\n".join(lines) + "\n"

    def _finished(self, job: AutoTuneJob) -> None:
        core = self.core
        with core.state_lock:
            if self.running is job:
                self.running = None
        res = job.result
        if res is not None:
            self.result = res
        if core.closing:
            return
        if job.error is not None:
            self._show(running=False, status=f"**failed**: {html.escape(job.error)}")
            core.notify(job.client, "Auto-tune failed", job.error, error=True)
            return
        if res is None:
            self._show(running=False, status="**cancelled** before any trial")
            core.notify(job.client, "Auto-tune cancelled", "no trial was run")
            return
        state = "cancelled" if res.run.interrupted else "done"
        self._show(running=False, status=self._status(job, state), fraction=1.0)
        where = (
            f"results in {res.run.out_dir}"
            if core.export_dir is not None
            else "results in a temporary folder (start the studio with an export folder to keep "
            "them)"
        )
        if self.ui:
            self.ui["held_out"].content = self.held_out_markdown(res) + f"\n{html.escape(where)}\n"
            self.ui["apply"].disabled = res.best is None
        body = f"{job.done} trials in {time.perf_counter() - job.started:.0f} s"
        if res.best is not None:
            body += f"; best: {describe(res.best.values)}"
        core.notify(job.client, f"Auto-tune {state}", f"{body}; {where}")

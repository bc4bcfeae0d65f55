"""The tuning study: Optuna asks for parameters, the sweep backends run each trial's runs.

:func:`run_study` drives one Optuna study (ask and tell) over the runs of
:func:`planner.tuning.execution.run_one`, on local worker processes or a Dask cluster (the
sweep's backends). A trial runs its scenarios in order (the repeats of a scenario in
parallel); after each scenario it reports its objective so far and the pruner may stop it
(a bad trial costs its first scenarios only). Several trials are in flight when there are
more worker slots than repeats. Finished runs are appended to ``runs.csv`` (keyed like a
sweep's: a re-run trial with the same parameters reuses them).

The study lives in one storage (Optuna's journal file ``study.journal`` in the output
folder by default, or an SQLite URL): run the same command again after Ctrl-C, SIGTERM or a
crash and it resumes; trials cut off mid-way are marked failed ("interrupted") and their
parameters queued again, so they finish from their runs already in runs.csv. A trial whose
parameters a scenario rejects, or whose run raises, is marked failed and the study goes on.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, TextIO

from planner.tuning.execution import MAX_WORKERS, _DaskBackend, _LocalBackend, check_output_folder
from planner.tuning.objective import score, trial_summary
from planner.tuning.runlog import RunLog, run_columns
from planner.tuning.spec import Assignment, Row, RunSpec, SweepError, Value
from planner.tuning.tune_spec import MAX_TRIALS, Dimension, TuneError, TuneSpec

if TYPE_CHECKING:
    import optuna


# ============================================================================ Optuna glue


def _optuna() -> Any:
    try:
        import optuna
    except ImportError:
        raise TuneError("tuning needs Optuna: pip install optuna") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def distributions(space: Sequence[Dimension]) -> dict[str, Any]:
    """The Optuna distribution of each dimension, by parameter path."""
    optuna = _optuna()
    D = optuna.distributions
    out: dict[str, Any] = {}
    for d in space:
        if d.kind == "choice":
            out[d.path] = D.CategoricalDistribution(list(d.choices))
        elif d.kind == "int":
            out[d.path] = D.IntDistribution(
                int(d.low), int(d.high), log=d.log, step=int(d.step or 1)
            )
        else:
            out[d.path] = D.FloatDistribution(d.low, d.high, log=d.log, step=d.step)
    return out


def assignment(space: Sequence[Dimension], params: dict[str, Any]) -> Assignment:
    """A trial's parameters as a sweep combination (space order; floats to 6 digits)."""
    out: list[tuple[str, Value]] = []
    for d in space:
        v = params[d.path]
        if d.kind == "float" and d.step is None:
            v = min(max(float(f"{float(v):.6g}"), d.low), d.high)
        out.append((d.path, v))
    return tuple(out)


def _sampler(spec: TuneSpec, *, resumed: int = 0) -> Any:
    """The spec's sampler, seeded by the spec's seed + the trials already in the study (a
    resumed study must not replay the draws of its first run)."""
    optuna = _optuna()
    S = optuna.samplers
    seed = spec.seed + resumed
    if spec.sampler == "random":
        return S.RandomSampler(seed=seed)
    if spec.sampler == "nsga2":
        return S.NSGAIISampler(seed=seed)
    return S.TPESampler(seed=seed, n_startup_trials=spec.startup_trials)


def _pruner(spec: TuneSpec) -> Any:
    optuna = _optuna()
    if spec.pruner == "none" or spec.objective.kind == "multi":
        return optuna.pruners.NopPruner()
    # step k is reported after k + 1 scenarios: no pruning before prune_after scenarios
    return optuna.pruners.MedianPruner(
        n_startup_trials=spec.startup_trials, n_warmup_steps=spec.prune_after - 1
    )


def _storage(url: str | None, out: Path) -> Any:
    optuna = _optuna()
    if url is None or not str(url).strip():
        from optuna.storages.journal import JournalFileBackend

        return optuna.storages.JournalStorage(JournalFileBackend(str(out / "study.journal")))
    text = str(url).strip()
    if text.startswith("sqlite:///"):
        return text
    if "://" in text:
        raise TuneError(f"--storage {text!r}: expected sqlite:///FILE.db or a journal file path")
    from optuna.storages.journal import JournalFileBackend

    return optuna.storages.JournalStorage(JournalFileBackend(text))


def open_study(spec: TuneSpec, *, out: Path, storage: str | None = None) -> optuna.Study:
    """Create the study or load it from its storage (same name, same directions)."""
    optuna = _optuna()
    try:
        study = optuna.create_study(
            storage=_storage(storage, out),
            study_name=spec.name,
            directions=spec.objective.directions,
            sampler=_sampler(spec),
            pruner=_pruner(spec),
            load_if_exists=True,
        )
    except ValueError as exc:
        raise TuneError(f"cannot open the study {spec.name}: {exc}") from None
    resumed = len(study.get_trials(deepcopy=False))
    if resumed:
        study.sampler = _sampler(spec, resumed=resumed)
    want = spec.objective.directions
    have = [d.name.lower() for d in study.directions]
    if have != want:
        raise TuneError(
            f"the study {spec.name} in this storage optimises {len(have)} objective(s), the spec "
            f"{len(want)}: use another --out folder or --storage"
        )
    for key, mine in (
        ("space", "; ".join(d.describe() for d in spec.space)),
        ("objective", f"{spec.objective.describe()}, floor {spec.clearance_floor:g} m"),
        ("suite", f"{spec.runs_per_trial} runs: " + ", ".join(map(str, spec.tuning.scenarios))),
    ):
        stored = study.user_attrs.get(key)
        if stored is None:
            study.set_user_attr(key, mine)
        elif stored != mine:
            raise TuneError(
                f"the study {spec.name} in this storage has another {key} ({stored}): use "
                "another --out folder or --storage"
            )
    return study


# ============================================================================ the driver


@dataclass
class _Trial:
    """A trial in flight: its run specs by scenario, the step running, the rows so far."""

    trial: Any
    values: Assignment
    steps: list[list[RunSpec]]
    step: int = 0
    rows: list[Row] = field(default_factory=list)
    pending: dict[Any, RunSpec] = field(default_factory=dict)
    step_rows: list[Row] = field(default_factory=list)
    started: float = field(default_factory=time.perf_counter)


@dataclass(frozen=True)
class TrialRecord:
    """One finished trial (any state), as trials.csv lists it."""

    number: int
    state: str  # COMPLETE, PRUNED, FAIL
    values: tuple[float, ...] | None
    params: dict[str, Any]
    runs: int
    summary: dict[str, Any]
    message: str = ""
    duration: float = 0.0


@dataclass
class StudyRun:
    """What :func:`run_study` did (the study itself and this command's share of it)."""

    spec: TuneSpec
    study: Any
    out_dir: Path
    executed: int = 0
    reused: int = 0
    interrupted: bool = False
    new_trials: int = 0
    wall_time: float = 0.0
    where: str = ""


def _interrupted(study: Any) -> set[int]:
    return set(study.user_attrs.get("interrupted", []))


def _counted(study: Any) -> int:
    """Trials that count against the budget: finished, not cut off by an interruption."""
    optuna = _optuna()
    S = optuna.trial.TrialState
    cut = _interrupted(study)
    n = 0
    for t in study.get_trials(deepcopy=False):
        if t.state in (S.COMPLETE, S.PRUNED) or (t.state == S.FAIL and t.number not in cut):
            n += 1
    return n


def _requeue_stale(study: Any) -> int:
    """Trials left RUNNING by a crash: marked failed (interrupted) and queued again."""
    optuna = _optuna()
    S = optuna.trial.TrialState
    stale = study.get_trials(deepcopy=False, states=(S.RUNNING,))
    _interrupt(study, [(t.number, t.params) for t in stale])
    return len(stale)


def _interrupt(study: Any, trials: Sequence[tuple[int, dict[str, Any]]]) -> None:
    """Mark these running trials failed (listed in the study's ``interrupted`` attribute,
    so they do not count against the budget) and queue their parameters again."""
    if not trials:
        return
    optuna = _optuna()
    study.set_user_attr("interrupted", sorted(_interrupted(study) | {n for n, _ in trials}))
    for number, params in trials:
        study.tell(number, state=optuna.trial.TrialState.FAIL, skip_if_finished=True)
        study.enqueue_trial(params, skip_if_exists=False)


#: How long an interrupted study waits for the runs in progress (s).
STOP_WAIT = 120.0


def _stop_local(backend: _LocalBackend, futures: Sequence[Any]) -> list[Any]:
    """Ctrl-C on local processes: cancel what has not started, wait (bounded, and a second
    Ctrl-C ends the wait) for the runs in progress; returns the futures that finished. An
    interrupt while the pool was starting its workers cannot hang here."""
    for f in futures:
        f.cancel()
    backend.pool.shutdown(wait=False, cancel_futures=True)
    running = [f for f in futures if not f.cancelled()]
    try:
        cf.wait(running, timeout=STOP_WAIT)
    except KeyboardInterrupt:
        pass
    return [f for f in running if f.done() and not f.cancelled() and f.exception() is None]


def _wait_any(backend: Any, futures: Sequence[Any], timeout: float) -> list[Any]:
    if isinstance(backend, _LocalBackend):
        finished, _ = cf.wait(list(futures), timeout=timeout, return_when=cf.FIRST_COMPLETED)
        return list(finished)
    end = time.monotonic() + timeout
    while True:
        done = [f for f in futures if f.done()]
        if done or time.monotonic() >= end:
            return done
        time.sleep(0.02)


def _fmt_values(values: Sequence[float] | None) -> str:
    if values is None:
        return "-"
    return ", ".join(f"{v:.6g}" for v in values)


def run_study(
    spec: TuneSpec,
    *,
    out_dir: str | os.PathLike[str],
    trials: int = 50,
    timeout: float | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    storage: str | None = None,
    progress: TextIO | Literal["stderr"] | None = "stderr",
    on_trial: Callable[[TrialRecord, Any], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    max_runs: int | None = None,
) -> StudyRun:
    """Run the study until it holds ``trials`` finished trials (resuming what the storage
    holds) or ``timeout`` seconds pass (no new trial then; those in flight finish).

    ``on_trial(record, study)`` is called after each trial finishes; ``should_stop()``
    (polled) or a KeyboardInterrupt stops it like Ctrl-C: runs in progress are waited for
    (local) or cancelled (Dask), trials in flight marked interrupted and queued again.
    ``max_runs`` caps the simulations this call runs: a trial starts only if it cannot
    take the total past the cap (counting every trial in flight as if it ran to the end).
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or not 1 <= trials <= MAX_TRIALS:
        raise TuneError(f"--trials must be from 1 to {MAX_TRIALS:,}, got {trials!r}")
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise TuneError(f"--timeout must be a positive number of seconds, got {timeout!r}")
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise TuneError(f"--workers must be from 1 to {MAX_WORKERS}, got {workers}")
    if scheduler is not None and not str(scheduler).strip():
        raise TuneError("--scheduler needs an address, e.g. tcp://HOST:8786")
    if workers is not None and scheduler:
        raise TuneError("--workers does not apply with --scheduler (the cluster has its own)")
    optuna = _optuna()
    t_start = time.perf_counter()
    out = Path(out_dir)
    check_output_folder(out)
    dask = _DaskBackend(scheduler) if scheduler else None
    try:
        out.mkdir(parents=True, exist_ok=True)
        study = open_study(spec, out=out, storage=storage)
        log = RunLog(out / "runs.csv", run_columns(spec.tuning))
    except BaseException:
        if dask is not None:
            dask.close()
        raise
    stream = sys.stderr if progress == "stderr" else progress

    def say(text: str) -> None:
        if stream is not None:
            print(text, file=stream, flush=True)

    result = StudyRun(spec=spec, study=study, out_dir=out)
    requeued = _requeue_stale(study)
    if spec.start_at_reference and not study.trials and spec.in_space(spec.reference):
        study.enqueue_trial(dict(spec.reference))  # trial 0: the values to beat
    dists = distributions(spec.space)
    backend: Any = None
    inflight: list[_Trial] = []
    scenarios = {str(p): spec.tuning.scenario(j) for j, p in enumerate(spec.tuning.scenarios)}
    try:
        done_before = _counted(study)
        if done_before >= trials:
            say(
                f"tune {spec.name}: the study already holds {done_before} trials (--trials "
                f"{trials})"
            )
            return result
        if dask is not None:
            backend, dask = dask, None
            slots = backend.slots
        else:
            slots = max(1, min(workers or os.cpu_count() or 1, MAX_WORKERS))
            backend = _LocalBackend(slots)
        result.where = backend.where
        say(
            f"tune {spec.name}: {spec.objective.describe()}; {len(spec.space)} parameters, "
            f"{spec.runs_per_trial} runs per trial ({len(spec.tuning.scenarios)} scenarios x "
            f"{spec.tuning.repeats} repeats); {done_before} trials done, up to "
            f"{trials - done_before} more on {backend.where}"
            + (f"; {requeued} interrupted trial(s) queued again" if requeued else "")
        )
        asked = 0
        deadline = None if timeout is None else time.monotonic() + timeout

        def finish(t: _Trial, state: str, values: tuple[float, ...] | None, msg: str) -> None:
            S = optuna.trial.TrialState
            if msg:
                t.trial.set_user_attr("message", msg[:500])
            summ = trial_summary(t.rows, spec.clearance_floor)
            t.trial.set_user_attr("runs", len(t.rows))
            t.trial.set_user_attr(
                "summary", {k: v for k, v in summ.items() if isinstance(v, int | float | None)}
            )
            if state == "COMPLETE":
                study.tell(t.trial, list(values or ()))
            else:
                study.tell(t.trial, state=S.PRUNED if state == "PRUNED" else S.FAIL)
            result.new_trials += 1
            rec = TrialRecord(
                number=t.trial.number,
                state=state,
                values=values,
                params=dict(t.values),
                runs=len(t.rows),
                summary=summ,
                message=msg,
                duration=time.perf_counter() - t.started,
            )
            best = _best_text(study)
            what = {
                "COMPLETE": f"-> {_fmt_values(values)}",
                "PRUNED": f"pruned after {t.step}/{len(t.steps)} scenarios",
                "FAIL": f"failed: {msg}",
            }[state]
            say(f"trial {rec.number}: {what} ({rec.runs} runs){best}")
            if on_trial is not None:
                on_trial(rec, study)

        def submit_step(t: _Trial) -> None:
            todo = []
            for s in t.steps[t.step]:
                cached = log.rows.get(s.key)
                if cached is not None:
                    t.step_rows.append(dict(cached, combo=t.trial.number))
                    result.reused += 1
                else:
                    todo.append(s)
            if todo:
                t.pending = backend.submit(todo, scenarios)
            else:
                t.pending = {}

        def advance(t: _Trial) -> bool:
            """Called when a step's runs are all in: report, prune or go on. True = done."""
            while not t.pending:
                t.rows.extend(t.step_rows)
                t.step_rows = []
                t.step += 1
                single = spec.objective.kind != "multi"
                if t.step < len(t.steps):
                    if single:
                        v = score(
                            spec.objective,
                            t.rows,
                            floor=spec.clearance_floor,
                            runs=spec.runs_per_trial,
                        )
                        assert isinstance(v, float)
                        t.trial.report(v, t.step - 1)
                        if t.trial.should_prune():
                            finish(t, "PRUNED", None, "")
                            return True
                    submit_step(t)
                    continue
                v = score(
                    spec.objective, t.rows, floor=spec.clearance_floor, runs=spec.runs_per_trial
                )
                vals = (v,) if isinstance(v, float) else tuple(v)
                finish(t, "COMPLETE", vals, "")
                return True
            return False

        def start_trial() -> None:
            nonlocal asked
            trial = study.ask(dists)
            asked += 1
            values = assignment(spec.space, trial.params)
            t = _Trial(trial=trial, values=values, steps=[])
            try:
                sweep = spec.trial_sweep(values)
                specs = sweep.runs()
            except SweepError as exc:
                finish(t, "FAIL", None, str(exc).split(": ", 1)[-1])
                return
            by_scenario: dict[str, list[RunSpec]] = {}
            for s in specs:
                by_scenario.setdefault(s.scenario_path, []).append(s)
            t.steps = list(by_scenario.values())
            inflight.append(t)
            submit_step(t)
            if advance(t):
                inflight.remove(t)

        def pending_runs() -> int:
            return sum(len(t.pending) for t in inflight)

        def within_budget() -> bool:
            if max_runs is None:
                return True
            committed = sum(sum(len(s) for s in t.steps[t.step :]) for t in inflight)
            return result.executed + committed + spec.runs_per_trial <= max_runs

        while True:
            if should_stop is not None and should_stop():
                raise KeyboardInterrupt
            expired = deadline is not None and time.monotonic() >= deadline
            while (
                not expired
                and pending_runs() < slots
                and _counted(study) + len(inflight) < trials
                and within_budget()
            ):
                start_trial()
            if not inflight:
                break
            futs = [f for t in inflight for f in t.pending]
            for fut in _wait_any(backend, futs, 0.25):
                t = next(x for x in inflight if fut in x.pending)
                s = t.pending.pop(fut)
                try:
                    row = fut.result()
                except (KeyboardInterrupt, cf.process.BrokenProcessPool):
                    raise
                except Exception as exc:  # a run that raised: this trial fails, the study goes on
                    for other in t.pending:
                        other.cancel()
                    t.pending = {}
                    inflight.remove(t)
                    finish(
                        t,
                        "FAIL",
                        None,
                        f"run {s.scenario} seed {s.seed}: {type(exc).__name__}: {exc}",
                    )
                    continue
                row = dict(row, combo=t.trial.number)
                log.append(row)
                log.rows[row["key"]] = row
                result.executed += 1
                t.step_rows.append(row)
                if not t.pending and advance(t):
                    inflight.remove(t)
            if expired and not inflight:
                break
    except KeyboardInterrupt:
        result.interrupted = True
        if backend is not None:
            futs = [f for t in inflight for f in t.pending]
            if isinstance(backend, _LocalBackend):
                finished = _stop_local(backend, futs)
            else:
                finished = backend.stop(futs)
            for fut in finished:
                try:
                    row = fut.result()
                except Exception:
                    continue
                log.append(row)
                result.executed += 1
        _interrupt(study, [(t.trial.number, t.trial.params) for t in inflight])
        if inflight:
            say(f"interrupted: {len(inflight)} trial(s) in flight queued again (re-run to resume)")
    except cf.process.BrokenProcessPool:
        raise SweepError(
            "a worker process died; the study and its finished runs are kept (run the same "
            "command again to resume)"
        ) from None
    finally:
        if isinstance(backend, _LocalBackend) and result.interrupted:
            backend.pool.shutdown(wait=False, cancel_futures=True)  # stopped above, bounded
        elif backend is not None:
            backend.close()
        if dask is not None:
            dask.close()
        log.close()
        result.wall_time = time.perf_counter() - t_start
    return result


def _best_text(study: Any) -> str:
    try:
        if len(study.directions) > 1:
            return f"; Pareto front: {len(study.best_trials)} trials"
        b = study.best_trial
    except ValueError:
        return ""
    return f"; best {b.value:.6g} (trial {b.number})"


def evaluate(
    spec: TuneSpec,
    combos: Sequence[Assignment],
    *,
    held_out: bool,
    out_dir: Path,
    workers: int | None = None,
    scheduler: str | None = None,
) -> list[Row]:
    """Run ``combos`` (combination i = the i-th) on the held-out suite (or the tuning
    suite) with the sweep's :func:`~planner.tuning.execution.execute` (its own run log,
    resumable); returns the rows."""
    from planner.tuning.execution import execute
    from planner.tuning.tune_spec import _with_combos

    unique: list[Assignment] = []
    index: list[int] = []  # combination i is unique[index[i]] (a best trial may equal another)
    for c in combos:
        key = tuple(sorted(c))
        found = next((j for j, u in enumerate(unique) if tuple(sorted(u)) == key), None)
        if found is None:
            unique.append(c)
            found = len(unique) - 1
        index.append(found)
    base = spec.held_out if held_out else spec.tuning
    if base is None:
        return []
    sweep = _with_combos(base, tuple(unique))
    name = "held_out" if held_out else "reference"
    res = execute(
        sweep,
        out_dir=out_dir / name,
        workers=workers,
        scheduler=scheduler,
        progress=None,
    )
    return [dict(r, combo=i) for i, j in enumerate(index) for r in res.rows if r["combo"] == j]

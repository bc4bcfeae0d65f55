"""Auto-tuning: Bayesian optimisation (Optuna) of the stack's parameters over scenario suites.

:func:`tune` runs a study (:func:`planner.tuning.study.run_study`), then scores the best
trial(s) and the reference values (defaults + ``base_params``) on the held-out suite and the
reference on the tuning suite (with the sweep's :func:`~planner.tuning.execution.execute`),
and writes the outputs (:mod:`planner.tuning.tune_report`). The spec format is
:mod:`planner.tuning.tune_spec`.

Output folder: ``study.journal`` (the Optuna study; re-running resumes it), ``runs.csv``
(every trial run), ``trials.csv``, ``summary.md``, ``best.yaml`` / ``best_ros2.yaml``,
``history.png``, ``importances.png``, ``pareto.png`` (multi-objective), and the sweep
folders ``reference/`` and ``held_out/`` (the reference's and the best trials' runs).

Example (not run)::

    spec = load_tune("maps/sweeps/seed_tune.yaml")
    res = tune(spec, out_dir="/tmp/seed_tune", trials=24, workers=2)
    print(res.files["summary.md"].read_text())
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, TextIO

from planner.tuning.spec import Row, SweepError
from planner.tuning.study import StudyRun, TrialRecord, evaluate, run_study
from planner.tuning.tune_report import Candidate, candidates, write_outputs
from planner.tuning.tune_spec import MAX_TRIALS, TuneError, TuneSpec, load_tune


@dataclass
class TuneResult:
    """What :func:`tune` did: the study run, the candidates (reference first, then the
    best trial(s)), their runs on each suite (combo = candidate index) and the files."""

    run: StudyRun
    candidates: list[Candidate]
    tuning_rows: list[Row] = field(default_factory=list)
    held_rows: list[Row] | None = None
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def study(self) -> Any:
        return self.run.study

    @property
    def best(self) -> Candidate | None:
        return self.candidates[1] if len(self.candidates) > 1 else None


def tune(
    spec: TuneSpec,
    *,
    out_dir: str | os.PathLike[str],
    trials: int = 50,
    timeout: float | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    storage: str | None = None,
    progress: TextIO | Literal["stderr"] | None = "stderr",
    on_trial: Any = None,
    should_stop: Any = None,
    evaluate_best: bool = True,
) -> TuneResult:
    """Run (or resume) the study, score the best trial(s) next to the reference and write
    the outputs. Interrupted (Ctrl-C, ``should_stop``): the outputs are written from what
    finished and ``run.interrupted`` is set (the held-out scoring is skipped)."""
    out = Path(out_dir)
    run = run_study(
        spec,
        out_dir=out,
        trials=trials,
        timeout=timeout,
        workers=workers,
        scheduler=scheduler,
        storage=storage,
        progress=progress,
        on_trial=on_trial,
        should_stop=should_stop,
    )
    cands = candidates(run.study, spec)
    res = TuneResult(run=run, candidates=cands)
    notes = []
    if run.interrupted:
        notes.append("Interrupted: re-run the same command to resume the study.")
    if evaluate_best and not run.interrupted:
        try:
            res.tuning_rows = evaluate(
                spec,
                [cands[0].values],
                held_out=False,
                out_dir=out,
                workers=workers,
                scheduler=scheduler,
            )
            if spec.held_out is not None and len(cands) > 1:
                res.held_rows = evaluate(
                    spec,
                    [c.values for c in cands],
                    held_out=True,
                    out_dir=out,
                    workers=workers,
                    scheduler=scheduler,
                )
        except KeyboardInterrupt:
            run.interrupted = True
            notes.append("Interrupted while scoring the best trial(s): re-run to finish.")
    for attempt in (1, 2):  # a Ctrl-C while writing: write them again (each file atomic)
        try:
            res.files = write_outputs(
                run.study,
                spec,
                out,
                cands=cands,
                tuning_rows=res.tuning_rows,
                held_rows=res.held_rows,
                notes=notes,
            )
            break
        except KeyboardInterrupt:
            run.interrupted = True
            if attempt == 2:
                raise
    return res


# ============================================================================ CLI


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``tune SPEC.yaml [--trials N] [--timeout S] [--workers N | --scheduler ADDR]
    [--out DIR] [--storage URL]``."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "tune",
        help="auto-tune parameters over scenarios (Bayesian optimisation with Optuna)",
        description="Search the parameters of a tuning spec with Optuna (TPE, pruning), on "
        "local processes or a Dask cluster; write trials.csv, summary.md (held-out results "
        "next to the defaults), best.yaml, best_ros2.yaml and plots. Re-running the same "
        "command resumes the study.",
    )
    p.add_argument("spec", metavar="SPEC.yaml", help="tuning spec (see maps/sweeps/seed_tune.yaml)")
    p.add_argument("--trials", type=int, default=50, help="trials in the study (default 50)")
    p.add_argument("--timeout", type=float, metavar="S", help="start no trial after S seconds")
    p.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: all cores)"
    )
    p.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster, tcp://HOST:8786"
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default: ./tune-NAME); resumes")
    p.add_argument(
        "--storage",
        metavar="URL",
        help="the study's storage: sqlite:///FILE.db or a journal file (default: "
        "DIR/study.journal)",
    )
    p.set_defaults(func=cmd_tune)
    return p


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C."""


_SIGTERMS: list[int] = []


def _on_sigterm(signum: int, frame: Any) -> None:
    _SIGTERMS.append(signum)
    raise _Terminated


def cmd_tune(args: argparse.Namespace) -> int:
    """The ``tune`` subcommand: 0 when done, 130 when interrupted (Ctrl-C), 143 (SIGTERM)."""
    if not 1 <= args.trials <= MAX_TRIALS:
        raise TuneError(f"--trials must be from 1 to {MAX_TRIALS:,}, got {args.trials}")
    spec = load_tune(args.spec)
    if args.out is not None and not args.out.strip():
        raise SweepError("--out needs a folder name, got an empty one")
    out = Path(args.out) if args.out else Path(f"tune-{spec.name}")
    _SIGTERMS.clear()
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        res = tune(
            spec,
            out_dir=out,
            trials=args.trials,
            timeout=args.timeout,
            workers=args.workers,
            scheduler=args.scheduler,
            storage=args.storage,
        )
    except _Terminated:
        print("terminated", file=sys.stderr)
        return 143
    finally:
        signal.signal(signal.SIGTERM, previous)
    summary = res.files.get("summary.md")
    if summary is not None:
        print(summary.read_text(encoding="utf-8"), end="")
    r = res.run
    print(
        f"\n{r.new_trials} new trials, {r.executed} new runs ({r.reused} reused) in "
        f"{r.wall_time:.1f} s on {r.where or 'no workers'}"
    )
    for path in res.files.values():
        print(f"wrote {path}")
    if r.interrupted:
        print("interrupted: re-run the same command to resume", file=sys.stderr)
        return 143 if _SIGTERMS else 130
    return 0


__all__ = ["TrialRecord", "TuneResult", "add_cli", "cmd_tune", "load_tune", "tune"]

"""Parameter sweeps: many headless runs over a grid (or a random sample) of parameters.

A sweep runs every parameter combination on every scenario, ``repeats`` times with different
seeds (laser noise and dynamic obstacles make runs differ), in parallel on local processes or
on a Dask distributed cluster, and ranks the combinations.

Sweep file (YAML; scenario paths are relative to the sweep file)::

    name: seed_example                  # optional, a plain file name; default: the file's stem
    description: ...                    # optional
    scenarios: [../scenarios/house.yaml, ../scenarios/u_trap.yaml]
    repeats: 2                          # seeds: the scenario's seed + 0 .. repeats-1
    grid:                               # full factorial, the last key varies fastest
      apf_local.att_gain: [1.0, 1.5, 2.0]   # section.name ...
      rep_gain: [4.0, 8.0]                      # ... or a bare name if it is unique
    # or, instead of grid, a uniform random sample (reproducible by its seed):
    # sample: {n: 20, seed: 0, ranges: {att_gain: [0.5, 3.0], lookahead: [0.3, 1.0]}}
    rank_by: [-success_rate, -min_clearance_mean, time_to_goal_mean]
    base_params:                        # optional, the exported parameter YAML layout
      apf_local: {max_speed: 0.25}      # (ROS 1 or ROS 2), applied to every run

* ``grid`` values are lists (a scalar is a one-value list); each value is converted and
  checked against the parameter's type and bounds. ``sample`` draws ``n`` combinations,
  uniform in each ``[low, high]`` (numeric parameters only; integers rounded, floats kept to
  6 significant digits). ``simulation.seed`` cannot be swept: use ``repeats``.
* A run's parameters are: the scenario's parameters (with its seed and time limit), then
  ``base_params``, then the combination. Every combination is validated on every scenario
  (on that scenario's parameters, cross-field rules included) when the sweep loads; errors
  name the combination and the scenario.
* The runs (combinations x scenarios x repeats) are counted before any is built: more than
  :data:`~planner.tuning.spec.MAX_RUNS` need ``--yes``, more than
  :data:`~planner.tuning.spec.HARD_MAX_RUNS` are refused.
* ``rank_by`` orders the combinations by summary metrics, first key first. A leading ``-``
  sorts descending (larger is better), no prefix or ``+`` ascending (smaller is better);
  combinations where a metric is undefined (e.g. no run reached the goal, so there is no
  mean time) sort last for that key. Metrics: ``success_rate``, ``runs``,
  ``min_clearance_min`` and ``<m>_mean`` / ``<m>_std`` for each run metric ``<m>`` of
  :class:`planner.sim.metrics.RunMetrics` (``time_to_goal``, ``distance``, ``path_length``,
  ``path_ratio``, ``min_clearance``, ``replans``, ``stuck_events``, ``collisions``,
  ``oscillation``, ``mean_abs_dw``, ``sim_time``). Default:
  ``[-success_rate, time_to_goal_mean, -min_clearance_mean]``.

Outputs (in the output folder): ``runs.csv`` (one row per finished run, appended as runs
finish; re-running the same sweep skips the runs already there, keyed by a hash of the
scenario, the full parameters and the seed), ``summary.md`` (the ranked table), ``plot.png``
(success rate and mean minimum clearance against each swept parameter, averaged over the
others) and ``best.yaml`` (defaults + ``base_params`` + the best combination, ROS 1 layout;
on top of the first scenario's parameters that accept it when the defaults do not).

Ctrl-C (exit 130) and SIGTERM (exit 143) stop the sweep the same way: pending runs
cancelled, the finished ones kept and the outputs written; local workers exit with the sweep
process even when it is killed.

With a Dask scheduler the workers need this package installed (same version); the scenarios
are loaded here and sent to the workers, so they need no shared file system.

Example (not run)::

    # the seed's 720 runs: about 3.5 minutes on two cores
    sweep = load_sweep("maps/sweeps/seed_example.yaml")
    result = execute(sweep, out_dir="/tmp/seed_sweep", workers=2)
    print(format_summary_md(result.summary, params=sweep.swept, limit=5))

The sweep lives in one module per idea; this module is the ``sweep`` command and keeps
their names importable from ``planner.tuning.sweep``:

* :mod:`planner.tuning.spec` - the sweep file parsed and validated (``Sweep``, ``RunSpec``,
  parameter names, grid and sample combinations, ``small_sweep_around``)
* :mod:`planner.tuning.execution` - one run, the local and Dask backends, ``execute``
* :mod:`planner.tuning.runlog` - runs.csv (append, resume by key)
* :mod:`planner.tuning.progress` - the progress line (runs done, rate, ETA)
* :mod:`planner.tuning.summary` - the ranked summary and summary.md
* :mod:`planner.tuning.report` - plot.png, best.yaml and writing the outputs
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from typing import Any

from planner.tuning.execution import SweepResult, execute, run_one
from planner.tuning.progress import ProgressReporter
from planner.tuning.report import marginal, plot_png, write_outputs
from planner.tuning.runlog import RUN_COLUMNS_HEAD as RUN_COLUMNS_HEAD
from planner.tuning.runlog import RUN_COLUMNS_TAIL as RUN_COLUMNS_TAIL
from planner.tuning.runlog import RunLog, run_columns
from planner.tuning.spec import (
    DEFAULT_RANK_BY,
    HARD_MAX_RUNS,
    MAX_RUNS,
    RANK_METRICS,
    RunSpec,
    Sweep,
    SweepError,
    describe,
    load_sweep,
    parse_sweep,
    resolve_param_name,
    sample_combos,
    small_sweep_around,
)
from planner.tuning.spec import RUN_METRICS as RUN_METRICS
from planner.tuning.spec import SAMPLE_KEYS as SAMPLE_KEYS
from planner.tuning.spec import SWEEP_KEYS as SWEEP_KEYS
from planner.tuning.spec import Assignment as Assignment
from planner.tuning.spec import Row as Row
from planner.tuning.spec import Value as Value
from planner.tuning.summary import format_summary_md, summarize

# ============================================================================ CLI


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``sweep SWEEP.yaml [--workers N] [--scheduler ADDRESS] [--out DIR]``."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "sweep",
        help="run a parameter sweep over scenarios (local processes or a Dask cluster)",
        description="Run every parameter combination of a sweep file on its scenarios, "
        "rank them and write runs.csv, summary.md, plot.png and best.yaml. Re-running "
        "resumes: runs already in runs.csv are skipped.",
    )
    p.add_argument("sweep", metavar="SWEEP.yaml", help="sweep file (see maps/sweeps/)")
    p.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: all cores)"
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on an existing Dask cluster, e.g. tcp://HOST:8786 (needs dask[distributed])",
    )
    p.add_argument(
        "--out", metavar="DIR", help="output folder (default: ./sweep-NAME); resumes if it exists"
    )
    p.add_argument(
        "--yes",
        action="store_true",
        help=f"run a sweep of more than {MAX_RUNS:,} runs (refused otherwise; at most "
        f"{HARD_MAX_RUNS:,})",
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        help="a parameter YAML (ROS 1 or ROS 2 layout, e.g. the studio's export) applied "
        "over each scenario's parameters, under the sweep's base_params and combinations",
    )
    p.set_defaults(func=cmd_sweep)
    return p


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C (the finished runs kept, the outputs written)."""


_SIGTERMS: list[int] = []


def _on_sigterm(signum: int, frame: Any) -> None:
    _SIGTERMS.append(signum)
    raise _Terminated


def cmd_sweep(args: argparse.Namespace) -> int:
    """The ``sweep`` subcommand: 0 when done, 130 when interrupted by Ctrl-C (SIGINT), 143
    by SIGTERM (the finished runs kept and the outputs written in both cases)."""
    sweep = load_sweep(args.sweep, max_runs=None if getattr(args, "yes", False) else MAX_RUNS)
    if getattr(args, "params", None):
        from planner.config.yaml_io import overrides_from_file

        sweep = sweep.with_base(overrides_from_file(args.params), source=args.params)
    if args.out is not None and not args.out.strip():
        raise SweepError("--out needs a folder name, got an empty one")
    out = Path(args.out) if args.out else Path(f"sweep-{sweep.name}")
    _SIGTERMS.clear()
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        result = execute(sweep, out_dir=out, workers=args.workers, scheduler=args.scheduler)
    except _Terminated:  # before the run log was open: nothing to keep
        print("terminated", file=sys.stderr)
        return 143
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(
        format_summary_md(
            result.summary, params=sweep.swept, title=f"Sweep {sweep.name}", limit=20
        ),
        end="",
    )
    rate = f", {result.runs_per_second:.2f} runs/s" if result.executed else ""
    print(
        f"\n{len(result.rows)}/{result.total} runs ({result.executed} new{rate}) in "
        f"{result.wall_time:.1f} s"
    )
    for path in result.files.values():
        print(f"wrote {path}")
    if result.interrupted:
        why = "terminated" if _SIGTERMS else "interrupted"
        print(f"{why}: re-run the same command to resume", file=sys.stderr)
        return 143 if _SIGTERMS else 130
    return 0


__all__ = [
    "DEFAULT_RANK_BY",
    "RANK_METRICS",
    "ProgressReporter",
    "RunLog",
    "RunSpec",
    "Sweep",
    "SweepError",
    "SweepResult",
    "add_cli",
    "cmd_sweep",
    "describe",
    "execute",
    "format_summary_md",
    "load_sweep",
    "marginal",
    "parse_sweep",
    "plot_png",
    "resolve_param_name",
    "run_columns",
    "run_one",
    "sample_combos",
    "small_sweep_around",
    "summarize",
    "write_outputs",
]

"""The outputs of a tuning study, written atomically: trials.csv (every trial), best.yaml
and best_ros2.yaml (the best trial's parameters, ROS 1 and ROS 2 layouts), summary.md (the
best trial(s) next to the reference values, on the tuning and the held-out suites) and
the plots history.png, importances.png and (multi-objective) pareto.png.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner.config.params import to_yaml
from planner.errors import ParameterError
from planner.fileio import write_bytes_atomic, write_text_atomic
from planner.tuning.objective import score
from planner.tuning.spec import Assignment, Row, _fmt_value, _short_names, describe
from planner.tuning.summary import summarize
from planner.tuning.tune_spec import MULTI_OBJECTIVES, TuneSpec

#: Pareto-front trials scored on the held-out suite (multi-objective studies).
MAX_FRONT = 5
SUMMARY_METRICS = ("success_rate", "time_to_goal_mean", "min_clearance_mean", "min_clearance_min")


@dataclass(frozen=True)
class Candidate:
    """A trial the report scores on the held-out suite (or the reference values)."""

    label: str
    values: Assignment
    number: int | None = None  # trial number; None = the reference


def _states(study: Any) -> tuple[Any, set[int]]:
    import optuna

    return optuna.trial.TrialState, set(study.user_attrs.get("interrupted", []))


def trial_rows(study: Any, spec: TuneSpec) -> list[dict[str, Any]]:
    """One row per trial (trials.csv): number, state, objective value(s), parameters, runs,
    the summary metrics (after the clearance floor), duration and message."""
    S, cut = _states(study)
    names = objective_names(spec)
    rows = []
    for t in study.get_trials(deepcopy=False):
        state = t.state.name
        if t.state == S.FAIL and t.number in cut:
            state = "INTERRUPTED"
        summ = t.user_attrs.get("summary", {})
        row: dict[str, Any] = {"number": t.number, "state": state}
        vals = t.values if t.state == S.COMPLETE else None
        for i, n in enumerate(names):
            row[n] = vals[i] if vals is not None else None
        row.update({d.path: t.params.get(d.path) for d in spec.space})
        row["runs"] = t.user_attrs.get("runs", 0)
        row.update({m: summ.get(m) for m in SUMMARY_METRICS})
        dur = t.duration.total_seconds() if t.duration is not None else None
        row["duration_s"] = dur
        row["message"] = t.user_attrs.get("message", "")
        rows.append(row)
    return rows


def objective_names(spec: TuneSpec) -> list[str]:
    if spec.objective.kind == "multi":
        return [f"objective_{m}" for m, _ in MULTI_OBJECTIVES]
    return ["objective"]


def trials_csv(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow(["" if r.get(c) is None else r.get(c) for c in columns])
    return buf.getvalue()


def best_trials(study: Any, spec: TuneSpec) -> list[Any]:
    """The best trial (single objective) or the Pareto front (most successful, then
    fastest first; at most :data:`MAX_FRONT`); [] before any trial completed."""
    S, _ = _states(study)
    if not study.get_trials(deepcopy=False, states=(S.COMPLETE,)):
        return []
    if spec.objective.kind != "multi":
        return [study.best_trial]
    front = sorted(study.best_trials, key=lambda t: (-t.values[0], t.values[1], -t.values[2]))
    return front[:MAX_FRONT]


def candidates(study: Any, spec: TuneSpec) -> list[Candidate]:
    """The reference values first, then the best trial(s)."""
    from planner.tuning.study import assignment

    out = [Candidate(spec.reference_label, spec.reference)]
    for t in best_trials(study, spec):
        out.append(Candidate(f"trial {t.number}", assignment(spec.space, t.params), t.number))
    return out


def candidate_entries(
    rows: Sequence[Row], cands: Sequence[Candidate], spec: TuneSpec
) -> dict[int, dict[str, Any]]:
    """Summary entries by candidate index (after the clearance floor), with the score."""
    from planner.tuning.objective import apply_floor

    out: dict[int, dict[str, Any]] = {}
    for e in summarize(apply_floor(rows, spec.clearance_floor)):
        i = int(e["combo"])
        rs = [r for r in rows if int(r["combo"]) == i]
        e["score"] = score(spec.objective, rs, floor=spec.clearance_floor, runs=len(rs))
        out[i] = e
    return out


def _cell(v: Any, fmt: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(float(v), fmt)


def _score_text(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, tuple):
        return ", ".join(f"{x:.4g}" for x in v)
    return f"{float(v):.6g}"


def comparison_table(
    entries: Mapping[int, Mapping[str, Any]], cands: Sequence[Candidate], spec: TuneSpec
) -> str:
    """Markdown: one row per candidate (reference first) on one suite."""
    names = _short_names(list(spec.swept))
    head = [
        "",
        *(names[p] for p in spec.swept),
        "runs",
        "success",
        "time (s)",
        "min clearance (m)",
        "worst clearance (m)",
        "score",
        "failures",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---:" for _ in head) + "|"]
    for i, c in enumerate(cands):
        e = entries.get(i)
        vals = dict(c.values)
        cells = [c.label, *(_fmt_value(vals.get(p)) for p in spec.swept)]
        if e is None:
            cells += ["0", "-", "-", "-", "-", "-", ""]
        else:
            fails = ", ".join(f"{k} x{v}" for k, v in sorted(e["failures"].items()))
            cells += [
                str(e["runs"]),
                f"{100 * float(e['success_rate']):.0f}%",
                _cell(e.get("time_to_goal_mean"), ".2f"),
                _cell(e.get("min_clearance_mean"), ".3f"),
                _cell(e.get("min_clearance_min"), ".3f"),
                _score_text(e.get("score")),
                fails,
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def summary_md(
    study: Any,
    spec: TuneSpec,
    cands: Sequence[Candidate],
    tuning: Mapping[int, Mapping[str, Any]],
    held: Mapping[int, Mapping[str, Any]] | None,
    *,
    notes: Sequence[str] = (),
) -> str:
    S, cut = _states(study)
    trials = study.get_trials(deepcopy=False)
    count = {s: sum(1 for t in trials if t.state == s) for s in (S.COMPLETE, S.PRUNED, S.FAIL)}
    interrupted = sum(1 for t in trials if t.state == S.FAIL and t.number in cut)
    runs = sum(int(t.user_attrs.get("runs", 0)) for t in trials)
    lines = [f"# Tuning study {spec.name}", ""]
    if spec.description:
        lines += [spec.description, ""]
    lines += [
        f"Objective: {spec.objective.describe()} (clearance floor {spec.clearance_floor:g} m: a "
        "run closer to an obstacle counts as failed). Sampler "
        f"{spec.sampler} (seed {spec.seed}), pruner "
        f"{'none' if spec.objective.kind == 'multi' else spec.pruner}.",
        "",
        "Space: " + "; ".join(d.describe() for d in spec.space) + ".",
        "",
        f"Trials: {len(trials)} ({count[S.COMPLETE]} complete, {count[S.PRUNED]} pruned, "
        f"{count[S.FAIL] - interrupted} failed, {interrupted} interrupted and queued again); "
        f"{runs} trial runs ({spec.runs_per_trial} per complete trial: "
        f"{len(spec.tuning.scenarios)} scenarios x {spec.tuning.repeats} repeats).",
        "",
        "Tuning scenarios: "
        + ", ".join(spec.tuning.scenario(j).name for j in range(len(spec.tuning.scenarios))),
        "",
    ]
    for n in notes:
        lines += [n, ""]
    if len(cands) <= 1:
        lines += ["No trial completed yet.", ""]
    else:
        lines += [
            "Best: " + "; ".join(f"{c.label}: {describe(c.values)}" for c in cands[1:]),
            "",
        ]
    lines += ["## Tuning suite", "", comparison_table(tuning, cands, spec)]
    if held is None:
        lines += ["No held-out scenarios (add `held_out:` to the spec)."]
    else:
        assert spec.held_out is not None
        names = ", ".join(
            spec.held_out.scenario(j).name for j in range(len(spec.held_out.scenarios))
        )
        first = spec.held_out.seed_offset
        seeds = f"seeds +{first}..+{first + spec.held_out.repeats - 1}"
        lines += [
            f"## Held out ({names}; {spec.held_out.repeats} repeats, {seeds})",
            "",
            comparison_table(held, cands, spec),
        ]
    lines += [
        "",
        "time: mean time to goal over the runs that reached it; min clearance: mean over runs "
        "of each run's minimum distance from the robot's surface to an obstacle (worst: the "
        "smallest); score: the study's objective on that suite.",
    ]
    return "\n".join(lines) + "\n"


def history_png(study: Any, spec: TuneSpec) -> bytes:
    """Each complete trial's objective (the first one when multi-objective) and the best
    so far, against the trial number."""
    from planner.tuning.plotting import BLUE, ORANGE, Panel, Series, panels_png

    S, _ = _states(study)
    done = [t for t in study.get_trials(deepcopy=False) if t.state == S.COMPLETE]
    xs = [float(t.number) for t in done]
    vals = [float(t.values[0]) for t in done]
    best: list[float | None] = []
    cur: float | None = None
    for v in vals:
        cur = v if cur is None else max(cur, v)
        best.append(cur)
    what = "objective" if spec.objective.kind != "multi" else "success rate"
    lo = min(vals, default=0.0)
    hi = max(vals, default=1.0)
    pad = (hi - lo) * 0.08 or 0.05
    rng = (lo - pad, hi + pad)
    digits = max(0, 2 - math.floor(math.log10(rng[1] - rng[0])))  # ticks that differ

    def fmt(v: float) -> str:
        return f"{v:.{digits}f}"

    panel = Panel(
        title=f"{what} per trial",
        x=xs,
        left=Series(what, vals, BLUE, "circle", fmt),
        right=Series("best so far", best, ORANGE, "square", fmt),
        x_title="trial",
        left_range=rng,
        right_range=rng,
    )
    pruned = sum(1 for t in study.get_trials(deepcopy=False) if t.state == S.PRUNED)
    return panels_png(
        [panel] if xs else [],
        title=f"Tuning study {spec.name}: optimisation history",
        subtitle=f"{len(done)} complete trials, {pruned} pruned (not shown)",
        columns=1,
        panel_size=(900, 420),
        legend=[Series(what, [], BLUE, "circle"), Series("best so far", [], ORANGE, "square")],
    )


def importances(study: Any, spec: TuneSpec) -> dict[str, float]:
    """Optuna's parameter importances (its default evaluator, PED-ANOVA) of the (first)
    objective; {} with fewer than two complete trials or a space that did not vary."""
    import optuna

    S, _ = _states(study)
    if len(study.get_trials(deepcopy=False, states=(S.COMPLETE,))) < 2:
        return {}
    target = (lambda t: t.values[0]) if spec.objective.kind == "multi" else None
    import warnings

    try:
        with warnings.catch_warnings():  # few or equal trials: Optuna warns, the bars say it
            warnings.simplefilter("ignore")
            imp = optuna.importance.get_param_importances(study, target=target)
    except (ValueError, RuntimeError, ZeroDivisionError):
        return {}
    return {str(k): float(v) for k, v in imp.items()}


def importances_png(imp: Mapping[str, float], spec: TuneSpec) -> bytes:
    from planner.tuning.charts import bars_png

    names = _short_names(list(imp))
    return bars_png(
        [names[k] for k in imp],
        list(imp.values()),
        title=f"Tuning study {spec.name}: parameter importances",
        subtitle="Optuna's PED-ANOVA importances of the objective over the complete trials",
    )


def pareto_png(study: Any, spec: TuneSpec) -> bytes:
    """Time to goal against mean minimum clearance of the complete trials; the Pareto
    front (success, time, clearance) highlighted and labelled with its success rates."""
    from planner.tuning.charts import scatter_png

    S, _ = _states(study)
    done = [t for t in study.get_trials(deepcopy=False) if t.state == S.COMPLETE]
    front = {t.number for t in study.best_trials} if done else set()
    return scatter_png(
        [(float(t.values[1]), float(t.values[2])) for t in done],
        [t.number in front for t in done],
        labels=[f"#{t.number} {100 * t.values[0]:.0f}%" for t in done],
        title=f"Tuning study {spec.name}: Pareto front",
        subtitle="orange: the front over (success rate, time, clearance); label: trial, success",
        x_label="mean time to goal (s)",
        y_label="mean min clearance (m)",
    )


def best_yaml(spec: TuneSpec, cand: Candidate, *, layout: str) -> str:
    """The robot's parameter file for a candidate: defaults + base_params + its values (on
    the first scenario accepting it when the defaults do not, like a sweep's best.yaml)."""
    params, origin = spec.trial_sweep(cand.values).best_params(0)
    header = (
        f"Best parameters of tuning study {spec.name} ({cand.label}: {describe(cand.values)})\n"
        f"objective: {spec.objective.describe()}" + (f"\n{origin}" if origin else "")
    )
    return to_yaml(params, layout="ros2" if layout == "ros2" else "ros1", header=header)


def write_outputs(
    study: Any,
    spec: TuneSpec,
    out_dir: str | Path,
    *,
    cands: Sequence[Candidate] | None = None,
    tuning_rows: Sequence[Row] = (),
    held_rows: Sequence[Row] | None = None,
    notes: Sequence[str] = (),
) -> dict[str, Path]:
    """Write the outputs (see the module); returns their paths. ``tuning_rows`` /
    ``held_rows`` are the candidates' runs (combo = candidate index); the best trials'
    tuning runs come from the study when not given."""
    out = Path(out_dir)
    files: dict[str, Path] = {}
    rows = trial_rows(study, spec)
    columns = [
        "number",
        "state",
        *objective_names(spec),
        *spec.swept,
        "runs",
        *SUMMARY_METRICS,
        "duration_s",
        "message",
    ]
    files["trials.csv"] = write_text_atomic(out / "trials.csv", trials_csv(rows, columns))
    cands = list(cands) if cands is not None else candidates(study, spec)
    t_entries = candidate_entries(tuning_rows, cands, spec)
    for i, c in enumerate(cands):  # best trials without evaluation rows: their trial summary
        if i not in t_entries and c.number is not None:
            t = study.trials[c.number]
            summ = dict(t.user_attrs.get("summary", {}))
            if summ:
                summ["failures"] = {}
                summ["score"] = tuple(t.values) if len(t.values) > 1 else t.values[0]
                t_entries[i] = summ
    h_entries = candidate_entries(held_rows, cands, spec) if held_rows is not None else None
    md = summary_md(study, spec, cands, t_entries, h_entries, notes=notes)
    files["summary.md"] = write_text_atomic(out / "summary.md", md)
    files["history.png"] = write_bytes_atomic(out / "history.png", history_png(study, spec))
    imp = importances(study, spec)
    if imp:
        files["importances.png"] = write_bytes_atomic(
            out / "importances.png", importances_png(imp, spec)
        )
    if spec.objective.kind == "multi":
        files["pareto.png"] = write_bytes_atomic(out / "pareto.png", pareto_png(study, spec))
    if len(cands) > 1:
        try:
            files["best.yaml"] = write_text_atomic(
                out / "best.yaml", best_yaml(spec, cands[1], layout="ros1")
            )
            files["best_ros2.yaml"] = write_text_atomic(
                out / "best_ros2.yaml", best_yaml(spec, cands[1], layout="ros2")
            )
        except ParameterError:
            pass
    return files

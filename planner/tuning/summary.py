"""The ranked summary of a sweep: one entry per combination (aggregate metrics, failures),
sorted by ``rank_by``, and its Markdown table (summary.md)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from planner.tuning.spec import (
    DEFAULT_RANK_BY,
    RUN_METRICS,
    Row,
    _fmt_value,
    _short_names,
)


def _row_metrics(row: Row) -> Any:
    from planner.sim.metrics import RunMetrics

    kw: dict[str, Any] = {m: row.get(m) for m in RUN_METRICS}
    return RunMetrics(status=str(row["status"]), success=bool(row["success"]), **kw)


def summarize(
    rows: Sequence[Row], rank_by: Sequence[str] = DEFAULT_RANK_BY, *, params: Sequence[str] = ()
) -> list[dict[str, Any]]:
    """One ranked entry per combination: ``rank``, ``combo``, ``params`` (the values of
    ``params`` columns), ``failures`` ({scenario: count}) and the aggregate metrics of
    :func:`planner.sim.metrics.aggregate` plus ``min_clearance_min``."""
    from planner.sim.metrics import aggregate

    groups: dict[int, list[Row]] = {}
    for r in rows:
        groups.setdefault(int(r["combo"]), []).append(r)
    out: list[dict[str, Any]] = []
    for combo, rs in groups.items():
        agg = aggregate([_row_metrics(r) for r in rs])
        clear = [float(r["min_clearance"]) for r in rs if math.isfinite(float(r["min_clearance"]))]
        failures: dict[str, int] = {}
        for r in rs:
            if not r["success"]:
                failures[str(r["scenario"])] = failures.get(str(r["scenario"]), 0) + 1
        entry: dict[str, Any] = {
            "combo": combo,
            "params": {p: rs[0].get(p) for p in params},
            **agg,
            "min_clearance_min": min(clear) if clear else None,
            "failures": failures,
        }
        out.append(entry)
    out.sort(key=lambda e: _rank_key(e, rank_by))
    for i, e in enumerate(out):
        e["rank"] = i + 1
    return out


def _rank_key(entry: Mapping[str, Any], rank_by: Sequence[str]) -> tuple[Any, ...]:
    parts: list[Any] = []
    for item in rank_by:
        desc = item.startswith("-")
        v = entry.get(item.lstrip("+-"))
        if v is None or not math.isfinite(float(v)):
            parts.append((1, 0.0))
        else:
            parts.append((0, -float(v) if desc else float(v)))
    parts.append(entry["combo"])
    return tuple(parts)


def _cell(v: Any, fmt: str = ".2f") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(float(v), fmt)


def format_summary_md(
    summary: Sequence[Mapping[str, Any]],
    *,
    params: Sequence[str],
    title: str = "",
    notes: Sequence[str] = (),
    limit: int | None = None,
) -> str:
    """The ranked summary as a Markdown table (``limit`` rows at most)."""
    names = _short_names(list(params))
    head = [
        "rank",
        "combo",
        *(names[p] for p in params),
        "runs",
        "success",
        "time (s)",
        "path (m)",
        "driven (m)",
        "min clearance (m)",
        "worst clearance (m)",
        "replans",
        "failures",
    ]
    lines: list[str] = []
    if title:
        lines += [f"# {title}", ""]
    for n in notes:
        lines += [n, ""]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "|".join("---:" if h != "failures" else "---" for h in head) + "|")
    shown = summary if limit is None else summary[:limit]
    for e in shown:
        fails = ", ".join(f"{k} x{v}" for k, v in sorted(e["failures"].items()))
        cells = [
            str(e["rank"]),
            str(e["combo"]),
            *(_fmt_value(e["params"].get(p)) for p in params),
            str(e["runs"]),
            f"{100 * float(e['success_rate']):.0f}%",
            _cell(e.get("time_to_goal_mean")),
            _cell(e.get("path_length_mean")),
            _cell(e.get("distance_mean")),
            _cell(e.get("min_clearance_mean"), ".3f"),
            _cell(e.get("min_clearance_min"), ".3f"),
            _cell(e.get("replans_mean"), ".1f"),
            fails,
        ]
        lines.append("| " + " | ".join(cells) + " |")
    if limit is not None and len(summary) > limit:
        lines += ["", f"({len(summary) - limit} more combinations not shown)"]
    lines += [
        "",
        "time: mean time to goal over the runs that reached it; path: planned (initial A*) "
        "length; driven: distance driven; min clearance: mean over runs of each run's minimum "
        "distance to an obstacle (worst: the smallest); replans: mean per run.",
    ]
    return "\n".join(lines) + "\n"

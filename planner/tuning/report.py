"""The report outputs of a sweep: plot.png (success rate and clearance against each swept
parameter), best.yaml (the best combination's parameters) and summary.md, written
atomically by :func:`write_outputs`."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from planner.config.params import param_info, to_yaml
from planner.errors import ParameterError
from planner.fileio import write_bytes_atomic, write_text_atomic
from planner.tuning.spec import Row, Sweep, _sort_key, describe
from planner.tuning.summary import format_summary_md


def _is_param(path: str) -> bool:
    try:
        param_info(path)
    except ParameterError:
        return False
    return True


def marginal(rows: Sequence[Row], path: str, *, max_points: int = 8) -> list[dict[str, Any]]:
    """Success rate and mean minimum clearance at each value of ``path``, averaged over
    every other parameter (numeric values with more than ``max_points`` distinct values,
    as in sample mode, are binned into ``max_points`` equal-width bins)."""
    choices = param_info(path).spec.choices if _is_param(path) else None

    def order(v: Any) -> tuple[Any, ...]:  # string choices in their declared order
        if choices and isinstance(v, str) and v in choices:
            return (0, choices.index(v))
        return (1, *_sort_key(v))

    values = sorted({r[path] for r in rows}, key=order)
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    groups: dict[Any, list[Row]] = {}
    if numeric and len(values) > max_points:
        lo, hi = float(values[0]), float(values[-1])
        width = (hi - lo) / max_points
        for r in rows:
            b = min(int((float(r[path]) - lo) / width), max_points - 1)
            groups.setdefault(b, []).append(r)
    else:
        for r in rows:
            groups.setdefault(r[path], []).append(r)
    out = []
    for k in sorted(groups, key=_sort_key if numeric else order):
        rs = groups[k]
        clear = [float(r["min_clearance"]) for r in rs if math.isfinite(float(r["min_clearance"]))]
        x = sum(float(r[path]) for r in rs) / len(rs) if numeric else k
        out.append(
            {
                "x": x,
                "runs": len(rs),
                "success_rate": sum(bool(r["success"]) for r in rs) / len(rs),
                "min_clearance_mean": sum(clear) / len(clear) if clear else None,
            }
        )
    return out


def _clearance_range(values: Sequence[float | None]) -> tuple[float, float] | None:
    """An axis range around the values, at least 5 cm (or 20 % of the largest) tall, so
    that millimetre differences do not look like trends."""
    from planner.tuning.plotting import nice_ticks

    vals = [v for v in values if v is not None and math.isfinite(v)]
    if not vals:
        return None
    lo, hi = min(vals), max(vals)
    mid = 0.5 * (lo + hi)
    half = max(0.6 * (hi - lo), 0.025, 0.1 * abs(hi))
    a, b = mid - half, mid + half
    if lo >= 0.0:
        a = max(a, 0.0)
    ticks = nice_ticks(a, b, 4)
    return (ticks[0], ticks[-1])


def plot_png(rows: Sequence[Row], swept: Sequence[str], *, title: str) -> bytes:
    """plot.png: one panel per swept parameter that takes two or more values."""
    from planner.tuning.plotting import BLUE, ORANGE, Panel, Series, panels_png

    def pct(v: float) -> str:
        return f"{100 * v:.0f}%"

    panels = []
    for p in swept:
        pts = marginal(rows, p)
        if len(pts) < 2:
            continue
        info = param_info(p)
        numeric = info.spec.kind in (int, float) and info.spec.choices is None
        unit = f" ({info.spec.unit})" if info.spec.unit else ""
        succ = Series("success rate", [q["success_rate"] for q in pts], BLUE, "circle", pct)
        clear = Series(
            "mean min clearance (m)", [q["min_clearance_mean"] for q in pts], ORANGE, "square"
        )
        panels.append(
            Panel(
                title=info.name + unit,
                x=[float(q["x"]) if numeric else float(i) for i, q in enumerate(pts)],
                x_labels=None if numeric else [str(q["x"]) for q in pts],
                x_title=p,
                left=succ,
                right=clear,
                left_range=(0.0, 1.05),
                right_range=_clearance_range(clear.values),
            )
        )
    legend = [
        Series("success rate", [], BLUE, "circle"),
        Series("mean min clearance (m)", [], ORANGE, "square"),
    ]
    return panels_png(
        panels,
        title=title,
        subtitle=f"{len(rows)} runs; each point averages over the other parameters",
        legend=legend,
    )


def write_outputs(
    sweep: Sweep,
    rows: Sequence[Row],
    summary: Sequence[Mapping[str, Any]],
    out_dir: str | os.PathLike[str],
    *,
    notes: Sequence[str] = (),
) -> dict[str, Path]:
    """Write summary.md, plot.png and best.yaml (atomically); returns their paths. plot.png
    and best.yaml need at least one finished run."""
    out = Path(out_dir)
    files: dict[str, Path] = {}
    md = format_summary_md(summary, params=sweep.swept, title=f"Sweep {sweep.name}", notes=notes)
    files["summary.md"] = write_text_atomic(out / "summary.md", md)
    if not rows:
        return files
    files["plot.png"] = write_bytes_atomic(
        out / "plot.png", plot_png(rows, sweep.swept, title=f"Sweep {sweep.name}")
    )
    best = summary[0]
    params, origin = sweep.best_params(int(best["combo"]))
    header = (
        f"Best parameters of sweep {sweep.name} (combination {best['combo']}: "
        f"{describe(sweep.combos[best['combo']])})\n"
        f"success rate {100 * float(best['success_rate']):.0f}% over {best['runs']} runs; "
        f"ranked by {', '.join(sweep.rank_by)}" + (f"\n{origin}" if origin else "")
    )
    text = to_yaml(params, layout="ros1", header=header)
    files["best.yaml"] = write_text_atomic(out / "best.yaml", text)
    return files

"""The panels' dynamic text, as markdown: the status panel, the sweep's progress line and
its ranked table. Every dynamic string is HTML-escaped (viser's markdown renders raw HTML).
"""

from __future__ import annotations

import html
import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

from planner.sim.simulator import Snapshot


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    m, sec = divmod(s, 60)
    return f"{m} min {sec:02d} s" if m else f"{sec} s"


def sweep_progress_text(done: int, total: int, elapsed: float, *, state: str = "running") -> str:
    """``"running: 3 / 9 runs, 0.85 runs/s, ETA 7 s"`` (no ETA before the first run)."""
    rate = done / elapsed if elapsed > 0 and done > 0 else 0.0
    left = max(total - done, 0)
    parts = [f"**{html.escape(state)}**: {done} / {total} runs"]
    if rate > 0:
        parts.append(f"{rate:.2f} runs/s")
        if state == "running":
            parts.append(f"ETA {_duration(left / rate)}")
    parts.append(f"elapsed {_duration(elapsed)}")
    return ", ".join(parts)


def _cell(v: Any, fmt: str) -> str:
    if v is None or isinstance(v, str):
        return "-" if v is None else html.escape(v)
    if isinstance(v, bool):
        return str(v).lower()
    f = float(v)
    return format(f, fmt) if math.isfinite(f) else "-"


#: How the ranking's summary keys read in the Tune tab.
RANK_WORDS = {
    "success_rate": "success",
    "time_to_goal_mean": "time to goal",
    "min_clearance_mean": "clearance",
    "replans_mean": "replans",
    "oscillation_mean": "oscillation",
}


def ranking_text(rank_by: Sequence[str]) -> str:
    """``"success (higher first), then time to goal (lower first), ..."``."""
    parts = []
    for r in rank_by:
        key = r.lstrip("-")
        word = RANK_WORDS.get(key, key)
        parts.append(f"{word} ({'higher' if r.startswith('-') else 'lower'} first)")
    return ", then ".join(parts)


def best_text(entry: Mapping[str, Any], combo: Sequence[tuple[str, Any]]) -> str:
    """``"att_gain 1.8, rep_gain 9.6: success 100%, time 25.10 s, clearance 0.212 m"``: the
    values, then the trade-off (no combination numbers)."""
    names = [p.rsplit(".", 1)[-1] for p, _ in combo]
    if len(set(names)) != len(names):
        names = [p for p, _ in combo]
    values = ", ".join(f"{n} {_cell(v, 'g')}" for n, (_, v) in zip(names, combo, strict=True))
    t = entry.get("time_to_goal_mean")
    c = entry.get("min_clearance_mean")
    return (
        f"{values}: success {100 * float(entry['success_rate']):.0f}%, "
        f"time {_cell(t, '.2f')} s, clearance {_cell(c, '.3f')} m"
    )


def tune_table_markdown(
    summary: Sequence[Mapping[str, Any]],
    swept: Sequence[str],
    *,
    limit: int = 10,
    rank_by: Sequence[str] | None = None,
) -> str:
    """The ranked sweep summary as a table narrow enough for the control panel: rank, the
    swept values and the trade-off columns (success, mean time to goal, mean minimum
    clearance, replans)."""
    names = [p.rsplit(".", 1)[-1] for p in swept]
    if len(set(names)) != len(names):
        names = list(swept)
    head = ["rank", *(html.escape(n) for n in names), "success", "time s", "clear m", "replans"]
    lines = [
        "| " + " | ".join(head) + " |",
        "|" + "|".join("---:" for _ in head) + "|",
    ]
    for e in summary[:limit]:
        values = e.get("params", {})
        cells = [
            str(e["rank"]),
            *(_cell(values.get(p), "g") for p in swept),
            f"{100 * float(e['success_rate']):.0f}%",
            _cell(e.get("time_to_goal_mean"), ".2f"),
            _cell(e.get("min_clearance_mean"), ".3f"),
            _cell(e.get("replans_mean"), ".1f"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    if len(summary) > limit:
        lines += ["", f"({len(summary) - limit} more combinations in summary.md)"]
    if rank_by:
        lines += ["", f"ranked by {html.escape(ranking_text(rank_by))}."]
    lines += [
        "",
        "time: mean time to goal of the runs that reached it; clear: mean of each run's "
        "minimum clearance; replans: mean per run.",
    ]
    return "\n".join(lines)


_MD_SPECIAL = re.compile(r"([\\`*_\[\]~|])")


def md(text: str) -> str:
    """``text`` shown literally in viser's markdown: HTML-escaped, and the markdown
    specials backslash-escaped ("A*" stays "A*", never italics)."""
    return html.escape(_MD_SPECIAL.sub(r"\\\1", str(text)), quote=False)


def _collapse(events: Sequence[Any]) -> list[tuple[Any, int]]:
    """Consecutive events of one kind and reason as one ``(last event, count)`` (a goal
    drag's updates are one line, not 49)."""
    out: list[tuple[Any, int]] = []
    for ev in events:
        if out and (out[-1][0].kind, out[-1][0].reason) == (ev.kind, ev.reason):
            out[-1] = (ev, out[-1][1] + 1)
        else:
            out.append((ev, 1))
    return out


def speed_text(rtf: float, steps_per_second: float, *, running: bool) -> str:
    """``"10x, 200 steps/s"`` while the simulation runs; ``"10x"`` otherwise (paused or
    finished: no steps is not a measurement)."""
    if running and steps_per_second > 0:
        return f"{rtf:g}x, {steps_per_second:.0f} steps/s"
    return f"{rtf:g}x"


def goal_clock_text(snap: Snapshot) -> str:
    """``"12.3 s of 312 s"``: the current goal's clock against its time limit."""
    used = max(snap.t - snap.goal_t0, 0.0)
    limit = snap.time_limit
    return f"{used:.1f} s of {limit:.0f} s" if math.isfinite(limit) else f"{used:.1f} s"


def outcome_text(snap: Snapshot) -> str:
    """``"reached in 12.30 s"`` or ``"not reached, 2.10 m short"`` (time to goal only when
    reached)."""
    if snap.status == "reached":
        return f"reached in {snap.t - snap.goal_t0:.2f} s"
    d = snap.goal_distance
    return f"not reached, {d:.2f} m short" if math.isfinite(d) else "not reached"


def _num(x: float, fmt: str = ".2f") -> str:
    return format(x, fmt) if math.isfinite(x) else "-"


def status_markdown(
    snap: Snapshot,
    *,
    paused: bool,
    rtf: float,
    steps_per_second: float,
    scenario: str,
    messages: list[str],
    ghost: Snapshot | None = None,
    notes: list[str] | None = None,
) -> str:
    """The status panel (all dynamic text escaped: markdown renders raw HTML, and "A*" must
    not turn into italics)."""
    e = md
    live = snap.status in ("running", "planning")
    state = "paused" if paused and live else snap.status
    speed = speed_text(rtf, steps_per_second, running=live and not paused)
    lines = [
        f"**{e(state)}** &nbsp; t = {snap.t:.2f} s &nbsp; ({e(speed)})",
        "",
        "| | |",
        "|---|---|",
        f"| scenario | {e(scenario)} |",
        f"| goal | {e(outcome_text(snap))}; clock {e(goal_clock_text(snap))} |",
        f"| distance | {_num(snap.distance)} m |",
        f"| clearance (robot surface to obstacle) | {_num(snap.clearance)} m "
        f"(min {_num(snap.min_clearance)} m) |",
        f"| speed | {snap.twist.v:.2f} m/s, {snap.twist.w:.2f} rad/s |",
        f"| replans | {snap.replans} (stuck events {snap.stuck_events}) |",
        f"| mode | {e(snap.mode)} |",
    ]
    if ghost is not None:
        lines.append(
            f"| APF ghost | {e(ghost.status)}, {ghost.distance:.2f} m, "
            f"min clearance {_num(ghost.min_clearance)} m |"
        )
    if snap.message:
        lines += ["", f"*{e(snap.message)}*"]
    for note in notes or ():
        lines += ["", f"*{e(note)}*"]
    events = _collapse([ev for ev in snap.events if ev.kind != "params"])[-5:]
    if events:
        lines += ["", "**events**", ""]
        for ev, n in reversed(events):
            text = ev.message or ev.reason
            times = f" (x{n})" if n > 1 else ""
            lines.append(f"- {ev.t:.1f} s {e(ev.kind)}{times}: {e(text)}")
    if messages:
        lines += ["", "**messages**", ""]
        lines += [f"- {e(m)}" for m in messages[-3:]]
    return "\n".join(lines)

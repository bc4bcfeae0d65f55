"""What a tuning trial scores: its runs (sweep rows) summarised, then one number (or three).

* The **clearance floor** comes first: a run that reached the goal but came closer than
  ``floor`` metres to an obstacle (robot surface to obstacle, the one clearance definition)
  counts as failed, and its time to goal is dropped (:func:`apply_floor`).
* **Lexicographic-like** (``rank_by`` keys, first key first): each key's summary metric is
  mapped to ``u`` in ``[0, 1]`` (a success rate as is; another metric ``m`` through
  ``0.5 + atan(m / scale) / pi``, reversed when smaller is better; undefined = 0, the
  worst), and the score is ``u_1 + d_1 (u_2 + d_2 (u_3 + ...))``. After a success rate
  ``d = 0.5 / runs``, so one more successful run outweighs anything that follows; otherwise
  ``d = 1e-3``. Larger is better.
* **Weighted**: ``sum(w * metric)``; an undefined mean time to goal (no run reached the
  goal) counts as the longest run's simulated time, another undefined metric as 0.
* **Multi**: (success rate, mean time to goal or the longest run's time when undefined,
  mean minimum clearance or 0 when undefined).
* **BARN**: the mean over the runs of BARN's metric ``success * OT / clip(T, 2 OT, 8 OT)``
  (:func:`planner.tuning.navbench.barn_metric`), ``OT`` = the scenario's reference length
  / 2 m/s, or its run's first plan length / 2 m/s without one; a run with neither scores 0.

Example::

    rows = [
        {"combo": 0, "scenario": "a", "status": "reached", "success": True, "time_to_goal": 20.0,
         "sim_time": 20.0, "min_clearance": 0.3},
        {"combo": 0, "scenario": "b", "status": "timeout", "success": False,
         "time_to_goal": None, "sim_time": 60.0, "min_clearance": 0.2},
    ]
    obj = Objective()
    value = score(obj, rows, floor=0.05, runs=2)
    assert 0.5 < value < 0.5 + 0.5 / 2
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from planner.tuning.spec import Row
from planner.tuning.summary import summarize
from planner.tuning.tune_spec import Objective

#: Scales of the ``atan`` map of the lexicographic score, by metric family (SI units).
SCALES = {
    "time_to_goal": 30.0,
    "sim_time": 30.0,
    "distance": 10.0,
    "path_length": 10.0,
    "path_ratio": 1.0,
    "min_clearance": 0.2,
    "replans": 5.0,
    "stuck_events": 2.0,
    "collisions": 1.0,
    "oscillation": 1.0,
    "mean_abs_dw": 1.0,
    "runs": 10.0,
}


def apply_floor(rows: Sequence[Row], floor: float) -> list[Row]:
    """Copies of ``rows`` where a successful run closer than ``floor`` (m) to an obstacle
    becomes a failure (status ``too_close``, no time to goal)."""
    out = []
    for r in rows:
        c = r.get("min_clearance")
        if r.get("success") and c is not None and math.isfinite(float(c)) and float(c) < floor:
            r = dict(r, success=False, status="too_close", time_to_goal=None)
        out.append(dict(r))
    return out


def trial_summary(rows: Sequence[Row], floor: float) -> dict[str, Any]:
    """The sweep summary entry of one trial's runs (after the floor); ``{}`` without runs."""
    if not rows:
        return {}
    rs = [dict(r, combo=0) for r in apply_floor(rows, floor)]
    return summarize(rs)[0]


def _metric(entry: Mapping[str, Any], name: str) -> float | None:
    v = entry.get(name)
    if v is None or isinstance(v, bool) or not math.isfinite(float(v)):
        return None
    return float(v)


def _squash(name: str, v: float) -> float:
    family = name.rsplit("_", 1)[0] if name.endswith(("_mean", "_std", "_min")) else name
    scale = SCALES.get(family, 1.0)
    return 0.5 + math.atan(v / scale) / math.pi


def lexicographic(entry: Mapping[str, Any], rank_by: Sequence[str], *, runs: int) -> float:
    """The lexicographic-like score of a summary ``entry`` (see the module)."""
    total, weight = 0.0, 1.0
    for item in rank_by:
        desc = item.startswith("-")
        name = item.lstrip("+-")
        v = _metric(entry, name)
        if v is None:
            u = 0.0
        elif name == "success_rate":
            u = v if desc else 1.0 - v
        else:
            u = _squash(name, v)
            u = u if desc else 1.0 - u
        total += weight * u
        weight *= (0.5 / max(1, runs)) if name == "success_rate" else 1e-3
    return total


def _longest(rows: Sequence[Row]) -> float:
    return max((float(r.get("sim_time") or 0.0) for r in rows), default=0.0)


def score(
    objective: Objective, rows: Sequence[Row], *, floor: float, runs: int
) -> float | tuple[float, ...]:
    """The objective value(s) of a trial's ``rows`` (all of them or the first scenarios'
    for a pruning report); ``runs`` is the trial's full run count (the lexicographic step)."""
    if objective.kind == "barn":
        return barn_score(rows, objective, floor=floor)
    entry = trial_summary(rows, floor)
    if objective.kind == "rank":
        return lexicographic(entry, objective.rank_by, runs=runs)
    longest = _longest(rows)
    if objective.kind == "weights":
        total = 0.0
        for name, w in objective.weights:
            v = _metric(entry, name)
            if v is None:
                v = longest if name == "time_to_goal_mean" else 0.0
            total += w * v
        return total
    succ = _metric(entry, "success_rate") or 0.0
    t = _metric(entry, "time_to_goal_mean")
    c = _metric(entry, "min_clearance_mean")
    return (succ, longest if t is None else t, 0.0 if c is None else c)


def barn_score(rows: Sequence[Row], objective: Objective, *, floor: float) -> float:
    """The mean BARN metric of ``rows`` after the clearance floor (0 without rows)."""
    from planner.tuning.navbench import OT_SPEED, barn_metric

    refs = dict(objective.reference_lengths)
    total = 0.0
    kept = apply_floor(rows, floor)
    for r in kept:
        length = refs.get(str(r.get("scenario")), r.get("path_length"))
        if length is None or not math.isfinite(float(length)):
            continue
        t = r.get("time_to_goal")
        if t is None or not math.isfinite(float(t)):
            continue  # no time to goal: not a success, 0
        total += barn_metric(bool(r.get("success")), float(t), float(length) / OT_SPEED)
    return total / len(kept) if kept else 0.0

"""Run metrics (the seed's validation loop): pure functions over a run's per-step log.

Per run: success, time to goal, driven distance, planned (initial A*) path length and the
ratio driven/planned, minimum clearance to the true obstacles (exact distance field), number
of replans and stuck events, collisions, oscillation (sign changes of the turn rate per metre
driven, ignoring |w| below a dead band) and smoothness (mean |dw/dt|). :func:`aggregate`
summarises repeated runs: success rate, means and standard deviations.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

#: Turn rates below this (rad/s) do not count as a direction for the oscillation metric.
W_DEADBAND = 0.05


@dataclass(frozen=True)
class RunMetrics:
    """Metrics of one run (SI units). ``time_to_goal`` is None unless the goal was reached.
    ``min_clearance`` is ``inf`` when nothing was measured (no obstacle in the map, or a run
    that never started); the JSON outputs write it as ``null`` (JSON has no infinity)."""

    status: str
    success: bool
    time_to_goal: float | None
    sim_time: float
    distance: float
    path_length: float | None
    path_ratio: float | None
    min_clearance: float
    replans: int
    stuck_events: int
    collisions: int
    oscillation: float
    mean_abs_dw: float
    #: straight-line distance (m) from the last position to the goal (None: not measured)
    goal_distance: float | None = None

    def to_dict(self) -> dict[str, object]:
        return asdict(self)


def oscillation_per_metre(w: NDArray[np.float64], distance: float) -> float:
    """Sign changes of the turn rate (outside the dead band) per metre driven."""
    s = np.sign(w[np.abs(w) > W_DEADBAND])
    changes = int(np.count_nonzero(s[1:] != s[:-1])) if s.size > 1 else 0
    return changes / distance if distance > 1e-6 else 0.0


def compute_metrics(
    log: NDArray[np.float64],
    *,
    status: str,
    reached_t: float | None,
    path_length: float | None,
    replans: int,
    stuck_events: int,
    collisions: int,
    goal_distance: float | None = None,
) -> RunMetrics:
    """Metrics from a log with columns ``t, x, y, theta, v, w, clearance`` (T, 7)."""
    t = log[:, 0]
    xy = log[:, 1:3]
    w = log[:, 5]
    dist = float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) if len(xy) > 1 else 0.0
    dt = np.diff(t)
    dw = np.abs(np.diff(w)) / np.where(dt > 0, dt, np.inf) if len(t) > 1 else np.zeros(0)
    success = status == "reached"
    ratio = dist / path_length if path_length and path_length > 1e-9 else None
    return RunMetrics(
        status=status,
        success=success,
        time_to_goal=reached_t if success else None,
        sim_time=float(t[-1]) if len(t) else 0.0,
        distance=dist,
        path_length=path_length,
        path_ratio=ratio,
        min_clearance=float(np.min(log[:, 6])) if len(log) else math.inf,
        replans=replans,
        stuck_events=stuck_events,
        collisions=collisions,
        oscillation=oscillation_per_metre(w, dist),
        mean_abs_dw=float(np.mean(dw)) if dw.size else 0.0,
        goal_distance=goal_distance,
    )


#: The numeric fields of :class:`RunMetrics` (besides status and success), in report order.
NUMERIC_METRICS = (
    "time_to_goal",
    "sim_time",
    "distance",
    "path_length",
    "path_ratio",
    "min_clearance",
    "replans",
    "stuck_events",
    "collisions",
    "oscillation",
    "mean_abs_dw",
)


def aggregate(runs: Sequence[RunMetrics]) -> dict[str, object]:
    """Summary of repeated runs: ``runs``, ``success_rate``, and ``<metric>_mean`` /
    ``<metric>_std`` for each numeric metric (over the runs where it is defined)."""
    out: dict[str, object] = {"runs": len(runs)}
    if not runs:
        return out
    out["success_rate"] = sum(r.success for r in runs) / len(runs)
    for name in NUMERIC_METRICS:
        vals = [getattr(r, name) for r in runs]
        vals = [float(v) for v in vals if v is not None and math.isfinite(float(v))]
        out[f"{name}_mean"] = float(np.mean(vals)) if vals else None
        out[f"{name}_std"] = float(np.std(vals)) if vals else None
    statuses: dict[str, int] = {}
    for r in runs:
        statuses[r.status] = statuses.get(r.status, 0) + 1
    out["statuses"] = statuses
    return out

"""When to replan (fix 5): on events at once, on a blocked path or at a fixed rate throttled.

The policy of move_base's planner thread, made explicit and shared by the simulator and the
``astar_global`` node:

* a new goal, a new map or new planner parameters replan at the next step, unthrottled;
* a request (a stuck event) replans at most once per ``min_replan_interval``;
* with ``planner_frequency > 0``, a periodic replan every ``1 / planner_frequency`` seconds
  (never more often than ``min_replan_interval``);
* with ``replan_on_block``, a replan when a laser point lies on the path ahead (within the
  robot radius of the next ``blocked_path_horizon`` metres), at most once per interval.

Example::

    policy = ReplanPolicy()
    policy.request("goal_changed", force=True)
    reason = policy.due(t, params.global_planner, blocked=lambda: False)   # "goal_changed"
    policy.planned(t)
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from planner.config.params import GlobalPlannerParams
from planner.control.path_tracker import PathTracker

#: Reasons that replan at the next step whatever the throttle says.
IMMEDIATE = frozenset({"goal_changed", "params", "map"})
#: Reasons whose replan plans on the map plus what the laser sees (and the marked traps).
OBSERVING = frozenset({"blocked", "periodic", "stuck"})


class ReplanPolicy:
    """The replan throttle and its pending request (one per navigator)."""

    def __init__(self) -> None:
        self.pending: str | None = None
        self.last_replan_t = -math.inf

    def request(self, reason: str, *, force: bool = False) -> None:
        """Ask for a replan; ``force`` also lifts the throttle (and replaces a pending
        reason)."""
        if force or self.pending is None:
            self.pending = reason
        if force:
            self.last_replan_t = -math.inf

    def due(self, t: float, gp: GlobalPlannerParams, *, blocked: Callable[[], bool]) -> str | None:
        """The reason to replan now, or None; clears the pending request it returns.
        ``blocked`` is asked only when nothing else is due and the throttle allows it."""
        since = t - self.last_replan_t
        reason = None
        if self.pending is not None:
            if self.pending in IMMEDIATE or since >= gp.min_replan_interval:
                reason = self.pending
        elif gp.planner_frequency > 0 and since >= max(
            1.0 / gp.planner_frequency, gp.min_replan_interval
        ):
            reason = "periodic"
        elif gp.replan_on_block and since >= gp.min_replan_interval and blocked():
            reason = "blocked"
        if reason is not None:
            self.pending = None
        return reason

    def planned(self, t: float) -> None:
        """A plan was attempted at ``t`` (the throttle counts from here)."""
        self.last_replan_t = t


def path_blocked(
    progress: PathTracker | None,
    hits: NDArray[np.float64] | None,
    *,
    horizon: float,
    radius: float,
) -> bool:
    """True if a laser hit (M, 2) lies within ``radius`` of the path ahead of the progress
    point, up to ``horizon`` metres along it (m)."""
    if progress is None or hits is None or hits.shape[0] == 0:
        return False
    return progress.points_near_ahead(hits, horizon, radius)

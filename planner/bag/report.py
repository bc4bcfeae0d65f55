"""The text ``hybrid-planner bag analyze`` prints for a :class:`~planner.bag.analysis.BagAnalysis`:
one aligned line per figure, saying what each figure measures and when it does not apply
(``- (n/a)``; a time to goal only for a bag whose robot arrived)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from planner.bag.analysis import BagAnalysis


def _fmt(v: float | int | None, unit: str, digits: int = 3) -> str:
    if v is None:
        return "- (n/a)"
    if isinstance(v, int):
        return f"{v}"
    return f"{v:.{digits}f} {unit}".rstrip()


def time_to_goal_text(a: BagAnalysis) -> str:
    """``12.345 s (within 0.1 m of the goal)``, ``not reached (ends 1.234 m from the goal,
    tolerance 0.1 m)`` or ``- (n/a: no goal in the bag)``."""
    if a.goal_reached is None:
        return "- (n/a: no goal in the bag)"
    if not a.goal_reached or a.time_to_goal is None:
        return (
            f"not reached (ends {a.final_goal_distance:.3f} m from the goal, "
            f"tolerance {a.goal_tolerance:g} m)"
        )
    return f"{a.time_to_goal:.3f} s (within {a.goal_tolerance:g} m of the goal)"


def clearance_text(a: BagAnalysis) -> str:
    """What :attr:`BagAnalysis.min_clearance` measures, with the radius it used."""
    if a.clearance_from == "surface":
        return f"from the robot's surface: nearest scan point minus radius {a.robot_radius:g} m"
    return f"nearest scan point to the laser minus radius {a.robot_radius:g} m (no laser TF)"


def format_report(a: BagAnalysis, *, png: Path | None = None) -> str:
    """The text ``bag analyze`` prints."""
    n = a.topic_names
    lines = [
        f"{'bag':<22} {a.bag} ({a.kind}, {a.duration:.2f} s)",
        f"{'topics':<22} " + ", ".join(f"{k} {v[1]}" for k, v in a.topics.items()),
        f"{'missing topics':<22} " + (", ".join(a.missing_topics) or "none"),
        f"{'path points':<22} {_fmt(a.path_points, '')}"
        + (f"  (last of {len(a.paths)} {n['path']} messages)" if a.paths else ""),
        f"{'distance':<22} {_fmt(a.distance, 'm')}  ({len(a.odom_xy)} {n['odom']} messages)",
        f"{'time to goal':<22} {time_to_goal_text(a)}",
        f"{'min obstacle distance':<22} {_fmt(a.min_obstacle_distance, 'm')}"
        + ("  (smallest scan range, from the laser)" if a.min_obstacle_distance else ""),
        f"{'min clearance':<22} {_fmt(a.min_clearance, 'm')}"
        + (f"  ({clearance_text(a)})" if a.min_clearance is not None else ""),
        f"{'replans':<22} {_fmt(a.replans, '')}",
    ]
    if a.costmap_data is not None:
        c = a.costmap_data
        lines.append(
            f"{'global costmap':<22} {c.shape[1]} x {c.shape[0]} cells, "
            f"{a.costmap_updates} message(s), {int(np.count_nonzero(c == 100))} lethal cells"
        )
    if a.wrong_type_topics:
        lines.insert(
            3,
            f"{'wrong-type topics':<22} "
            + ", ".join(f"{k} is {v[0]}, not {v[1]}" for k, v in a.wrong_type_topics.items()),
        )
    lines += [f"{'note':<22} {note}" for note in a.notes]
    if png is not None:
        lines.append(f"{'trajectory png':<22} {png}")
    return "\n".join(lines)


__all__ = ["clearance_text", "format_report", "time_to_goal_text"]

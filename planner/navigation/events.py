"""How the navigation core reports what it did: ``sink(kind, reason, message)``.

The simulator stamps each event with its simulated time (its ``Event`` log, the studio's
status panel); the ROS nodes log them. Kinds: ``plan``, ``replan``, ``replan_failed``,
``stuck``, ``escape`` (reasons ``lookahead``, ``trap``, ``traps_cleared``), ``no_progress``.
"""

from __future__ import annotations

from collections.abc import Callable

EventSink = Callable[[str, str, str], None]


def ignore_events(kind: str, reason: str, message: str) -> None:
    """An :data:`EventSink` that drops everything."""

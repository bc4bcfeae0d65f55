"""Named exceptions, one per failure, under a few roots the CLI and the studio catch.

Shaped like nav2_core's planner exceptions so the message names the problem in one line.
"""

from __future__ import annotations


class HybridPlannerError(Exception):
    """Root of every error this package raises on purpose."""


class MapLoadError(HybridPlannerError, ValueError):
    """A map file (map_server YAML/image, Moving AI .map/.scen) could not be loaded."""


class ParameterError(HybridPlannerError, ValueError):
    """A parameter value or parameter file is invalid."""


class ScenarioError(HybridPlannerError, ValueError):
    """A scenario file is invalid."""


class BagError(HybridPlannerError, ValueError):
    """A bag could not be written or read (the message names the file and the problem)."""


class PlannerError(HybridPlannerError):
    """Root of the global planner's failures (nav2_core::PlannerException)."""


class StartOutsideMapBounds(PlannerError):
    """The start pose lies outside the map."""


class GoalOutsideMapBounds(PlannerError):
    """The goal pose lies outside the map."""


class StartOccupied(PlannerError):
    """The start cell is lethal or inscribed (the robot would collide there)."""


class GoalOccupied(PlannerError):
    """The goal cell is lethal or inscribed and no free cell lies within the goal tolerance."""


class NoValidPathCouldBeFound(PlannerError):
    """The search exhausted the reachable space without reaching the goal."""


class PlannerTimedOut(PlannerError):
    """The search hit its time or expansion limit."""


class PlannerCancelled(PlannerError):
    """The cancel callback asked the search to stop."""

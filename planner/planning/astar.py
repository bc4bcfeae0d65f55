"""A* global planner on a costmap: the grid search kernel and nav2-style ``create_plan``.

The names of both, importable from here:

* :mod:`planner.planning.grid_search` - the compiled kernel (``GridSearch``, ``move_mask``,
  ``heuristic``, the status codes)
* :mod:`planner.planning.global_planner` - ``create_plan``, ``GlobalPlanner``, ``Plan``,
  ``PlannerOptions``, ``traversal_factor``
* :mod:`planner.planning.shortcut` - the line-of-sight path simplification

Example::

    from planner.types import Pose2D

    plan = create_plan(costmap, Pose2D(-3.8, -0.4, 0.0), Pose2D(3.3, -1.8, 0.0))
    plan.path        # (N, 2) metres
    plan.length      # metres
"""

from planner.planning.global_planner import (
    GlobalPlanner,
    Plan,
    PlannerOptions,
    create_plan,
    traversal_factor,
)
from planner.planning.grid_search import (
    BUDGET,
    EXHAUSTED,
    FOUND,
    JPS_MAX_CELLS,
    SQRT2,
    GridSearch,
    Heuristic,
    OpenList,
    heuristic,
    move_mask,
)

__all__ = [
    "BUDGET",
    "EXHAUSTED",
    "FOUND",
    "JPS_MAX_CELLS",
    "SQRT2",
    "GlobalPlanner",
    "GridSearch",
    "Heuristic",
    "OpenList",
    "Plan",
    "PlannerOptions",
    "create_plan",
    "heuristic",
    "move_mask",
    "traversal_factor",
]

"""The global planner: nav2-style ``create_plan`` on a costmap, with the A* kernel of
:mod:`planner.planning.grid_search`.

Costs follow the Smac 2D model (Nav2 ``smac_planner_2d``): stepping into a cell costs its step
length times ``1 + cost_travel_multiplier * cost / 252`` (:func:`traversal_factor`); a
multiplier of 0 gives plain geometric A*. Blocked starts and goals fall back to the nearest
traversable cell within ``start_tolerance`` / ``goal_tolerance``; ``simplify`` shortcuts the
path (:mod:`planner.planning.shortcut`).

Example::

    from planner.types import Pose2D

    plan = create_plan(costmap, Pose2D(-3.8, -0.4, 0.0), Pose2D(3.3, -1.8, 0.0))
    plan.path        # (N, 2) metres
    plan.length      # metres
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import (
    GoalOccupied,
    GoalOutsideMapBounds,
    NoValidPathCouldBeFound,
    StartOccupied,
    StartOutsideMapBounds,
)
from planner.planning.grid_search import _HEURISTICS, GridSearch, Heuristic
from planner.planning.shortcut import _shortcut
from planner.world.costmap import (
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    Costmap,
)
from planner.world.grid import GridGeometry


@dataclass(frozen=True)
class PlannerOptions:
    """Options of :func:`create_plan` (mirrors the ``global_planner`` parameter section).

    Attributes:
        connectivity: 4 or 8 neighbours.
        weight: heuristic weight; 1.0 is optimal, the seed uses 1.1.
        heuristic: ``"octile"``, ``"euclidean"`` or ``"manhattan"``.
        allow_corner_cutting: allow a diagonal step past a blocked orthogonal neighbour.
        cost_travel_multiplier: Smac 2D cost penalty; 0 gives plain geometric A*.
        lethal_cost_threshold: cells with cost >= this are not traversable (253 keeps the
            robot's centre out of the inscribed zone).
        allow_unknown: traverse unknown (255) cells, at the cost of a 252 cell.
        goal_tolerance: metres; if the goal cell is blocked, plan to the nearest traversable
            cell within this distance (as NavFn does).
        start_tolerance: metres; if the start cell is blocked but not lethal (the robot stands
            in the inscribed zone), start from the nearest traversable cell within it.
        simplify: line-of-sight shortcut that never enters blocked cells nor raises the peak
            cost of the stretch it replaces.
        max_expansions: give up after this many expansions (0 = no limit).
        timeout: seconds of wall time (0 = no limit).
        record_expansions: keep the expansion order (for the studio's animation).
    """

    connectivity: int = 8
    weight: float = 1.1
    heuristic: Heuristic = "octile"
    allow_corner_cutting: bool = False
    cost_travel_multiplier: float = 2.0
    lethal_cost_threshold: int = INSCRIBED_INFLATED_OBSTACLE
    allow_unknown: bool = False
    goal_tolerance: float = 0.25
    start_tolerance: float = 0.3
    simplify: bool = False
    max_expansions: int = 0
    timeout: float = 0.0
    record_expansions: bool = False

    def __post_init__(self) -> None:
        if self.connectivity not in (4, 8):
            raise ValueError(f"connectivity must be 4 or 8, got {self.connectivity!r}")
        if not (math.isfinite(self.weight) and self.weight >= 1.0):
            raise ValueError(f"weight must be a finite number >= 1.0, got {self.weight!r}")
        if self.heuristic not in _HEURISTICS:
            raise ValueError(
                f"heuristic must be one of {sorted(_HEURISTICS)}, got {self.heuristic!r}"
            )
        if not (math.isfinite(self.cost_travel_multiplier) and self.cost_travel_multiplier >= 0):
            raise ValueError(
                f"cost_travel_multiplier must be >= 0, got {self.cost_travel_multiplier!r}"
            )
        if not 1 <= self.lethal_cost_threshold <= LETHAL_OBSTACLE + 1:
            raise ValueError(
                f"lethal_cost_threshold must be in 1..255, got {self.lethal_cost_threshold!r}"
            )
        for name in ("goal_tolerance", "start_tolerance", "timeout"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.max_expansions < 0:
            raise ValueError(f"max_expansions must be >= 0, got {self.max_expansions!r}")


@dataclass(frozen=True, eq=False)
class Plan:
    """A global plan.

    Attributes:
        path: (N, 2) float64 world metres, from the start pose to the goal (cell centres in
            between; the first and last points are the exact start and goal positions).
        cells: (M, 2) int64 grid cells ``(ix, iy)`` of the search path, start to goal.
        cost: accumulated search cost in metres (geometric length weighted by the cost
            factors).
        length: geometric length of ``path`` in metres.
        expansions: number of expanded cells.
        planning_time: wall seconds the search took.
        expanded: (K, 2) int64 expanded cells in expansion order, or None.
        goal_adjusted: True when the goal cell was blocked and a nearby cell was used.
    """

    path: NDArray[np.float64]
    cells: NDArray[np.int64]
    cost: float
    length: float
    expansions: int
    planning_time: float
    expanded: NDArray[np.int64] | None = None
    goal_adjusted: bool = False

    def to_csv(self) -> str:
        """The world path as CSV text with a header ``x,y``."""
        rows = ["x,y"] + [f"{x:.6f},{y:.6f}" for x, y in self.path]
        return "\n".join(rows) + "\n"

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready summary including the path."""
        return {
            "length": self.length,
            "cost": self.cost,
            "expansions": self.expansions,
            "planning_time": self.planning_time,
            "goal_adjusted": self.goal_adjusted,
            "path": self.path.tolist(),
        }


def traversal_factor(
    cost: NDArray[np.uint8],
    *,
    cost_travel_multiplier: float,
    lethal_cost_threshold: int,
    allow_unknown: bool,
) -> NDArray[np.float64]:
    """Per-cell step multiplier (flat, C order): -1 blocked, else ``1 + m * cost / 252``."""
    c = cost.astype(np.float64).ravel()
    fac = 1.0 + cost_travel_multiplier * np.minimum(c, 252.0) / 252.0
    blocked = cost.ravel() >= lethal_cost_threshold
    unknown = cost.ravel() == NO_INFORMATION
    if allow_unknown:
        blocked &= ~unknown
    else:
        blocked |= unknown
    fac[blocked] = -1.0
    return fac


def _nearest_traversable(
    factor: NDArray[np.float64], geometry: GridGeometry, xy: NDArray[np.float64], radius: float
) -> tuple[int, int] | None:
    """Nearest traversable cell to a world point within ``radius`` metres (ties: lowest index)."""
    res = geometry.resolution
    r = int(math.ceil(radius / res)) + 1
    cx, cy = geometry.world_to_grid(xy)
    x0, x1 = max(0, int(cx) - r), min(geometry.width - 1, int(cx) + r)
    y0, y1 = max(0, int(cy) - r), min(geometry.height - 1, int(cy) + r)
    if x0 > x1 or y0 > y1:
        return None
    ys, xs = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
    centres = geometry.grid_to_world(xs, ys)
    d = np.hypot(centres[..., 0] - xy[0], centres[..., 1] - xy[1])
    ok = (factor.reshape(geometry.height, geometry.width)[y0 : y1 + 1, x0 : x1 + 1] >= 0) & (
        d <= radius
    )
    if not ok.any():
        return None
    d = np.where(ok, d, np.inf)
    k = int(np.argmin(d))  # first minimum in C order = lowest flat index
    return int(xs.ravel()[k]), int(ys.ravel()[k])


class GlobalPlanner:
    """A* on one costmap, with the traversal factors and the search workspace cached.

    Build one per costmap (and options affecting factors); call :meth:`create_plan` many
    times (the studio does so on every goal drag).
    """

    def __init__(self, costmap: Costmap, options: PlannerOptions | None = None) -> None:
        self.costmap = costmap
        self.options = options or PlannerOptions()
        self._factor = traversal_factor(
            costmap.cost,
            cost_travel_multiplier=self.options.cost_travel_multiplier,
            lethal_cost_threshold=self.options.lethal_cost_threshold,
            allow_unknown=self.options.allow_unknown,
        )
        geo = costmap.geometry
        self._search = GridSearch(self._factor, width=geo.width, height=geo.height)

    def with_options(self, options: PlannerOptions) -> GlobalPlanner:
        """A planner with other options; reuses the factor array when the cost model is equal."""
        o = self.options
        if (o.cost_travel_multiplier, o.lethal_cost_threshold, o.allow_unknown) == (
            options.cost_travel_multiplier,
            options.lethal_cost_threshold,
            options.allow_unknown,
        ):
            new = object.__new__(GlobalPlanner)
            new.costmap = self.costmap
            new.options = options
            new._factor = self._factor
            new._search = self._search
            return new
        return GlobalPlanner(self.costmap, options)

    def is_traversable(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        """True where world points (..., 2) lie in traversable cells."""
        geo = self.costmap.geometry
        ix, iy = geo.world_to_grid(xy)
        inside = geo.in_bounds(ix, iy)
        out = np.zeros(np.shape(ix), dtype=bool)
        flat = iy[inside] * geo.width + ix[inside]
        out[inside] = self._factor[flat] >= 0
        return out

    def create_plan(
        self,
        start: tuple[float, float] | NDArray[np.float64] | object,
        goal: tuple[float, float] | NDArray[np.float64] | object,
        *,
        cancel: Callable[[], bool] | None = None,
    ) -> Plan:
        """Plan from ``start`` to ``goal`` (poses with ``.x``/``.y`` or (x, y) in metres).

        Raises:
            StartOutsideMapBounds, GoalOutsideMapBounds, StartOccupied, GoalOccupied,
            NoValidPathCouldBeFound, PlannerTimedOut, PlannerCancelled.
        """
        t0 = time.perf_counter()
        o = self.options
        geo = self.costmap.geometry
        cost = self.costmap.cost
        sxy = _as_xy(start)
        gxy = _as_xy(goal)
        if not np.all(np.isfinite(sxy)):
            raise StartOutsideMapBounds(f"start {tuple(sxy)} is not a finite position")
        if not np.all(np.isfinite(gxy)):
            raise GoalOutsideMapBounds(f"goal {tuple(gxy)} is not a finite position")
        if not geo.contains_world(sxy):
            raise StartOutsideMapBounds(
                f"start ({sxy[0]:.3f}, {sxy[1]:.3f}) is outside the map "
                f"[{geo.origin_x:.2f}, {geo.origin_x + geo.size_m[0]:.2f}] x "
                f"[{geo.origin_y:.2f}, {geo.origin_y + geo.size_m[1]:.2f}] m"
            )
        if not geo.contains_world(gxy):
            raise GoalOutsideMapBounds(
                f"goal ({gxy[0]:.3f}, {gxy[1]:.3f}) is outside the map "
                f"[{geo.origin_x:.2f}, {geo.origin_x + geo.size_m[0]:.2f}] x "
                f"[{geo.origin_y:.2f}, {geo.origin_y + geo.size_m[1]:.2f}] m"
            )
        six, siy = (int(v) for v in geo.world_to_grid(sxy))
        gix, giy = (int(v) for v in geo.world_to_grid(gxy))
        w = geo.width
        if self._factor[siy * w + six] < 0:
            c = int(cost[siy, six])
            near = None
            if c < LETHAL_OBSTACLE and o.start_tolerance > 0:
                near = _nearest_traversable(self._factor, geo, sxy, o.start_tolerance)
            if near is None:
                raise StartOccupied(
                    f"start ({sxy[0]:.3f}, {sxy[1]:.3f}) is in an occupied cell "
                    f"(cost {c}{', lethal' if c == LETHAL_OBSTACLE else ''})"
                )
            six, siy = near
        goal_adjusted = False
        if self._factor[giy * w + gix] < 0:
            c = int(cost[giy, gix])
            near = (
                _nearest_traversable(self._factor, geo, gxy, o.goal_tolerance)
                if o.goal_tolerance > 0
                else None
            )
            if near is None:
                raise GoalOccupied(
                    f"goal ({gxy[0]:.3f}, {gxy[1]:.3f}) is in an occupied cell (cost {c}) "
                    f"and no free cell lies within goal_tolerance={o.goal_tolerance:g} m"
                )
            gix, giy = near
            goal_adjusted = True
        flat, g_cells, expansions, order = self._search.search(
            siy * w + six,
            giy * w + gix,
            connectivity=o.connectivity,
            allow_corner_cutting=o.allow_corner_cutting,
            heuristic=o.heuristic,
            weight=o.weight,
            max_expansions=o.max_expansions,
            timeout=o.timeout,
            cancel=cancel,
            record_expansions=o.record_expansions,
        )
        if flat is None:
            raise NoValidPathCouldBeFound(
                f"no valid path from ({sxy[0]:.3f}, {sxy[1]:.3f}) to "
                f"({gxy[0]:.3f}, {gxy[1]:.3f}) after {expansions} expansions"
            )
        xs = flat % w
        ys = flat // w
        if o.simplify and len(flat) > 2:
            keep = _shortcut(
                np.ascontiguousarray(cost).ravel(),
                w,
                xs,
                ys,
                o.lethal_cost_threshold,
                o.allow_unknown,
            )
            pxs, pys = xs[keep], ys[keep]
        else:
            pxs, pys = xs, ys
        pts = geo.grid_to_world(pxs, pys)
        end = gxy if not goal_adjusted else pts[-1]
        path = (
            np.vstack([sxy[None, :], pts[1:-1], end[None, :]])
            if len(pts) > 1
            else np.vstack([sxy[None, :], end[None, :]])
        )
        length = float(np.sum(np.hypot(*np.diff(path, axis=0).T))) if len(path) > 1 else 0.0
        expanded = None
        if order is not None:
            expanded = np.stack([order % w, order // w], axis=1).astype(np.int64)
        return Plan(
            path=path,
            cells=np.stack([xs, ys], axis=1).astype(np.int64),
            cost=g_cells * geo.resolution,
            length=length,
            expansions=expansions,
            planning_time=time.perf_counter() - t0,
            expanded=expanded,
            goal_adjusted=goal_adjusted,
        )


def _as_xy(p: object) -> NDArray[np.float64]:
    if hasattr(p, "x") and hasattr(p, "y"):
        return np.array([float(p.x), float(p.y)], dtype=np.float64)
    arr = np.asarray(p, dtype=np.float64).ravel()
    if arr.shape[0] < 2:
        raise ValueError(f"a position needs x and y, got {p!r}")
    return arr[:2].copy()


def create_plan(
    costmap: Costmap,
    start: object,
    goal: object,
    *,
    options: PlannerOptions | None = None,
    cancel: Callable[[], bool] | None = None,
) -> Plan:
    """Plan once on ``costmap`` (nav2_core ``createPlan``); see :class:`GlobalPlanner`."""
    return GlobalPlanner(costmap, options).create_plan(start, goal, cancel=cancel)

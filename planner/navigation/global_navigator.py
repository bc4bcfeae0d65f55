"""The planning half of the navigation core (what ``astar_global`` runs, and the simulator).

:class:`GlobalNavigator` owns the costmap and the A* planner for one map and one goal, and
decides when to replan (:class:`~planner.navigation.replan.ReplanPolicy`, fix 5), plans on
the map plus what the laser sees (:func:`~planner.navigation.observed.observed_grid`), and
marks traps where the robot got stuck as virtual obstacles (``astar_global.mark_traps``, fix 1)
so that A* looks for another way; when the traps close every way it forgets them.

Example::

    nav = GlobalNavigator(grid, params)
    nav.set_goal(np.array([4.0, 2.0]), None)
    out = nav.update(t, pose, hits, progress=None)   # PlanOutcome or None
    if out is not None and out.plan is not None:
        follow(out.plan.path)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.config.params import Params, changed_sections
from planner.control.path_tracker import PathTracker
from planner.errors import PlannerError
from planner.navigation.clearance import CostmapClearance, StaticClearance
from planner.navigation.events import EventSink, ignore_events
from planner.navigation.footprint_check import plan_footprint_conflict
from planner.navigation.observed import Disc, observed_grid
from planner.navigation.replan import OBSERVING, ReplanPolicy, path_blocked
from planner.navigation.setup import (
    build_costmap,
    build_layered_costmap,
    obstacle_layer_options,
    planner_options,
    robot_footprint,
)
from planner.planning.astar import GlobalPlanner, Plan
from planner.types import LaserScan, Pose2D
from planner.world.costmap import Costmap
from planner.world.grid import OccupancyGrid
from planner.world.layered_costmap import LayeredCostmap


@dataclass(frozen=True)
class PlanOutcome:
    """The result of one planning attempt: the adopted ``plan``, or the ``error`` (then the
    previous plan, if any, stays)."""

    reason: str
    plan: Plan | None = None
    error: PlannerError | None = None


def _footprint_keys(params: Params) -> tuple[object, ...]:
    """What of the robot section the costmap depends on (its footprint)."""
    r = params.robot
    return (r.footprint, r.robot_radius, r.footprint_padding)


def trap_discs(progress: PathTracker, radius: float) -> list[Disc]:
    """Two discs of ``radius`` (m) on the path just ahead of the progress point: the stretch
    where the field holds the robot back (a local minimum, or a passage too narrow for it)."""
    s0 = progress.progress_s + 0.5 * radius
    ahead = [progress.point_at(s0 + k * radius) for k in range(2)]
    return [(float(q[0]), float(q[1]), radius) for q in ahead]


class GlobalNavigator:
    """Costmap, planner, replan policy and traps for one map (see the module doc).

    Args:
        grid: the map the robot knows.
        params: the parameter tree (``astar_global``, ``inflation_layer``, the robot radius,
            ``mark_traps``/``trap_radius``).
        on_event: where events go (see :mod:`planner.navigation.events`).
    """

    def __init__(
        self, grid: OccupancyGrid, params: Params, *, on_event: EventSink = ignore_events
    ) -> None:
        self.grid = grid
        self.params = params
        #: the body's inscribed radius, m: a laser hit this near the path blocks it
        self._inscribed = robot_footprint(params).body_inscribed_radius
        self.on_event = on_event
        self._version = 0
        #: the static + laser obstacle layer costmap (``use_obstacle_layer``), or None
        self.layered: LayeredCostmap | None = None
        self._layered_planner: tuple[int, GlobalPlanner] | None = None
        #: stamp of the last scan that went into the obstacle layer, s
        self._layer_t: float = -math.inf
        self.goal: NDArray[np.float64] | None = None
        self.goal_yaw: float | None = None
        self._rebuild()
        self.reset()

    # ------------------------------------------------------------ setup

    def _rebuild(self) -> None:
        self._static_costmap = build_costmap(self.grid, self.params)
        self._static_planner = GlobalPlanner(self._static_costmap, planner_options(self.params))
        old = self.layered
        self.layered = None
        self._layer_options = obstacle_layer_options(self.params)
        if self.params.obstacle_layer.use_obstacle_layer:
            self.layered = build_layered_costmap(self.grid, self.params)
            if old is not None:
                self.layered.adopt_layer(old)
        self._layered_planner = None
        self._version += 1

    @property
    def costmap(self) -> Costmap:
        """The costmap the robot plans on: the map's, or with the obstacle layer the
        combined layers' as of the last scan."""
        if self.layered is not None:
            return self.layered.costmap()
        return self._static_costmap

    @property
    def planner(self) -> GlobalPlanner:
        """The A* planner on :attr:`costmap` (rebuilt when the layers changed)."""
        if self.layered is None:
            return self._static_planner
        v = self.layered.version
        if self._layered_planner is None or self._layered_planner[0] != v:
            planner = GlobalPlanner(self.layered.costmap(), planner_options(self.params))
            self._layered_planner = (v, planner)
        return self._layered_planner[1]

    @property
    def costmap_version(self) -> int:
        """Changes whenever :attr:`costmap` does."""
        return self._version + (self.layered.version if self.layered is not None else 0)

    def observe(self, scan: LaserScan, sensor: Pose2D, robot: Pose2D) -> int:
        """Feed one scan (taken with the sensor at ``sensor``, the robot at ``robot``) to
        the obstacle layer, at most ``update_frequency`` times per second of the scans'
        stamps; returns the number of costmap cells it changed (0 without the layer or
        when no update was due)."""
        if self.layered is None:
            return 0
        f = self._layer_options.update_frequency
        if f > 0 and scan.stamp - self._layer_t < 1.0 / f - 1e-9:
            return 0
        self._layer_t = scan.stamp
        return self.layered.update_scan(
            scan.ranges,
            angle_min=scan.angle_min,
            angle_increment=scan.angle_increment,
            range_min=scan.range_min,
            range_max=scan.range_max,
            sensor=(sensor.x, sensor.y, sensor.theta),
            robot=(robot.x, robot.y, robot.theta),
        )

    def plan_clearance(self, *, static: StaticClearance | None = None) -> CostmapClearance | None:
        """The clearance a plan has on what the robot knows, for the controller's
        ``adaptive_rho0`` (``LocalNavigator.clearance``): with the obstacle layer, the
        combined static + obstacle layers' distance field as of the last scan; None without
        it (the static map's :class:`~planner.navigation.clearance.StaticClearance` then).
        The simulator and the ROS ``apf_local`` node (which keeps its own layer from
        ``/scan``) both take it from here, on every new plan. ``static`` is the known map's
        own clearance, which the collision prediction checks (see
        :class:`~planner.navigation.clearance.CostmapClearance`)."""
        if self.layered is None:
            return None
        return CostmapClearance(self.costmap, self.grid, static=static)

    def reset(self) -> None:
        """Forget the plan, the traps and the replan history (the goal stays)."""
        self.plan: Plan | None = None
        self.plan_version = 0
        self.first_plan_length: float | None = None
        self.replans = 0
        self.policy = ReplanPolicy()
        #: (x, y, radius) discs marked as obstacles where the robot got stuck (cleared on a
        #: new goal or reset).
        self.virtual_obstacles: list[Disc] = []
        self._own_tracker: PathTracker | None = None
        self._layer_t = -math.inf
        if self.layered is not None:
            self.layered.reset_layer()
        #: where the footprint heading along the plan touches an obstacle (None: it fits)
        self.footprint_conflict: tuple[float, float] | None = None

    def set_map(self, grid: OccupancyGrid) -> None:
        """A new map: rebuild the costmap and replan at once (if there is a goal)."""
        self.grid = grid
        self._rebuild()
        if self.goal is not None:
            self.policy.request("map", force=True)

    def set_params(self, params: Params) -> set[str]:
        """Apply new parameters; rebuild only what they affect and replan if planning
        changed. Returns the changed sections."""
        old, self.params = self.params, params
        changed = changed_sections(old, params)
        self._inscribed = robot_footprint(params).body_inscribed_radius
        if (
            "costmap" in changed
            or _footprint_keys(old) != _footprint_keys(params)
            or old.obstacle_layer.use_obstacle_layer != params.obstacle_layer.use_obstacle_layer
        ):
            self._rebuild()
            self.policy.request("params")
        elif "obstacle_layer" in changed:
            self._layer_options = obstacle_layer_options(params)
            if self.layered is not None:
                self.layered.set_layer_options(self._layer_options)
                self.policy.request("params")
        if "global_planner" in changed and "costmap" not in changed:
            self._static_planner = self._static_planner.with_options(planner_options(params))
            self._layered_planner = None
            self.policy.request("params")
        return changed

    def set_goal(
        self,
        goal: NDArray[np.float64],
        goal_yaw: float | None,
        *,
        t: float = 0.0,
        plan: Plan | None = None,
    ) -> PlanOutcome | None:
        """A new goal (2,), m: forget the traps and replan at the next update, or adopt
        ``plan`` (made by :attr:`planner` from the current pose, e.g. a drag preview)."""
        self.goal = np.asarray(goal, dtype=np.float64)[:2].copy()
        self.goal_yaw = goal_yaw
        self.virtual_obstacles.clear()
        if plan is not None and len(plan.path):
            self._adopt(plan, "goal_changed")
            self.policy.planned(t)
            self.policy.pending = None
            return PlanOutcome("goal_changed", plan)
        self.policy.request("goal_changed", force=True)
        return None

    def clear_goal(self) -> None:
        """No goal any more (a cancel): forget the plan and any pending replan."""
        self.goal = None
        self.goal_yaw = None
        self.plan = None
        self._own_tracker = None
        self.policy.pending = None

    def clear_observations(self) -> None:
        """Forget the traps marked as obstacles and what the obstacle layer has seen, and
        replan on the map (clear_costmaps)."""
        self.virtual_obstacles.clear()
        if self.layered is not None:
            self.layered.reset_layer()
        if self.goal is not None:
            self.policy.request("map", force=True)

    # ------------------------------------------------------------ planning

    def track(self, pose: Pose2D) -> PathTracker | None:
        """The navigator's own progress along its plan, advanced to ``pose`` (for callers that
        do not run the controller, such as the ``astar_global`` node)."""
        if self._own_tracker is not None:
            self._own_tracker.update((pose.x, pose.y), window=1.0)
        return self._own_tracker

    def report_stuck(
        self, progress: PathTracker | None, hits: NDArray[np.float64] | None = None
    ) -> None:
        """The robot got stuck at ``progress`` along the plan: mark the trap (with
        ``mark_traps``) and ask for a replan (throttled).

        With ``traps_only_when_blocked`` and the latest laser points ``hits`` (M, 2), the
        trap is marked only when a point lies within the body's circumscribed radius of the
        path ahead (the stretch the trap would cover): a path the body fits along is not
        where the robot is trapped, and marking it closes a gap it can pass."""
        rp = self.params.recovery
        if (
            rp.mark_traps
            and progress is not None
            and rp.traps_only_when_blocked
            and hits is not None
            and not path_blocked(
                progress,
                hits,
                horizon=3.0 * rp.trap_radius,
                radius=robot_footprint(self.params).body_circumscribed_radius,
            )
        ):
            self.on_event("escape", "no_trap", "the path ahead is open: no trap marked")
        elif rp.mark_traps and progress is not None:
            discs = trap_discs(progress, rp.trap_radius)
            self.virtual_obstacles.extend(discs)
            x, y, _ = discs[0]
            self.on_event("escape", "trap", f"marked a trap at ({x:.2f}, {y:.2f})")
        self.policy.request("stuck")

    def plan_initial(self, t: float, pose: Pose2D) -> PlanOutcome:
        """The first plan to the goal, on the map alone."""
        return self._replan("initial", t, pose, None)

    def update(
        self,
        t: float,
        pose: Pose2D,
        hits: NDArray[np.float64] | None,
        *,
        progress: PathTracker | None,
    ) -> PlanOutcome | None:
        """Replan if the policy says so; ``hits`` (M, 2) are the latest laser points (world),
        ``progress`` where the robot is along the plan (None: the path cannot be blocked).
        Returns the outcome of a planning attempt, or None when none was due."""
        if self.goal is None:
            return None
        gp = self.params.global_planner
        reason = self.policy.due(t, gp, blocked=lambda: self._blocked(progress, hits))
        if reason is None:
            return None
        return self._replan(reason, t, pose, hits if reason in OBSERVING else None)

    def _blocked(self, progress: PathTracker | None, hits: NDArray[np.float64] | None) -> bool:
        """The path ahead is blocked: a lethal cell of the combined layers (with the obstacle
        layer) or a laser hit of this scan (without) within the body's inscribed radius."""
        gp = self.params.global_planner
        if self.layered is not None:
            if progress is None:
                return False
            ahead = progress.remaining(gp.blocked_path_horizon)
            return self.layered.lethal_near(ahead, self._inscribed)
        return path_blocked(progress, hits, horizon=gp.blocked_path_horizon, radius=self._inscribed)

    def _replan(
        self, reason: str, t: float, pose: Pose2D, hits: NDArray[np.float64] | None
    ) -> PlanOutcome:
        if self.goal is None:
            raise ValueError("no goal to plan to")
        planner = self.planner
        if self.layered is not None:
            hits = None  # the layer holds what the laser saw
        if (hits is not None and hits.shape[0]) or self.virtual_obstacles:
            planner = self._observing_planner(hits, pose)
        self.policy.planned(t)
        try:
            try:
                plan = planner.create_plan(pose, self.goal)
            except PlannerError:
                if not self.virtual_obstacles:
                    raise
                # The marked traps close every way: forget them and plan on what is seen.
                self.virtual_obstacles.clear()
                self.on_event("escape", "traps_cleared", "no path around the marked traps")
                planner = self._observing_planner(hits, pose)
                plan = planner.create_plan(pose, self.goal)
        except PlannerError as exc:
            if self.plan is not None:
                self.on_event("replan_failed", reason, f"{type(exc).__name__}: {exc}")
            return PlanOutcome(reason, error=exc)
        self._adopt(plan, reason, planner.costmap)
        return PlanOutcome(reason, plan)

    def _adopt(self, plan: Plan, reason: str, costmap: Costmap | None = None) -> None:
        first = self.plan is None
        self.plan = plan
        self.plan_version += 1
        self._own_tracker = PathTracker(plan.path) if len(plan.path) else None
        if self.first_plan_length is None:
            self.first_plan_length = plan.length
        if first or reason in ("initial", "goal_changed"):  # a new goal is not a replan
            self.on_event("plan", reason, f"path {plan.length:.2f} m, {plan.expansions} expansions")
        else:
            self.replans += 1
            self.on_event("replan", reason, f"path {plan.length:.2f} m")
        self._check_footprint(plan, self.costmap if costmap is None else costmap)

    def _check_footprint(self, plan: Plan, costmap: Costmap) -> None:
        """The planner's footprint check (:mod:`planner.navigation.footprint_check`): where
        the padded polygon heading along the plan would touch a lethal cell, if anywhere."""
        k = plan_footprint_conflict(costmap, robot_footprint(self.params), plan.path)
        self.footprint_conflict = (
            None
            if k is None
            else (
                float(plan.path[k, 0]),
                float(plan.path[k, 1]),
            )
        )
        if self.footprint_conflict is not None:
            x, y = self.footprint_conflict
            self.on_event(
                "footprint",
                "",
                f"heading along the plan, the footprint touches an obstacle at ({x:.2f}, {y:.2f})"
                " (the robot must turn to fit there)",
            )

    def _observing_planner(self, hits: NDArray[np.float64] | None, pose: Pose2D) -> GlobalPlanner:
        """A planner on the map (or the combined layers) plus the laser points and the marked
        traps."""
        base = self.layered.master_grid() if self.layered is not None else self.grid
        seen = observed_grid(base, hits, discs=self.virtual_obstacles, keep_xy=(pose.x, pose.y))
        if self.layered is not None:
            # the master grid is already lethal / unknown / free: no second threshold
            params = replace(
                self.params, costmap=replace(self.params.costmap, unknown_mode="unknown")
            )
            return GlobalPlanner(build_costmap(seen, params), planner_options(params))
        return GlobalPlanner(build_costmap(seen, self.params), planner_options(self.params))

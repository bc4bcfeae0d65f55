"""The simulator: sense -> plan if needed -> control -> integrate -> check, in simulated time.

No threads and no wall clock here: time is ``k * dt`` and all noise comes from one
``numpy.random.Generator(seed)``, so the same inputs give the same run, headless or in the
studio. :class:`planner.sim.runner.SimRunner` drives a simulator from a background thread.

Example::

    sim = Simulator(grid, start=Pose2D(0.5, 0.5, 0.0), goal=(4.0, 3.0), params=default_params())
    while not sim.done:
        sim.step()
    print(snap.status, sim.metrics())
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.config.params import Params, changed_sections, validate
from planner.control.controller import (
    ApfController,
    Forces,
    GoalChecker,
    ProgressChecker,
    StuckDetector,
)
from planner.control.kinematics import DiffDriveRobot, RobotLimits
from planner.errors import HybridPlannerError, PlannerError, StartOutsideMapBounds
from planner.planning.astar import GlobalPlanner, Plan, PlannerOptions
from planner.sim.lidar import LaserConfig, simulate_scan, skip_field
from planner.sim.metrics import RunMetrics, compute_metrics
from planner.types import LaserScan, Pose2D, Twist2D
from planner.world.costmap import Costmap, inflate
from planner.world.edt import distance_to_features
from planner.world.geometry import any_point_near_polyline, distance_to_cells
from planner.world.grid import OccupancyGrid
from planner.world.obstacles import DynamicObstacles, DynamicObstacleSpec

TERMINAL = frozenset({"reached", "stuck", "collision", "timeout", "no_path", "error"})
STATUSES = ("planning", "running", "paused") + tuple(sorted(TERMINAL))


@dataclass(frozen=True)
class Event:
    """Something that happened at simulated time ``t`` (kind: plan, replan, stuck, escape,
    replan_failed, no_progress, goal_changed, params, status)."""

    t: float
    kind: str
    reason: str = ""
    message: str = ""


@dataclass(frozen=True, eq=False)
class Snapshot:
    """An immutable view of the simulation after a step (arrays are read-only)."""

    t: float
    step: int
    status: str
    message: str
    pose: Pose2D
    twist: Twist2D
    start: Pose2D
    goal: tuple[float, float]
    goal_yaw: float | None
    path: NDArray[np.float64]  # (N, 2) current global plan (empty if none)
    plan_version: int
    lookahead: NDArray[np.float64]  # (2,)
    forces: Forces
    scan: LaserScan | None
    obstacles_xy: NDArray[np.float64]  # (K, 2)
    obstacles_r: NDArray[np.float64]  # (K,)
    trajectory: NDArray[np.float64]  # (T, 2) driven positions so far
    clearance: float
    min_clearance: float
    distance: float
    replans: int
    stuck_events: int
    events: tuple[Event, ...]  # the most recent events
    costmap_version: int
    mode: str


def _readonly(a: NDArray[np.float64]) -> NDArray[np.float64]:
    v = a.view()
    v.setflags(write=False)
    return v


class _Log:
    """Append-only per-step log; prefixes handed out as views stay valid and unchanged."""

    COLS = ("t", "x", "y", "theta", "v", "w", "clearance")

    def __init__(self) -> None:
        self.buf = np.empty((1024, len(self.COLS)))
        self.n = 0

    def append(self, row: tuple[float, ...]) -> None:
        if self.n == self.buf.shape[0]:
            new = np.empty((self.buf.shape[0] * 2, self.buf.shape[1]))
            new[: self.n] = self.buf[: self.n]
            self.buf = new
        self.buf[self.n] = row
        self.n += 1

    def view(self) -> NDArray[np.float64]:
        return _readonly(self.buf[: self.n])


def planner_options(params: Params) -> PlannerOptions:
    gp = params.global_planner
    return PlannerOptions(
        connectivity=gp.connectivity,
        weight=gp.weight,
        heuristic=gp.heuristic,  # type: ignore[arg-type]
        allow_corner_cutting=gp.allow_corner_cutting,
        cost_travel_multiplier=gp.cost_travel_multiplier,
        lethal_cost_threshold=gp.lethal_cost_threshold,
        allow_unknown=gp.allow_unknown,
        goal_tolerance=gp.tolerance,
        start_tolerance=gp.start_tolerance,
        simplify=gp.simplify,
        timeout=gp.max_planning_time,
    )


def build_costmap(grid: OccupancyGrid, params: Params) -> Costmap:
    """The planning costmap for ``params`` (fix 3 off: lethal walls only, no inflation)."""
    cp = params.costmap
    return inflate(
        grid,
        inscribed_radius=params.robot.robot_radius + cp.safety_margin if cp.enabled else 0.0,
        inflation_radius=cp.inflation_radius if cp.enabled else 0.0,
        cost_scaling_factor=cp.cost_scaling_factor,
        lethal_threshold=cp.lethal_threshold,
        unknown_mode=cp.unknown_mode,  # type: ignore[arg-type]
    )


def laser_config(params: Params) -> LaserConfig:
    lp = params.laser
    return LaserConfig(
        num_beams=lp.num_beams,
        range_min=lp.range_min,
        range_max=lp.range_max,
        noise_std=lp.noise_std,
    )


def robot_limits(params: Params) -> RobotLimits:
    r = params.robot
    return RobotLimits(
        radius=r.robot_radius,
        max_vel_x=r.max_vel_x,
        min_vel_x=r.min_vel_x,
        max_vel_theta=r.max_vel_theta,
        acc_lim_x=r.acc_lim_x,
        decel_lim_x=r.decel_lim_x,
        acc_lim_theta=r.acc_lim_theta,
    )


class Simulator:
    """One robot navigating one map towards one goal.

    Args:
        grid: the true static map (also what the planner plans on).
        start: start pose (metres, radians).
        goal: ``(x, y)`` or ``(x, y, yaw)`` in metres / radians.
        params: the parameter tree (validated here).
        obstacles: dynamic obstacles (moving discs, not in the map).
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        *,
        start: Pose2D,
        goal: tuple[float, ...] | NDArray[np.float64],
        params: Params,
        obstacles: DynamicObstacles
        | list[DynamicObstacleSpec]
        | tuple[DynamicObstacleSpec, ...] = (),
    ) -> None:
        self.grid = grid
        self.params = validate(params)
        self.obstacles = (
            obstacles if isinstance(obstacles, DynamicObstacles) else DynamicObstacles(obstacles)
        )
        self.start = _check_start(grid, start)
        self.goal, self.goal_yaw = _split_goal(goal)
        self._occupied = grid.data >= params.costmap.lethal_threshold
        self._truth = distance_to_features(self._occupied, resolution=grid.resolution)
        self._skip = skip_field(self._occupied)
        self._costmap_version = 0
        self._rebuild_costmap()
        self.reset()

    # ---------------------------------------------------------------- setup / live changes

    def _rebuild_costmap(self) -> None:
        self.costmap = build_costmap(self.grid, self.params)
        self.planner = GlobalPlanner(self.costmap, planner_options(self.params))
        self._costmap_version += 1

    def reset(self) -> None:
        """Back to t = 0 at the start pose, RNG reseeded, a fresh plan on the next step."""
        p = self.params
        self.rng = np.random.default_rng(p.simulation.seed)
        self.t = 0.0
        self.k = 0
        self.robot = DiffDriveRobot(self.start, limits=robot_limits(p))
        self.controller = ApfController(p.local_planner, p.robot)
        self.controller.set_goal(self.goal, self.goal_yaw)
        self.goal_checker = GoalChecker(
            p.local_planner.xy_goal_tolerance, p.local_planner.yaw_goal_tolerance
        )
        self.progress_checker = ProgressChecker(
            p.recovery.required_movement_radius, p.recovery.movement_time_allowance
        )
        rp = p.recovery
        self.stuck = StuckDetector(rp.stuck_speed, rp.stuck_time, rp.stuck_progress)
        self.laser = laser_config(p)
        self.plan: Plan | None = None
        self.plan_version = 0
        self.initial_plan_length: float | None = None
        self.status = "planning"
        self.message = ""
        self.events: list[Event] = []
        self.replans = 0
        self.stuck_events = 0
        self.collisions = 0
        self.last_replan_t = -math.inf
        self.pending_replan: str | None = None
        #: (x, y, radius) discs marked as obstacles where the robot got stuck (cleared on a
        #: new goal or reset).
        self.virtual_obstacles: list[tuple[float, float, float]] = []
        self.no_progress_reported = False
        self.log = _Log()
        self.distance = 0.0
        self.min_clearance = math.inf
        self.reached_t: float | None = None
        self.scan: LaserScan | None = None
        self._last_cmd_mode = "idle"
        z = np.zeros(2)
        self._forces = Forces(z, z, z)
        self._lookahead = np.array([self.start.x, self.start.y])
        self._clearance = self.clearance_at(np.array([self.start.x, self.start.y]))
        self.min_clearance = self._clearance
        self.log.append(
            (0.0, self.start.x, self.start.y, self.start.theta, 0.0, 0.0, self._clearance)
        )
        self._snapshot: Snapshot | None = None

    def set_params(self, params: Params) -> set[str]:
        """Apply new parameters mid-run; recompute only what they affect. Returns the changed
        sections."""
        params = validate(params)
        changed = changed_sections(self.params, params)
        if not changed:
            return changed
        old = self.params
        self.params = params
        if "costmap" in changed or old.robot.robot_radius != params.robot.robot_radius:
            if old.costmap.lethal_threshold != params.costmap.lethal_threshold:
                self._occupied = self.grid.data >= params.costmap.lethal_threshold
                self._truth = distance_to_features(self._occupied, resolution=self.grid.resolution)
                self._skip = skip_field(self._occupied)
            self._rebuild_costmap()
            self._request_replan("params")
        elif "global_planner" in changed:
            self.planner = self.planner.with_options(planner_options(params))
            self._request_replan("params")
        if "local_planner" in changed or "robot" in changed:
            self.controller.set_params(params.local_planner, params.robot)
            self.robot.limits = robot_limits(params)
            lp = params.local_planner
            self.goal_checker.xy_tol = lp.xy_goal_tolerance
            self.goal_checker.yaw_tol = lp.yaw_goal_tolerance
        if "recovery" in changed:
            rp = params.recovery
            self.stuck.speed, self.stuck.window, self.stuck.progress = (
                rp.stuck_speed,
                rp.stuck_time,
                rp.stuck_progress,
            )
            self.progress_checker.radius = rp.required_movement_radius
            self.progress_checker.allowance = rp.movement_time_allowance
        if "laser" in changed:
            self.laser = laser_config(params)
        self._event("params", ",".join(sorted(changed)))
        if self.status == "timeout" and self.t < params.simulation.time_limit:
            self.status = "running"
        self._snapshot = None
        return changed

    def set_goal(
        self, goal: tuple[float, ...] | NDArray[np.float64], *, plan: Plan | None = None
    ) -> None:
        """Move the goal; the robot replans from where it is (revives a finished run unless it
        collided). ``plan``: a plan to this goal made by ``self.planner`` from the current
        pose (the studio's drag preview), used instead of planning again."""
        self.goal, self.goal_yaw = _split_goal(goal)
        self.controller.set_goal(self.goal, self.goal_yaw)
        self.goal_checker.reset()
        self.reached_t = None
        self.stuck_events = 0
        self.stuck.reset()
        self.virtual_obstacles.clear()
        if self.status in ("reached", "stuck", "no_path", "timeout"):
            self.status = "running" if self.plan is not None else "planning"
        self._event("goal_changed", "", f"goal ({self.goal[0]:.2f}, {self.goal[1]:.2f})")
        if plan is not None and len(plan.path):
            self._adopt_plan(plan, "goal_changed")
            self.last_replan_t = self.t
            self.pending_replan = None
        else:
            self._request_replan("goal_changed", force=True)
        self._snapshot = None

    def set_start(self, start: Pose2D) -> None:
        """Move the start and restart the run (raises :class:`StartOutsideMapBounds`)."""
        self.start = _check_start(self.grid, start)
        self.reset()

    def set_obstacles(self, obstacles: DynamicObstacles) -> None:
        self.obstacles = obstacles
        self._snapshot = None

    # ---------------------------------------------------------------- queries

    @property
    def done(self) -> bool:
        return self.status in TERMINAL

    @property
    def snapshot(self) -> Snapshot:
        """The state after the last step (built on demand, then cached until the next step)."""
        if self._snapshot is None:
            self._snapshot = self._make_snapshot()
        return self._snapshot

    def history(self) -> NDArray[np.float64]:
        """The run so far, one row per step: columns ``t, x, y, theta, v, w, clearance``
        (s, m, m, rad, m/s, rad/s, m); a read-only (T, 7) view that later steps never change."""
        return self.log.view()

    def clearance_at(self, xy: NDArray[np.float64]) -> float:
        """Exact clearance (m) of the robot's disc at ``xy`` to the true static map and the
        dynamic obstacles at the current time; negative means overlap."""
        r = self.params.robot.robot_radius
        static = _exact_distance_to_cells(self._occupied, self.grid, xy, self._truth, r + 0.5)
        c = static - r
        if len(self.obstacles):
            d = np.hypot(*(self.obstacles.positions(self.t) - xy[None, :]).T) - self.obstacles.radii
            c = min(c, float(np.min(d)) - r)
        return float(c)

    def metrics(self) -> RunMetrics:
        """The run's metrics so far (see :mod:`planner.sim.metrics`)."""
        return compute_metrics(
            self.log.view(),
            status=self.status,
            reached_t=self.reached_t,
            path_length=self.initial_plan_length,
            replans=self.replans,
            stuck_events=self.stuck_events,
            collisions=self.collisions,
        )

    # ---------------------------------------------------------------- the loop

    def run(self, *, max_steps: int | None = None) -> RunMetrics:
        """Step until a terminal status (or ``max_steps``); returns the metrics."""
        n = 0
        while not self.done and (max_steps is None or n < max_steps):
            self.step()
            n += 1
        return self.metrics()

    def step(self) -> None:
        """Advance one control period ``dt`` (read the result from :attr:`snapshot`)."""
        if self.done:
            return
        self._snapshot = None
        try:
            self._step()
        except HybridPlannerError as exc:
            self._set_status("error", str(exc))

    def _step(self) -> None:
        p = self.params
        dt = p.local_planner.dt
        pose = self.robot.pose
        obs_xy = self.obstacles.positions(self.t)
        self.scan = simulate_scan(
            self._occupied,
            self.grid.geometry,
            pose,
            self.laser,
            obstacles_xy=obs_xy,
            obstacles_r=self.obstacles.radii,
            rng=self.rng,
            stamp=self.t,
            distance_cells=self._skip,
        )
        hits = self.scan.points_world(pose)
        # ---- plan
        if self.plan is None and self.status == "planning":
            self._replan("initial", hits=None)
            if self.plan is None:
                return
        else:
            self._maybe_replan(hits)
        # ---- control
        reached_xy = self.goal_checker.xy_reached
        cmd = self.controller.compute_velocity_commands(
            pose,
            self.robot.twist,
            self.scan,
            obstacle_points=hits,
            beam_increment=self.scan.angle_increment,
            dt=dt,
            t_now=self.t,
            goal_reached_xy=reached_xy,
        )
        if self.status == "running":
            twist_cmd = cmd.twist
        else:
            twist_cmd = Twist2D()
        self._forces = cmd.forces
        self._lookahead = cmd.lookahead_point
        self._last_cmd_mode = cmd.mode
        prev = self.robot.pose
        new = self.robot.step(twist_cmd, dt)
        self.k += 1
        self.t = self.k * dt
        self.distance += math.hypot(new.x - prev.x, new.y - prev.y)
        xy = np.array([new.x, new.y])
        self._clearance = self.clearance_at(xy)
        self.min_clearance = min(self.min_clearance, self._clearance)
        tw = self.robot.twist
        self.log.append((self.t, new.x, new.y, new.theta, tw.v, tw.w, self._clearance))
        # ---- checks
        if self._clearance < 0.0:
            self.collisions += 1
            self._set_status("collision", f"collision at ({new.x:.2f}, {new.y:.2f})")
            return
        if self.goal_checker.is_goal_reached(new, self.goal, self.goal_yaw):
            self.reached_t = self.t
            self._set_status("reached", f"goal reached in {self.t:.2f} s")
            return
        rp = p.recovery
        if rp.stuck_detection and self.stuck.update(self.t, new, tw.v):
            self.stuck_events += 1
            self._event("stuck", "", f"stuck at ({new.x:.2f}, {new.y:.2f})")
            if self.stuck_events >= rp.max_stuck_replans:
                self._set_status("stuck", f"gave up after {self.stuck_events} stuck events")
                return
            self.controller.boost_lookahead(
                self.t, rp.stuck_time, rp.escape_lookahead_gain, rp.escape_rep_scale
            )
            self._event("escape", "lookahead", f"lookahead x{rp.escape_lookahead_gain:g}")
            if rp.mark_traps and self.controller.tracker is not None:
                # The stretch of path just ahead is where the field holds the robot back
                # (a local minimum, or a passage too narrow for the field): make it a virtual
                # obstacle so that A* looks for another way.
                tr = self.controller.tracker
                s0 = tr.progress_s + 0.5 * rp.trap_radius
                ahead = [tr.point_at(s0 + k * rp.trap_radius) for k in range(2)]
                self.virtual_obstacles.extend(
                    (float(q[0]), float(q[1]), rp.trap_radius) for q in ahead
                )
                self._event(
                    "escape", "trap", f"marked a trap at ({ahead[0][0]:.2f}, {ahead[0][1]:.2f})"
                )
            self._request_replan("stuck")
        if not self.progress_checker.check(new, self.t):
            if not self.no_progress_reported:
                self._event("no_progress", "", "progress checker: no movement")
                self.no_progress_reported = True
        else:
            self.no_progress_reported = False
        if self.t >= p.simulation.time_limit - 1e-9:
            self._set_status("timeout", f"time limit {p.simulation.time_limit:g} s reached")

    # ---------------------------------------------------------------- planning

    def _request_replan(self, reason: str, *, force: bool = False) -> None:
        if force or self.pending_replan is None:
            self.pending_replan = reason
        if force:
            self.last_replan_t = -math.inf

    def _maybe_replan(self, hits: NDArray[np.float64]) -> None:
        gp = self.params.global_planner
        since = self.t - self.last_replan_t
        reason = None
        if self.pending_replan is not None:
            if self.pending_replan in ("goal_changed", "params") or since >= gp.min_replan_interval:
                reason = self.pending_replan
        elif gp.planner_frequency > 0 and since >= max(
            1.0 / gp.planner_frequency, gp.min_replan_interval
        ):
            reason = "periodic"
        elif gp.replan_on_block and since >= gp.min_replan_interval and self._path_blocked(hits):
            reason = "blocked"
        if reason is not None:
            self.pending_replan = None
            self._replan(reason, hits=hits if reason in ("blocked", "periodic", "stuck") else None)

    def _path_blocked(self, hits: NDArray[np.float64]) -> bool:
        """True if a laser hit lies on the remaining path (within the robot radius of it)."""
        tracker = self.controller.tracker
        if tracker is None or hits.shape[0] == 0:
            return False
        ahead = tracker.remaining(self.params.global_planner.blocked_path_horizon)
        return bool(
            any_point_near_polyline(
                np.ascontiguousarray(hits),
                np.ascontiguousarray(ahead),
                self.params.robot.robot_radius,
            )
        )

    def _replan(self, reason: str, *, hits: NDArray[np.float64] | None) -> None:
        pose = self.robot.pose
        planner = self.planner
        if (hits is not None and hits.shape[0]) or self.virtual_obstacles:
            planner = self._planner_with_observations(hits)
        self.last_replan_t = self.t
        try:
            try:
                plan = planner.create_plan(pose, self.goal)
            except PlannerError:
                if not self.virtual_obstacles:
                    raise
                # The marked traps close every way: forget them and plan on what is seen.
                self.virtual_obstacles.clear()
                self._event("escape", "traps_cleared", "no path around the marked traps")
                planner = self._planner_with_observations(hits)
                plan = planner.create_plan(pose, self.goal)
        except PlannerError as exc:
            if self.plan is None:
                self._set_status("no_path", f"{type(exc).__name__}: {exc}")
            else:
                self._event("replan_failed", reason, f"{type(exc).__name__}: {exc}")
            return
        self._adopt_plan(plan, reason)

    def _adopt_plan(self, plan: Plan, reason: str) -> None:
        first = self.plan is None
        self.plan = plan
        self.plan_version += 1
        if self.initial_plan_length is None:
            self.initial_plan_length = plan.length
        if self.params.local_planner.follow_path:
            # Static clearance along the path, as a laser on the path would measure it (cell
            # boundaries sit half a cell nearer than the centre distances).
            ix, iy = self.grid.world_to_grid(plan.path)
            ix = np.clip(ix, 0, self.grid.width - 1)
            iy = np.clip(iy, 0, self.grid.height - 1)
            clearance = self._truth[iy, ix] - 0.5 * self.grid.resolution
            self.controller.set_plan(
                plan.path, goal=self.goal, goal_yaw=self.goal_yaw, clearance=clearance
            )
        if first or reason == "initial":
            self._event("plan", reason, f"path {plan.length:.2f} m, {plan.expansions} expansions")
        else:
            self.replans += 1
            self._event("replan", reason, f"path {plan.length:.2f} m")
        if self.status in ("planning",) or (self.status == "no_path"):
            self._set_status("running", "")

    def _planner_with_observations(self, hits: NDArray[np.float64] | None) -> GlobalPlanner:
        """A planner on the static map plus the currently seen laser points (obstacle layer)
        and the virtual obstacles marked at traps."""
        data = self.grid.data.copy()
        if hits is not None and hits.shape[0]:
            ix, iy = self.grid.world_to_grid(hits)
            ok = self.grid.geometry.in_bounds(ix, iy)
            data[iy[ok], ix[ok]] = 100
        geo = self.grid.geometry
        for vx, vy, vr in self.virtual_obstacles:
            r = int(np.ceil(vr / geo.resolution))
            cx, cy = (int(v) for v in geo.world_to_grid(np.array([vx, vy])))
            ys, xs = np.mgrid[cy - r : cy + r + 1, cx - r : cx + r + 1]
            centres = geo.grid_to_world(xs, ys)
            inside = (np.hypot(centres[..., 0] - vx, centres[..., 1] - vy) <= vr) & geo.in_bounds(
                xs, ys
            )
            data[ys[inside], xs[inside]] = 100
        # Never mark the robot's own cell (noise next to it must not trap the start).
        rx, ry = self.grid.world_to_grid(np.array([self.robot.pose.x, self.robot.pose.y]))
        if self.grid.geometry.in_bounds(rx, ry):
            data[int(ry), int(rx)] = self.grid.data[int(ry), int(rx)]
        observed = OccupancyGrid(data, resolution=self.grid.resolution, origin=self.grid.origin)
        return GlobalPlanner(build_costmap(observed, self.params), planner_options(self.params))

    # ---------------------------------------------------------------- bookkeeping

    def _event(self, kind: str, reason: str = "", message: str = "") -> None:
        self.events.append(Event(self.t, kind, reason, message))

    def _set_status(self, status: str, message: str) -> None:
        if status != self.status:
            self.status = status
            self.message = message
            self._event("status", status, message)

    def _make_snapshot(self) -> Snapshot:
        path = self.plan.path if self.plan is not None else np.zeros((0, 2))
        pose = self.robot.pose
        return Snapshot(
            t=self.t,
            step=self.k,
            status=self.status,
            message=self.message,
            pose=pose,
            twist=self.robot.twist,
            start=self.start,
            goal=(float(self.goal[0]), float(self.goal[1])),
            goal_yaw=self.goal_yaw,
            path=_readonly(path),
            plan_version=self.plan_version,
            lookahead=_readonly(np.asarray(self._lookahead, dtype=np.float64).copy()),
            forces=self._forces,
            scan=self.scan,
            obstacles_xy=_readonly(self.obstacles.positions(self.t)),
            obstacles_r=_readonly(np.asarray(self.obstacles.radii)),
            trajectory=_readonly(self.log.view()[:, 1:3]),
            clearance=self._clearance,
            min_clearance=self.min_clearance,
            distance=self.distance,
            replans=self.replans,
            stuck_events=self.stuck_events,
            events=tuple(self.events[-20:]),
            costmap_version=self._costmap_version,
            mode=self._last_cmd_mode,
        )


def _check_start(grid: OccupancyGrid, start: Pose2D) -> Pose2D:
    xy = (start.x, start.y, start.theta)
    if not all(math.isfinite(v) for v in xy) or not bool(
        grid.geometry.contains_world(np.array(xy[:2]))
    ):
        raise StartOutsideMapBounds(
            f"start ({start.x:g}, {start.y:g}) is outside the map or not a finite pose"
        )
    return start


def _split_goal(
    goal: tuple[float, ...] | NDArray[np.float64],
) -> tuple[NDArray[np.float64], float | None]:
    g = np.asarray(goal, dtype=np.float64).ravel()
    if g.shape[0] not in (2, 3) or not np.all(np.isfinite(g)):
        raise ValueError(f"goal must be finite (x, y) or (x, y, yaw), got {goal!r}")
    return g[:2].copy(), (float(g[2]) if g.shape[0] == 3 else None)


def _exact_distance_to_cells(
    occupied: NDArray[np.bool_],
    grid: OccupancyGrid,
    xy: NDArray[np.float64],
    truth: NDArray[np.float64],
    window: float,
) -> float:
    """Distance from a point to the nearest occupied cell (as a square), exact within
    ``window`` metres, else a lower bound from the centre-distance field."""
    geo = grid.geometry
    res = geo.resolution
    fx = (xy[0] - geo.origin_x) / res
    fy = (xy[1] - geo.origin_y) / res
    cx, cy = int(math.floor(fx)), int(math.floor(fy))
    if not (0 <= cx < geo.width and 0 <= cy < geo.height):
        return 0.0  # outside the map counts as touching a wall
    r = int(math.ceil(window / res)) + 1
    d = float(distance_to_cells(occupied, fx, fy, r)) * res
    if d <= window:
        return d
    return max(window, float(truth[cy, cx]) - res)


def with_seed(params: Params, seed: int) -> Params:
    """``params`` with another simulation seed (for repeated runs)."""
    return replace(params, simulation=replace(params.simulation, seed=int(seed)))


__all__ = [
    "Event",
    "Simulator",
    "Snapshot",
    "STATUSES",
    "TERMINAL",
    "build_costmap",
    "planner_options",
    "with_seed",
]

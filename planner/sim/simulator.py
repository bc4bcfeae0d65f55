"""The simulator: sense -> plan if needed -> control -> integrate -> check, in simulated time.

No threads and no wall clock here: time is ``k * dt`` and all noise comes from one
``numpy.random.Generator(seed)``, so the same inputs give the same run, headless or in the
studio. :class:`planner.sim.runner.SimRunner` drives a simulator from a background thread.

Example::

    from planner.config.params import default_params
    from planner.world.maps import load_map_yaml

    grid = load_map_yaml("maps/house.yaml").grid
    sim = Simulator(grid, start=Pose2D(-3.8, -0.4, 0.0), goal=(3.3, -1.8), params=default_params())
    while not sim.done:
        sim.step()
    print(sim.snapshot.status, sim.metrics())
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.config.params import Params, changed_sections, validate
from planner.control.apf import FieldState, Forces
from planner.control.controller import ApfController
from planner.control.kinematics import DiffDriveRobot
from planner.errors import HybridPlannerError, StartOutsideMapBounds
from planner.navigation.clearance import StaticClearance
from planner.navigation.global_navigator import GlobalNavigator, PlanOutcome
from planner.navigation.local_navigator import LocalNavigator
from planner.navigation.setup import robot_footprint, robot_limits
from planner.planning.astar import GlobalPlanner, Plan
from planner.sim.lidar import LaserConfig, PreparedLaser, RayCaster
from planner.sim.metrics import RunMetrics, compute_metrics
from planner.types import LaserScan, Pose2D, Twist2D
from planner.world.costmap import Costmap
from planner.world.grid import OccupancyGrid
from planner.world.obstacles import DynamicObstacles, DynamicObstacleSpec
from planner.world.unmapped import UnmappedObstacle, mapless_grid, rasterise_world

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
    #: the field the controller applied this step (None before the first command)
    field: FieldState | None = None
    #: the pose the scan was taken and the command computed at (one step behind ``pose``)
    scan_pose: Pose2D | None = None
    #: the laser's own pose when the scan was taken (``scan_pose`` plus the mounting offset);
    #: the scan's beams start here
    sensor_pose: Pose2D | None = None
    #: bumped when the world's static obstacles change (an unmapped obstacle added)
    world_version: int = 0
    #: the regulated forward speed limit of the last command, m/s (inf: none)
    speed_limit: float = math.inf
    #: (N, 3) the collision predictor's rollout of the last command (x, y, theta)
    predicted: NDArray[np.float64] | None = None
    #: the predictor's behaviour (free, slowdown, approach, stop, off)
    prediction: str = ""
    #: (K, 5) the moving obstacles the laser tracker saw: x, y, vx, vy, r (m, m/s)
    tracked: NDArray[np.float64] | None = None
    #: the current goal's time limit (s, see :func:`goal_time_limit`) and when its clock
    #: started (simulated s: t = 0, or when the goal was set)
    time_limit: float = math.inf
    goal_t0: float = 0.0
    #: straight-line distance (m) from the robot to the goal
    goal_distance: float = math.nan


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


def goal_time_limit(params: Params, path_length: float | None) -> float:
    """The time limit (s) for one goal: ``max(time_limit, time_limit_factor * L / v_max)`` for
    a plan of length ``L`` (m), ``v_max`` the lower of the command limit ``max_speed`` and the
    robot's ``max_vel_x`` (m/s); ``time_limit`` alone while there is no plan or with a factor
    of 0. A long plan on a big map gets the time it needs; a short one keeps the floor.

    Example::

        from planner.config.params import default_params

        p = default_params()
        assert goal_time_limit(p, None) == p.simulation.time_limit
        assert goal_time_limit(p, 1000.0) > p.simulation.time_limit
    """
    sp = params.simulation
    if sp.time_limit_factor <= 0.0 or path_length is None or not math.isfinite(path_length):
        return float(sp.time_limit)
    scaled = sp.time_limit_factor * float(path_length) / max(_goal_v_max(params), 1e-6)
    return float(max(sp.time_limit, scaled))


def goal_time_limit_reason(params: Params, path_length: float | None) -> str:
    """How :func:`goal_time_limit` came to its value, for a timeout message (the same
    formula and inputs, so the text cannot drift from the limit applied)."""
    sp = params.simulation
    if sp.time_limit_factor <= 0.0 or path_length is None or not math.isfinite(path_length):
        return f"time_limit {sp.time_limit:g} s"
    return (
        f"max(time_limit {sp.time_limit:g} s, time_limit_factor {sp.time_limit_factor:g} x "
        f"plan {path_length:.3f} m / v_max {_goal_v_max(params):g} m/s)"
    )


def _goal_v_max(params: Params) -> float:
    """The speed (m/s) a goal's time limit assumes: the lower of ``max_speed`` and
    ``max_vel_x``."""
    return float(min(params.robot.max_vel_x, params.local_planner.max_speed))


def laser_config(params: Params) -> LaserConfig:
    """The simulated scanner of ``params`` (the ``simulation`` node's laser keys)."""
    lp = params.laser
    return LaserConfig(
        num_beams=lp.num_beams,
        angle_min=lp.angle_min,
        angle_max=lp.angle_max,
        range_min=lp.range_min,
        range_max=lp.range_max,
        noise_std=lp.noise_std,
        offset_x=lp.laser_offset_x,
        offset_y=lp.laser_offset_y,
        offset_yaw=lp.laser_offset_yaw,
        dropout=lp.dropout_probability,
    )


class Simulator:
    """One robot navigating one map towards one goal.

    The robot's navigation knows only ``grid``; the laser and the collision check see the
    ``world`` (default: ``grid``) with the ``unmapped`` obstacles burnt in.

    Args:
        grid: the map the robot knows (what the planner plans on).
        start: start pose (metres, radians).
        goal: ``(x, y)`` or ``(x, y, yaw)`` in metres / radians.
        params: the parameter tree (validated here).
        obstacles: dynamic obstacles (moving discs, not in the map).
        world: the ground truth static map (None: the world is ``grid``).
        unmapped: static obstacles in the world but not on the map.
        mapless: ``grid`` stands for "no prior map" (a new ``simulation.mapless_fill``
            rebuilds it).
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
        world: OccupancyGrid | None = None,
        unmapped: tuple[UnmappedObstacle, ...] | list[UnmappedObstacle] = (),
        mapless: bool = False,
    ) -> None:
        self.grid = grid
        self.params = validate(params)
        #: the robot's body (collisions, clearance; padded for planning)
        self.footprint = robot_footprint(self.params)
        self.world_map = world if world is not None else grid
        self.unmapped: tuple[UnmappedObstacle, ...] = tuple(unmapped)
        self.mapless = bool(mapless)
        self.world = rasterise_world(self.world_map, self.unmapped)
        self.world_version = 0
        self.obstacles = (
            obstacles if isinstance(obstacles, DynamicObstacles) else DynamicObstacles(obstacles)
        )
        self.start = _check_start(grid, start, self.world)
        self.goal, self.goal_yaw = _split_goal(goal)
        self._set_truth()
        self.nav = GlobalNavigator(grid, self.params, on_event=self._event)
        self.nav.goal, self.nav.goal_yaw = self.goal, self.goal_yaw
        self.reset()

    # ---------------------------------------------------------------- setup / live changes

    def _set_truth(self) -> None:
        """The world's clearance (collisions, metrics) and the laser's ray caster; the known
        map's clearance (what the controller knows, ``adaptive_rho0``)."""
        threshold = self.params.costmap.lethal_threshold
        self.static, self._caster = _world_truth(self.world, threshold)
        self._laser: PreparedLaser | None = None  # the laser on it, prepared at the next scan
        self.known = (
            self.static
            if self.world is self.grid
            else StaticClearance(self.grid, lethal_threshold=threshold)
        )

    def reset(self) -> None:
        """Back to t = 0 at the start pose, RNG reseeded, a fresh plan on the next step."""
        p = self.params
        self.rng = np.random.default_rng(p.simulation.seed)
        self.t = 0.0
        self.k = 0
        self.robot = DiffDriveRobot(self.start, limits=robot_limits(p))
        self.events: list[Event] = []
        self.nav.reset()
        self.local = LocalNavigator(p, clearance=self.known, on_event=self._event)
        self.local.set_goal(self.goal, self.goal_yaw)
        self.laser = laser_config(p)
        self.status = "planning"
        self.message = ""
        self.collisions = 0
        self.log = _Log()
        self.distance = 0.0
        self.min_clearance = math.inf
        self.reached_t: float | None = None
        self.goal_t0 = 0.0
        self._goal_plan_length: float | None = None
        self._time_limit: tuple[Params, float | None, float] | None = None
        self._obstacles_last: tuple[DynamicObstacles, float, NDArray[np.float64]] | None = None
        self.scan: LaserScan | None = None
        self._scan_pose = self.start
        self._last_cmd_mode = "idle"
        z = np.zeros(2)
        self._forces = Forces(z, z, z)
        self._field: FieldState | None = None
        self._lookahead = np.array([self.start.x, self.start.y])
        self._clearance = self.clearance_at(
            np.array([self.start.x, self.start.y]), self.start.theta
        )
        self.min_clearance = self._clearance
        self.log.append(
            (0.0, self.start.x, self.start.y, self.start.theta, 0.0, 0.0, self._clearance)
        )
        self._snapshot: Snapshot | None = None
        self._speed_limit = math.inf
        self._predicted: NDArray[np.float64] | None = None
        self._prediction = ""
        self._tracked: NDArray[np.float64] | None = None
        #: who caused the collision: "static" (a wall), "robot" (it drove into a moving
        #: obstacle) or "obstacle" (it was run into while stopped or moving away); "" if none
        self.collision_cause = ""

    def plan_now(self) -> None:
        """Make the first plan at once, without a step (a paused run at t = 0 shows its
        path); nothing if there is a plan already or the run is over."""
        if self.nav.plan is None and self.status == "planning":
            self._after_plan(self.nav.plan_initial(self.t, self.robot.pose))
            self._snapshot = None

    def set_params(self, params: Params) -> set[str]:
        """Apply new parameters mid-run; recompute only what they affect. Returns the changed
        sections."""
        params = validate(params)
        changed = changed_sections(self.params, params)
        if not changed:
            return changed
        old = self.params
        self.params = params
        if old.costmap.lethal_threshold != params.costmap.lethal_threshold:
            self._set_truth()
            self.local.clearance = self.known
        if self.mapless and old.simulation.mapless_fill != params.simulation.mapless_fill:
            self.grid = mapless_grid(self.world_map, fill=params.simulation.mapless_fill)
            self._set_truth()
            self.local.clearance = self.known
            self.nav.set_map(self.grid)
        self.nav.set_params(params)
        self.local.set_params(params)
        if "local_planner" in changed or "robot" in changed:
            self.robot.limits = robot_limits(params)
            self.footprint = robot_footprint(params)
        if "laser" in changed:
            self.laser = laser_config(params)
        self._event("params", ",".join(sorted(changed)))
        if self.status == "timeout" and self.t - self.goal_t0 < self.time_limit:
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
        self.local.set_goal(self.goal, self.goal_yaw)
        self.reached_t = None
        self.goal_t0 = self.t  # a new goal restarts the clock
        self._goal_plan_length = None
        if self.status in ("reached", "stuck", "no_path", "timeout"):
            self.status = "running" if self.plan is not None else "planning"
            self.message = ""  # the last goal's outcome is not this one's
        self._event("goal_changed", "", f"goal ({self.goal[0]:.2f}, {self.goal[1]:.2f})")
        out = self.nav.set_goal(self.goal, self.goal_yaw, t=self.t, plan=plan)
        if out is not None:
            self._after_plan(out)
        self._snapshot = None

    def set_start(self, start: Pose2D) -> None:
        """Move the start and restart the run (raises :class:`StartOutsideMapBounds`)."""
        self.start = _check_start(self.grid, start, self.world)
        self.reset()

    def set_obstacles(self, obstacles: DynamicObstacles) -> None:
        self.obstacles = obstacles
        self._snapshot = None

    def set_unmapped(self, unmapped: tuple[UnmappedObstacle, ...] | list[UnmappedObstacle]) -> None:
        """Replace the static unmapped obstacles of the world (the robot's map is unchanged:
        only its laser will see them)."""
        self.unmapped = tuple(unmapped)
        self.world = rasterise_world(self.world_map, self.unmapped)
        self.world_version += 1
        self._set_truth()
        self._snapshot = None

    @property
    def world_differs(self) -> bool:
        """True when the world is not the robot's map."""
        return self.world is not self.grid

    # ---------------------------------------------------------------- queries

    @property
    def done(self) -> bool:
        return self.status in TERMINAL

    @property
    def controller(self) -> ApfController:
        """The APF controller (of the local navigator)."""
        return self.local.controller

    @property
    def planner(self) -> GlobalPlanner:
        """The A* planner on the current costmap (of the global navigator)."""
        return self.nav.planner

    @property
    def costmap(self) -> Costmap:
        return self.nav.costmap

    @property
    def plan(self) -> Plan | None:
        return self.nav.plan

    @property
    def plan_version(self) -> int:
        return self.nav.plan_version

    @property
    def replans(self) -> int:
        return self.nav.replans

    @property
    def pending_replan(self) -> str | None:
        return self.nav.policy.pending

    @property
    def initial_plan_length(self) -> float | None:
        return self.nav.first_plan_length

    @property
    def virtual_obstacles(self) -> list[tuple[float, float, float]]:
        return self.nav.virtual_obstacles

    @property
    def time_limit(self) -> float:
        """The current goal's time limit (s; counted from :attr:`goal_t0`)."""
        key = (self.params, self._goal_plan_length)
        cached = self._time_limit
        if cached is None or cached[0] is not key[0] or cached[1] != key[1]:
            # asked every step: computed again only when the parameters or the plan changed
            cached = self._time_limit = (*key, goal_time_limit(*key))
        return cached[2]

    @property
    def goal_distance(self) -> float:
        """Straight-line distance (m) from the robot's position to the goal."""
        pose = self.robot.pose
        return float(math.hypot(self.goal[0] - pose.x, self.goal[1] - pose.y))

    @property
    def stuck_events(self) -> int:
        return self.local.stuck_events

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

    def clearance_at(self, xy: NDArray[np.float64], theta: float = 0.0) -> float:
        """Exact clearance (m) of the robot's body (its footprint, unpadded, heading
        ``theta``) at ``xy`` to the true static map and the dynamic obstacles at the current
        time: from the robot's surface, negative on overlap."""
        return self._body_clearance(Pose2D(float(xy[0]), float(xy[1]), float(theta)))

    def _body_clearance(self, pose: Pose2D) -> float:
        """:meth:`clearance_at` of a pose (m, m, rad)."""
        fp = self.footprint
        c = self.static.of_footprint(fp, pose)
        if len(self.obstacles):
            d = fp.clearance_to_discs(pose, self._obstacles_at(self.t), self.obstacles.radii)
            c = min(c, d)
        return float(c)

    def _obstacles_at(self, t: float) -> NDArray[np.float64]:
        """(K, 2) the moving obstacles' positions at ``t`` (s), m: the last answer again for
        the same obstacles and time (a step's collision check and the next step's scan ask
        for the same instant). Callers only read it."""
        if not len(self.obstacles):
            return _NO_XY  # none (the usual static world): no array to build per step
        last = self._obstacles_last
        if last is None or last[0] is not self.obstacles or last[1] != t:
            last = self._obstacles_last = (self.obstacles, t, self.obstacles.positions(t))
        return last[2]

    def metrics(self) -> RunMetrics:
        """The run's metrics so far (see :mod:`planner.sim.metrics`)."""
        return compute_metrics(
            self.log.view(),
            status=self.status,
            reached_t=None if self.reached_t is None else self.reached_t - self.goal_t0,
            path_length=self.initial_plan_length,
            replans=self.replans,
            stuck_events=self.stuck_events,
            collisions=self.collisions,
            goal_distance=self.goal_distance,
        )

    # ---------------------------------------------------------------- the loop

    def run(self, *, max_steps: int | None = None) -> RunMetrics:
        """Step until a terminal status (or ``max_steps``); returns the metrics."""
        n = 0
        while self.status not in TERMINAL and (max_steps is None or n < max_steps):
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
        obs_xy = self._obstacles_at(self.t)
        self.scan, hits = self._prepared_laser().scan(
            pose,
            obstacles_xy=obs_xy,
            obstacles_r=self.obstacles.radii,
            rng=self.rng,
            stamp=self.t,
        )
        assert hits is not None
        self._scan_pose = pose
        sensor = self.laser.sensor_pose(pose)
        self.nav.observe(self.scan, sensor, pose)
        # ---- plan
        if self.nav.plan is None and self.status == "planning":
            self._after_plan(self.nav.plan_initial(self.t, pose))
            if self.nav.plan is None:
                return
        else:
            out = self.nav.update(self.t, pose, hits, progress=self.local.progress)
            if out is not None:
                self._after_plan(out)
        # ---- control
        cmd = self.local.compute(pose, self.robot.twist, self.scan, hits=hits, t=self.t, dt=dt)
        twist_cmd = cmd.twist if self.status == "running" else Twist2D()
        self._forces = cmd.forces
        self._field = cmd.field
        self._lookahead = cmd.lookahead_point
        self._last_cmd_mode = cmd.mode
        self._speed_limit = math.inf if cmd.speed_limit is None else cmd.speed_limit.limit
        if cmd.prediction is not None:
            self._predicted = cmd.prediction.trail
            self._prediction = cmd.prediction.behaviour
        self._tracked = cmd.movers
        prev = self.robot.pose
        new = self.robot.step(twist_cmd, dt)
        self.k += 1
        self.t = self.k * dt
        self.distance += math.hypot(new.x - prev.x, new.y - prev.y)
        self._clearance = self._body_clearance(new)
        self.min_clearance = min(self.min_clearance, self._clearance)
        tw = self.robot.twist
        self.log.append((self.t, new.x, new.y, new.theta, tw.v, tw.w, self._clearance))
        # ---- checks
        if self._clearance < 0.0:
            self.collisions += 1
            self.collision_cause = self._collision_cause(np.array([new.x, new.y]))
            self._set_status("collision", f"collision at ({new.x:.2f}, {new.y:.2f})")
            return
        if self.local.goal_reached(new):
            self.reached_t = self.t
            self._set_status("reached", f"goal reached in {self.t - self.goal_t0:.2f} s")
            return
        stuck = self.local.check_stuck(self.t, new, tw.v)
        if stuck == "gave_up":
            self._set_status("stuck", f"gave up after {self.stuck_events} stuck events")
            return
        if stuck == "stuck":
            self.nav.report_stuck(self.local.progress, hits)
        self.local.check_progress(self.t, new)
        limit = self.time_limit
        if self.t - self.goal_t0 >= limit - 1e-9:
            self._set_status(
                "timeout",
                f"time limit {limit:.0f} s for this goal reached; not reached, "
                f"{self.goal_distance:.2f} m short",
            )

    def _prepared_laser(self) -> PreparedLaser:
        """The laser on the world (prepared again when the world, its caster or the laser
        model is another object)."""
        laser = self._laser
        occ = self.static.occupied
        geo = self.world.geometry
        if laser is not None:
            src = laser.source
            if src[0] is occ and src[1] is geo and src[2] is self.laser and src[4] is self._caster:
                return laser
        laser = self._laser = PreparedLaser(occ, geo, self.laser, caster=self._caster)
        return laser

    def _collision_cause(self, xy: NDArray[np.float64]) -> str:
        """``"static"`` when the contact is with the map; with a moving obstacle
        ``"robot"`` when the robot was moving (above 0.05 m/s) with any component of its
        velocity towards the obstacle, else ``"obstacle"`` (run into while stopped, or from
        behind while moving away)."""
        pose = self.robot.pose
        static = self.static.of_footprint(self.footprint, pose)
        if not len(self.obstacles) or static < 0.0:
            return "static"
        pos = self._obstacles_at(self.t)
        d = np.hypot(*(pos - xy[None, :]).T) - self.obstacles.radii
        k = int(np.argmin(d))
        n = pos[k] - xy
        n = n / max(float(np.hypot(n[0], n[1])), 1e-9)
        tw = self.robot.twist
        th = self.robot.pose.theta
        closing = tw.v * (math.cos(th) * n[0] + math.sin(th) * n[1])
        return "robot" if abs(tw.v) > 0.05 and closing > 0.0 else "obstacle"

    def _after_plan(self, out: PlanOutcome) -> None:
        """Hand a new plan to the local navigator; a first plan that failed ends the run."""
        if out.plan is not None:
            if self._goal_plan_length is None:  # the goal's first plan sets its time limit
                self._goal_plan_length = path_length(out.plan.path)
            # the clearance the plan has on what is known (the known map's for the prediction)
            known = self.nav.plan_clearance(static=self.known)
            if known is not None:
                self.local.clearance = known
            self.local.set_plan(out.plan.path)
            if self.status in ("planning", "no_path"):
                self._set_status("running", "")
        elif out.error is not None and self.nav.plan is None:
            self._set_status("no_path", f"{type(out.error).__name__}: {out.error}")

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
            obstacles_xy=_readonly(self._obstacles_at(self.t)),
            obstacles_r=_readonly(np.asarray(self.obstacles.radii)),
            trajectory=_readonly(self.log.view()[:, 1:3]),
            clearance=self._clearance,
            min_clearance=self.min_clearance,
            distance=self.distance,
            replans=self.replans,
            stuck_events=self.stuck_events,
            events=tuple(self.events[-20:]),
            costmap_version=self.nav.costmap_version,
            mode=self._last_cmd_mode,
            field=self._field,
            scan_pose=self._scan_pose,
            sensor_pose=self.laser.sensor_pose(self._scan_pose),
            world_version=self.world_version,
            speed_limit=self._speed_limit,
            predicted=None if self._predicted is None else _readonly(self._predicted),
            prediction=self._prediction,
            tracked=None if self._tracked is None else _readonly(self._tracked),
            time_limit=self.time_limit,
            goal_t0=self.goal_t0,
            goal_distance=self.goal_distance,
        )


#: The world's clearance and ray caster of the last few worlds: a sweep or benchmark worker
#: runs many simulators on one map and builds them once. Keyed by the grid's placement, the
#: lethal threshold and a hash of its cells (so a grid edited in place is not served stale).
_TRUTH_CACHE: dict[tuple[object, ...], tuple[StaticClearance, RayCaster]] = {}
_TRUTH_CACHE_SIZE = 4

#: the (0, 2) positions of no moving obstacles (read-only: callers only read them)
_NO_XY = np.zeros((0, 2))
_NO_XY.setflags(write=False)


def _world_truth(world: OccupancyGrid, threshold: int) -> tuple[StaticClearance, RayCaster]:
    """``(StaticClearance, RayCaster)`` of ``world`` at ``threshold``, built once per map
    content (both are read-only once built)."""
    g = world.geometry
    data = np.ascontiguousarray(world.data)
    key = (
        g.width,
        g.height,
        g.resolution,
        g.origin_x,
        g.origin_y,
        int(threshold),
        hash(data.tobytes()),
    )
    hit = _TRUTH_CACHE.get(key)
    if hit is not None and np.array_equal(hit[0].grid.data, data):
        return hit
    static = StaticClearance(world, lethal_threshold=threshold)
    built = (static, RayCaster(static.occupied))
    if len(_TRUTH_CACHE) >= _TRUTH_CACHE_SIZE:
        _TRUTH_CACHE.pop(next(iter(_TRUTH_CACHE)))
    _TRUTH_CACHE[key] = built
    return built


def path_length(path: NDArray[np.float64]) -> float:
    """Length (m) of an (N, 2) polyline (m); 0 for fewer than two points."""
    p = np.asarray(path, dtype=np.float64)
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T))) if len(p) > 1 else 0.0


def _check_start(grid: OccupancyGrid, start: Pose2D, world: OccupancyGrid | None = None) -> Pose2D:
    xy = (start.x, start.y, start.theta)
    if not all(math.isfinite(v) for v in xy) or not all(
        bool(g.geometry.contains_world(np.array(xy[:2]))) for g in (grid, world or grid)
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


def with_seed(params: Params, seed: int) -> Params:
    """``params`` with another simulation seed (for repeated runs)."""
    return replace(params, simulation=replace(params.simulation, seed=int(seed)))


__all__ = [
    "Event",
    "Simulator",
    "Snapshot",
    "STATUSES",
    "TERMINAL",
    "goal_time_limit",
    "goal_time_limit_reason",
    "with_seed",
]

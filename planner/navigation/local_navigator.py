"""The driving half of the navigation core (what ``apf_local`` runs, and the simulator).

:class:`LocalNavigator` owns the APF controller and the checkers of one goal: it hands the
controller each new plan with the clearance the planner left along it (``adaptive_rho0``),
computes the commands, tracks the moving obstacles in the laser
(:mod:`planner.navigation.tracking`), checks each command by forward simulation
(:mod:`planner.control.collision`: slow down or stop before a predicted contact, moving
obstacles at their predicted positions), and after each step tells whether the goal is
reached (Nav2's goal checker), whether the robot is stuck (fix 1: it then starts an escape;
the caller asks the planning half for a replan) or has given up, and whether the progress
checker still sees movement.

Example::

    nav = LocalNavigator(params, clearance=StaticClearance(grid, lethal_threshold=65))
    nav.set_goal(goal, None)
    nav.set_plan(plan.path)
    cmd = nav.compute(pose, twist, scan, hits=hits, t=t)
    if nav.goal_reached(pose): ...
    state = nav.check_stuck(t, pose, twist.v)   # "ok", "stuck" or "gave_up"
"""

from __future__ import annotations

import math
import struct
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from planner.config.params import Params
from planner.control.checkers import GoalChecker, ProgressChecker, StuckDetector
from planner.control.collision import CollisionPredictor, PathFollow, PredictionOptions
from planner.control.controller import ApfController, Command
from planner.control.kinematics import limit_command
from planner.control.path_tracker import PathTracker
from planner.kernels import njit
from planner.navigation.clearance import CostmapClearance, StaticClearance
from planner.navigation.events import EventSink, ignore_events
from planner.navigation.local_step import CONSTS, FREE, STATE, local_step
from planner.navigation.setup import robot_limits
from planner.navigation.tracking import ObstacleTracker, TrackerOptions
from planner.types import LaserScan, Pose2D, Twist2D, frozen_of

StuckState = Literal["ok", "stuck", "gave_up"]

_EMPTY_MOVERS = np.zeros((0, 5))
_NO_POINTS = np.zeros((0, 2))
#: packs the (32,) float64 state of the one-call step into its memory, in :data:`STATE` order
_PACK_STATE = struct.Struct(f"={len(STATE)}d")
#: points on the rim of each moving obstacle's predicted disc, for the repulsion
_RIM = np.stack(
    [
        np.cos(np.linspace(0, 2 * np.pi, 12, endpoint=False)),
        np.sin(np.linspace(0, 2 * np.pi, 12, endpoint=False)),
    ],
    axis=1,
)


def prediction_options(params: Params) -> PredictionOptions:
    """The collision prediction parameters of ``apf_local``."""
    lp = params.local_planner
    return PredictionOptions(
        enabled=lp.use_collision_detection,
        horizon=lp.max_allowed_time_to_collision_up_to_carrot,
        time_step=lp.simulation_time_step,
        collision_margin=lp.collision_margin,
        slowdown_margin=lp.slowdown_margin,
        slowdown_ratio=lp.slowdown_ratio,
        follow_path=lp.collision_rollout == "path",
    )


def tracker_options(params: Params) -> TrackerOptions:
    """The moving-obstacle tracker parameters of ``apf_local``."""
    lp = params.local_planner
    return TrackerOptions(
        enabled=lp.use_obstacle_tracking,
        cluster_tolerance=lp.cluster_tolerance,
        max_obstacle_size=lp.max_obstacle_size,
        min_obstacle_speed=lp.min_obstacle_speed,
        max_obstacle_speed=lp.max_obstacle_speed,
        track_timeout=lp.track_timeout,
    )


@njit(cache=True)
def _rims_after(hits, movers, x, y, vx, vy, horizon, rim):
    """``hits`` (M, 2) followed by the (12 K, 2) rim points of :func:`predicted_rims`, in
    one array (the same arithmetic as the vectorised form, element by element)."""
    m = hits.shape[0]
    n_rim = rim.shape[0]
    out = np.empty((m + movers.shape[0] * n_rim, 2))
    out[:m] = hits
    j = m
    for k in range(movers.shape[0]):
        px = movers[k, 0] - x
        py = movers[k, 1] - y
        ux = movers[k, 2] - vx
        uy = movers[k, 3] - vy
        uu = ux * ux + uy * uy
        t = -(px * ux + py * uy) / (uu if uu >= 1e-9 or math.isnan(uu) else 1e-9)
        if not uu > 1e-9:
            t = 0.0
        if t < 0.0:
            t = 0.0
        if t > horizon:
            t = horizon
        cx = movers[k, 0] + movers[k, 2] * t
        cy = movers[k, 1] + movers[k, 3] * t
        r = movers[k, 4]
        for i in range(n_rim):
            out[j, 0] = cx + r * rim[i, 0]
            out[j, 1] = cy + r * rim[i, 1]
            j += 1
    return out


def predicted_rims(
    movers: NDArray[np.float64], xy: tuple[float, float], vel: tuple[float, float], horizon: float
) -> NDArray[np.float64]:
    """(12 K, 2) points on the rim of each moving disc (K, 5) where it will be at its
    closest approach to a robot at ``xy`` moving at ``vel`` (m, m/s), within ``horizon`` s:
    what the controller repels from (time-to-closest-approach repulsion)."""
    return _rims_after(
        _NO_POINTS,
        np.ascontiguousarray(movers, dtype=np.float64).reshape(-1, 5),
        float(xy[0]),
        float(xy[1]),
        float(vel[0]),
        float(vel[1]),
        float(horizon),
        _RIM,
    )


class LocalNavigator:
    """Controller, goal checker, stuck detection with escapes, progress checker.

    Args:
        params: the parameter tree (``apf_local``: local planner, recovery, robot).
        clearance: the static map's clearance, for ``adaptive_rho0`` (None: no map known).
        on_event: where events go (see :mod:`planner.navigation.events`).
    """

    def __init__(
        self,
        params: Params,
        *,
        clearance: StaticClearance | CostmapClearance | None = None,
        on_event: EventSink = ignore_events,
    ) -> None:
        self.params = params
        self.clearance = clearance
        self.on_event = on_event
        lp, rp = params.local_planner, params.recovery
        self.controller = ApfController(lp, params.robot)
        self._limits = robot_limits(params)
        self.goal_checker = GoalChecker(lp.xy_goal_tolerance, lp.yaw_goal_tolerance)
        self.progress_checker = ProgressChecker(
            rp.required_movement_radius, rp.movement_time_allowance
        )
        self.stuck = StuckDetector(rp.stuck_speed, rp.stuck_time, rp.stuck_progress)
        self.predictor = CollisionPredictor(prediction_options(params))
        self.tracker = ObstacleTracker(tracker_options(params))
        self.stuck_events = 0
        self.no_progress_reported = False
        self.goal: NDArray[np.float64] | None = None
        self.goal_yaw: float | None = None
        #: :meth:`_step_consts`' array and what it was built from
        self._consts = np.zeros(0)
        self._consts_key: tuple[object, ...] = (None, None, None, None)
        #: :func:`~planner.navigation.local_step.local_step`'s ``state``, filled each step
        self._state = np.zeros(len(STATE))
        self._state_bytes = self._state.data.cast("B")  # what _PACK_STATE fills

    def set_params(self, params: Params) -> None:
        """Apply new parameters from the next step on (filter, PID and checker state kept)."""
        self.params = params
        lp, rp = params.local_planner, params.recovery
        self.controller.set_params(lp, params.robot)
        self._limits = robot_limits(params)
        self.predictor.options = prediction_options(params)
        self.tracker.options = tracker_options(params)
        self.goal_checker.xy_tol = lp.xy_goal_tolerance
        self.goal_checker.yaw_tol = lp.yaw_goal_tolerance
        self.stuck.speed, self.stuck.window, self.stuck.progress = (
            rp.stuck_speed,
            rp.stuck_time,
            rp.stuck_progress,
        )
        self.progress_checker.radius = rp.required_movement_radius
        self.progress_checker.allowance = rp.movement_time_allowance

    def set_goal(self, goal: NDArray[np.float64], goal_yaw: float | None) -> None:
        """A new goal (2,), m: the checkers start over."""
        self.goal = np.asarray(goal, dtype=np.float64)[:2].copy()
        self.goal_yaw = goal_yaw
        self.controller.set_goal(self.goal, goal_yaw)
        self.goal_checker.reset()
        self.stuck_events = 0
        self.stuck.reset()

    def set_plan(self, path: NDArray[np.float64]) -> None:
        """Follow ``path`` (N, 2) to the current goal (with ``follow_path``; without, the
        controller attracts straight to the goal and ignores it)."""
        if self.goal is None:
            raise ValueError("set the goal before the plan")
        if self.params.local_planner.follow_path:
            clearance = None if self.clearance is None else self.clearance.along(path)
            self.controller.set_plan(
                path, goal=self.goal, goal_yaw=self.goal_yaw, clearance=clearance
            )

    @property
    def progress(self) -> PathTracker | None:
        """Where the robot is along the followed plan (None: no plan followed)."""
        return self.controller.tracker

    def compute(
        self,
        pose: Pose2D,
        twist: Twist2D,
        scan: LaserScan | None,
        *,
        hits: NDArray[np.float64] | None,
        t: float,
        dt: float | None = None,
    ) -> Command:
        """The command for this step, within the robot's velocity and acceleration limits
        from the measured ``twist`` (a closed-loop velocity smoother: what a robot receives
        is what it can do).

        Args:
            pose, twist: the robot's pose and measured velocity (m, rad, m/s, rad/s).
            scan: the latest scan (None: no repulsion).
            hits: (M, 2) the scan's points in the world, if already known.
            t: time, s.
            dt: the control period, s (None: ``1 / controller_frequency``).
        """
        lp = self.params.local_planner
        period = lp.dt if dt is None else dt
        if hits is None and scan is not None:
            hits = scan.points_world(pose)
        movers = _EMPTY_MOVERS
        static_pts = hits
        apf_pts = hits
        inc = None if scan is None else scan.angle_increment
        if self.tracker.options.enabled and hits is not None:
            cl = self.clearance
            movers = self.tracker.update(
                hits,
                sensor_xy=(pose.x, pose.y),
                t=t,
                static_distance=None if cl is None else cl.distance,
                origin=(0.0, 0.0) if cl is None else (cl.grid.origin[0], cl.grid.origin[1]),
                resolution=1.0 if cl is None else cl.grid.resolution,
            )
            if movers.shape[0]:
                static_pts = hits[~self.tracker.moving_mask]
                c = np.cos(pose.theta)
                s = np.sin(pose.theta)
                apf_pts = _rims_after(
                    np.ascontiguousarray(hits, dtype=np.float64),
                    movers,
                    pose.x,
                    pose.y,
                    twist.v * c,
                    twist.v * s,
                    float(self.predictor.options.horizon),
                    _RIM,
                )
        lim = self._limits
        ctrl = self.controller
        cl = self.clearance
        if isinstance(cl, CostmapClearance):
            cl = cl.static  # the known map; the laser points stand for the obstacle layer
        predictor = self.predictor
        sight = None if lp.visible_lookahead_predicted else hits
        if apf_pts is not None and predictor.options.enabled and 0.0 <= period < math.inf:
            inputs = ctrl.step_inputs(
                pose, twist, dt=period, t_now=t, goal_checker=self.goal_checker,
                obstacle_points=apf_pts, beam_increment=inc, sight_points=sight,
            )  # fmt: skip
            if inputs is not None:
                if static_pts is apf_pts:  # no movers: the controller's points (one array)
                    static_pts = inputs[1][2]
                return self._one_call(inputs, pose, twist, static_pts, movers, cl, period)
        cmd = ctrl.compute_velocity_commands(
            pose,
            twist,
            None if apf_pts is not None else scan,
            obstacle_points=apf_pts,
            beam_increment=inc,
            sight_points=sight,
            dt=period,
            t_now=t,
            goal_checker=self.goal_checker,
        )
        limited = limit_command(cmd.twist, twist, lim, period)
        follow = None
        tr = ctrl.tracker
        if predictor.options.follow_path and tr is not None and lp.follow_path:
            follow = frozen_of(
                PathFollow,
                path=tr.path,
                s=tr.s,
                progress=tr.progress_s,
                lookahead=max(ctrl.carrot_distance, 0.1),
                kp=lp.heading_kp if lp.use_pid else 1e3,
                rotate_angle=lp.rotate_in_place_angle,
                w_max=lim.max_vel_theta,
            )
        pred = predictor.check(
            pose,
            twist,
            limited,
            _NO_POINTS if static_pts is None else static_pts,
            follow=follow,
            **self._predictor_inputs(movers, cl),
        )
        if pred.twist is not limited:
            limited = limit_command(pred.twist, twist, lim, period)
            # the low-pass goes on from what is sent
            ctrl.prev = limited
        # dataclasses.replace without its per-call field introspection (same fields)
        out = frozen_of(Command, **cmd.__dict__)
        out.__dict__.update(twist=limited, prediction=pred, movers=movers)
        return out

    def _predictor_inputs(
        self, movers: NDArray[np.float64], cl: StaticClearance | CostmapClearance | None
    ) -> dict[str, Any]:
        """The collision predictor's keyword arguments of this step but the points and the
        path: the body, the limits, the movers and the known map's distance field."""
        lim = self._limits
        lp = self.params.local_planner
        ctrl = self.controller
        return {
            "radius": lim.radius,
            "polygon": ctrl.body_polygon,
            "inscribed": ctrl.body_inscribed,
            "acc": (lim.acc_lim_x, lim.decel_lim_x, lim.acc_lim_theta),
            "movers": movers,
            "distance": None if cl is None else cl.distance,
            "origin": (0.0, 0.0) if cl is None else (cl.grid.origin[0], cl.grid.origin[1]),
            "resolution": 1.0 if cl is None else cl.grid.resolution,
            "v_range": (lim.min_vel_x, min(lp.max_speed, lim.max_vel_x)),
            "w_max": lim.max_vel_theta,
        }

    def _one_call(
        self,
        inputs: tuple[tuple[Any, ...], tuple[NDArray[np.float64], ...], float, float],
        pose: Pose2D,
        twist: Twist2D,
        static_pts: NDArray[np.float64] | None,
        movers: NDArray[np.float64],
        cl: StaticClearance | CostmapClearance | None,
        period: float,
    ) -> Command:
        """:meth:`compute`'s controller step, limits, prediction and limits in one compiled
        call (:func:`~planner.navigation.local_step.local_step`; the same results)."""
        ctrl = self.controller
        predictor = self.predictor
        head, arrays, conic, rep_scale = inputs
        grid = None if cl is None else cl.grid
        # one array, filled each step (the compiled call's argument check sees the same one)
        state = self._state
        # packed straight into its memory: what ``state[:] = (...)`` stores, in a third of
        # the time (each value converted as float() does)
        _PACK_STATE.pack_into(
            self._state_bytes,
            0,
            *head,
            float(twist.w),
            0.0 if grid is None else float(grid.origin[0]),
            0.0 if grid is None else float(grid.origin[1]),
            1.0 if grid is None else float(grid.resolution),
        )
        p_pts, p_poly, p_mv, p_dist, scratch, best = predictor.step_arrays(
            _NO_POINTS if static_pts is None else static_pts,
            polygon=ctrl.body_polygon,
            movers=movers,
            distance=None if cl is None else cl.distance,
        )
        geometry, command, (lv, lw), (code, pv, pw, scale, t_c), (sv, sw), out, trail = (
            local_step(state, self._step_consts(), *arrays, p_pts, p_poly, p_dist, p_mv,
                       scratch, best)
        )  # fmt: skip
        cmd = ctrl.take_step(geometry, command, out, conic, rep_scale)
        limited = Twist2D(lv, lw)
        pred = predictor.take_result(code, pv, pw, scale, t_c, limited, trail)
        if code != FREE:
            limited = Twist2D(sv, sw)
            # the low-pass goes on from what is sent
            ctrl.prev = limited
        # take_step's command is a new object nobody else holds: completed in place
        cmd.__dict__.update(twist=limited, prediction=pred, movers=movers)
        return cmd

    def _step_consts(self) -> NDArray[np.float64]:
        """:func:`~planner.navigation.local_step.local_step`'s ``consts`` (57,), built again
        when the controller's, the limits', the predictor's or the local parameters are
        other objects."""
        ctrl = self.controller
        lp = self.params.local_planner
        lim = self._limits
        predictor = self.predictor
        head = ctrl.step_constants()
        o = predictor.options
        key = self._consts_key
        if key[0] is not head or key[1] is not lim or key[2] is not o or key[3] is not lp:
            n_steps, time_step, horizon, stop_margin, slow_margin, slow_ratio = (
                predictor.constants()
            )
            polygon = ctrl.body_polygon
            inscribed = ctrl.body_inscribed
            map_radius = lim.radius if inscribed is None or polygon is None else inscribed
            values = (
                *head,
                lim.min_vel_x, lim.max_vel_x, lim.max_vel_theta, lim.acc_lim_x,
                lim.decel_lim_x, lim.acc_lim_theta,
                time_step, n_steps, horizon, lim.radius, map_radius, stop_margin, slow_margin,
                slow_ratio, lim.min_vel_x, min(lp.max_speed, lim.max_vel_x), lim.max_vel_theta,
                bool(o.follow_path and lp.follow_path), lp.heading_kp if lp.use_pid else 1e3,
                lp.rotate_in_place_angle, lim.max_vel_theta,
            )  # fmt: skip
            if len(values) != len(CONSTS):
                raise AssertionError(f"local_step takes {len(CONSTS)} constants, got {len(values)}")
            self._consts = np.array([float(v) for v in values], dtype=np.float64)
            self._consts_key = (head, lim, o, lp)
        return self._consts

    def goal_reached(self, pose: Pose2D) -> bool:
        """Nav2's goal checker on ``pose`` (stateful: once the position is in, only the yaw
        counts)."""
        if self.goal is None:
            return False
        return self.goal_checker.is_goal_reached(pose, self.goal, self.goal_yaw)

    def check_stuck(self, t: float, pose: Pose2D, v: float) -> StuckState:
        """Stuck detection (fix 1): ``"stuck"`` starts an escape (longer lookahead, damped
        repulsion; the caller asks for a replan), ``"gave_up"`` after ``max_stuck_replans``
        stuck events."""
        rp = self.params.recovery
        if not (rp.stuck_detection and self.stuck.update(t, pose, v)):
            return "ok"
        self.stuck_events += 1
        self.on_event("stuck", "", f"stuck at ({pose.x:.2f}, {pose.y:.2f})")
        if self.stuck_events >= rp.max_stuck_replans:
            return "gave_up"
        self.controller.boost_lookahead(
            t, rp.stuck_time, rp.escape_lookahead_gain, rp.escape_rep_scale
        )
        self.on_event("escape", "lookahead", f"lookahead x{rp.escape_lookahead_gain:g}")
        return "stuck"

    def check_progress(self, t: float, pose: Pose2D) -> bool:
        """Nav2's progress checker: False (reported once) while the robot stays within
        ``required_movement_radius`` for more than ``movement_time_allowance``."""
        if not self.progress_checker.check(pose, t):
            if not self.no_progress_reported:
                self.on_event("no_progress", "", "progress checker: no movement")
                self.no_progress_reported = True
            return False
        self.no_progress_reported = False
        return True

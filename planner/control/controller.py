"""The APF local controller ("the guard"): forces -> (v, w) for a differential drive.

``ApfController.compute_velocity_commands`` (nav2_core::Controller shape) does, per step:

1. lookahead: the point ``lookahead`` metres along the A* path past the robot's progress
   (the progress only moves forward; fix 1). With ``follow_path`` off it attracts straight
   to the goal: pure APF. After a stuck event (:meth:`ApfController.boost_lookahead`) the
   lookahead and the conic pull grow and the repulsion is damped for a while;
2. forces: conic-quadratic attraction to that point, Khatib repulsion from every laser point
   within ``rho0`` (world frame; ``adaptive_rho0`` shrinks it to the planned clearance),
   scaled near the goal by the GNRON factor (fix 2), clipped
   (:func:`~planner.control.apf.field_forces`);
3. command: heading error of the total force, rotate in place above
   ``rotate_in_place_angle``, else ``v = max_speed cos(e)`` scaled by the force; ``w`` from a
   heading PID with anti-windup (fix 4; off = bang-bang steering);
4. a first-order low-pass on ``(v, w)`` (fix 4);
5. inside ``final_approach_radius`` of the goal: a direct servo onto the goal (fix 2); once
   the goal checker has the position, align the goal's yaw;
6. speed regulation (:mod:`planner.control.regulation`, Nav2 RPP's curvature, proximity and
   approach scalings, each switchable): the forward speed of steps 3 and 5 is clipped to the
   regulated limit, reported in :attr:`Command.speed_limit`.

The returned :class:`Command` carries the twist, the forces and the :class:`FieldState` that
produced them, so a drawn field is the applied one. The escape state changes only in
:meth:`ApfController.compute_velocity_commands` (and :meth:`~ApfController.boost_lookahead`,
which starts an escape).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.config.params import LocalPlannerParams, RobotParams
from planner.control.apf import FieldState, Forces, beam_weights, field_forces, goal_factor_code
from planner.control.apf_step import guard_geometry
from planner.control.checkers import GoalChecker
from planner.control.collision import Prediction, footprint_clearance
from planner.control.command_step import MODES, apf_command, command_constants, guard_step
from planner.control.path_tracker import PathTracker
from planner.control.pid import HeadingPid
from planner.control.regulation import RegulationOptions, SpeedLimit, regulated_speed_limit
from planner.types import LaserScan, Pose2D, Twist2D, as_points
from planner.world.footprint import Footprint

_EMPTY_1 = np.zeros(0)
_EMPTY_2 = np.zeros((0, 2))


@dataclass(frozen=True, init=False)
class Command:
    """One control output: the twist, the forces behind it and what the controller did.

    Attributes:
        twist: the command, m/s and rad/s.
        forces: the force components at the robot (world frame).
        lookahead_point: (2,) the attraction target, m.
        mode: ``"apf"``, ``"rotate"``, ``"final_approach"``, ``"align_yaw"`` or ``"idle"``.
        heading_error: rad, of the force (or of the goal direction in the servo modes).
        field: the field that produced ``forces`` (None when idle).
        speed_limit: the regulated forward speed limit of this step, m/s, and its parts.
        prediction: the collision predictor's decision on the twist (set by the navigator).
        movers: (K, 5) the moving obstacles tracked this step, ``x, y, vx, vy, r``.
    """

    twist: Twist2D
    forces: Forces
    lookahead_point: NDArray[np.float64]
    mode: str
    heading_error: float
    field: FieldState | None = None
    speed_limit: SpeedLimit | None = None
    prediction: Prediction | None = None
    movers: NDArray[np.float64] | None = None

    def __init__(
        self,
        twist: Twist2D,
        forces: Forces,
        lookahead_point: NDArray[np.float64],
        mode: str,
        heading_error: float,
        field: FieldState | None = None,
        speed_limit: SpeedLimit | None = None,
        prediction: Prediction | None = None,
        movers: NDArray[np.float64] | None = None,
    ) -> None:
        # the frozen dataclass's fields, set without object.__setattr__ (one a step;
        # tests/planner/test_frozen_of.py checks this matches the fields)
        d = self.__dict__
        d["twist"] = twist
        d["forces"] = forces
        d["lookahead_point"] = lookahead_point
        d["mode"] = mode
        d["heading_error"] = heading_error
        d["field"] = field
        d["speed_limit"] = speed_limit
        d["prediction"] = prediction
        d["movers"] = movers


def regulation_options(local: LocalPlannerParams) -> RegulationOptions:
    """The regulation parameters of ``apf_local``."""
    return RegulationOptions(
        use_curvature=local.use_regulated_linear_velocity_scaling,
        min_radius=local.regulated_linear_scaling_min_radius,
        min_speed=local.regulated_linear_scaling_min_speed,
        use_proximity=local.use_cost_regulated_linear_velocity_scaling,
        cost_scaling_dist=local.cost_scaling_dist,
        cost_scaling_gain=local.cost_scaling_gain,
        use_approach=local.use_approach_linear_velocity_scaling,
        approach_dist=local.approach_velocity_scaling_dist,
        min_approach_speed=local.min_approach_linear_velocity,
    )


class ApfController:
    """The local planner. Parameters are swapped live with :meth:`set_params`.

    Example::

        ctrl = ApfController(params.local_planner, params.robot)
        ctrl.set_plan(plan.path, goal=(4.0, 2.0))
        cmd = ctrl.compute_velocity_commands(pose, twist, scan, dt=0.05)
    """

    def __init__(self, local: LocalPlannerParams, robot: RobotParams) -> None:
        self.local = local
        self.robot = robot
        self._inscribed = Footprint.from_params(robot).body_inscribed_radius
        self._set_body(robot)
        self.pid = HeadingPid(
            local.heading_kp, local.heading_ki, local.heading_kd, robot.max_vel_theta
        )
        self.tracker: PathTracker | None = None
        self.path_clearance: NDArray[np.float64] | None = None
        #: the smallest planned clearance within two vertices of each path vertex (m)
        self._near_min_arr = _EMPTY_1
        self._field: FieldState | None = None
        #: the local parameters :attr:`_field` was last made or checked against
        self._field_local: LocalPlannerParams | None = None
        self.goal: NDArray[np.float64] | None = None
        self.goal_yaw: float | None = None
        #: the last command (None after a reset: the low-pass then starts from the velocity)
        self.prev: Twist2D | None = None
        #: the low-passed force (fx, fy) the heading follows (None: start from the next one)
        self._f_filt: tuple[float, float] | None = None
        self.escape_rep_scale = 1.0
        self.lookahead_gain = 1.0
        self.gain_until = -math.inf
        self.regulation = regulation_options(local)
        #: how far along the path the last target was, m (the lookahead, or less where
        #: ``visible_lookahead`` shortened it)
        self.carrot_distance = local.lookahead
        #: :func:`command_constants` of (local, robot, regulation), rebuilt when one is
        #: another object
        self._consts_key: tuple[object, object, object] = (None, None, None)
        self._consts: tuple[tuple[Any, ...], tuple[Any, ...]] = ((), ())
        self._consts_flat: tuple[Any, ...] = ()

    def _set_body(self, robot: RobotParams) -> None:
        fp = Footprint.from_params(robot)
        #: the body for the proximity scaling: its polygon (None: the disc) and radius
        self.body_polygon = fp.polygon if fp.is_polygon else None
        self.body_radius = fp.body_circumscribed_radius
        self.body_inscribed = fp.body_inscribed_radius
        self._body_poly = (
            _EMPTY_2
            if self.body_polygon is None
            else np.ascontiguousarray(self.body_polygon, dtype=np.float64)
        )

    def set_params(self, local: LocalPlannerParams, robot: RobotParams) -> None:
        """Apply new parameters from the next step on (filter and PID state are kept)."""
        self.local = local
        if robot != self.robot:
            self._inscribed = Footprint.from_params(robot).body_inscribed_radius
            self._set_body(robot)
        self.robot = robot
        self.pid.kp, self.pid.ki, self.pid.kd = local.heading_kp, local.heading_ki, local.heading_kd
        self.pid.limit = robot.max_vel_theta
        self.regulation = regulation_options(local)

    def set_plan(
        self,
        path: NDArray[np.float64],
        *,
        goal: NDArray[np.float64] | tuple[float, float],
        goal_yaw: float | None = None,
        clearance: NDArray[np.float64] | None = None,
    ) -> None:
        """Follow a new global path (N, 2) towards ``goal`` (2,).

        ``clearance`` (N,) optionally gives the static clearance (m) the planner left at each
        path point; with ``adaptive_rho0`` the repulsion range shrinks to it in passages
        narrower than ``2 rho0`` (the walls the path was planned between do not hold the
        robot back; anything closer than planned still repels)."""
        self.tracker = PathTracker(path)
        self.path_clearance = (
            None if clearance is None else np.ascontiguousarray(clearance, dtype=np.float64)
        )
        if self.path_clearance is not None:
            # smallest clearance within two vertices of each vertex
            c = np.pad(self.path_clearance, 2, mode="edge")
            win = np.lib.stride_tricks.sliding_window_view(c, 5)
            self._near_min_arr = np.ascontiguousarray(win.min(axis=1))
        self.goal = np.asarray(goal, dtype=np.float64)[:2].copy()
        self.goal_yaw = goal_yaw

    def set_goal(
        self, goal: NDArray[np.float64] | tuple[float, float], goal_yaw: float | None
    ) -> None:
        """Change the goal without a path (pure APF mode uses only this)."""
        self.goal = np.asarray(goal, dtype=np.float64)[:2].copy()
        self.goal_yaw = goal_yaw

    def reset(self) -> None:
        self.pid.reset()
        self.prev = None
        self._f_filt = None
        self.tracker = None
        self.lookahead_gain = 1.0
        self.gain_until = -math.inf

    def boost_lookahead(
        self, t_now: float, duration: float, gain: float, rep_scale: float = 1.0
    ) -> None:
        """Start an escape after a stuck event: until ``t_now + duration`` look ``gain`` times
        further along the path (and pull as much harder), with the repulsion scaled by
        ``rep_scale`` so the path planned on the inflated costmap leads the robot out. An
        escape acts only while the controller follows a path."""
        self.lookahead_gain = gain
        self.escape_rep_scale = rep_scale
        self.gain_until = t_now + duration

    def escaping(self, t_now: float) -> bool:
        """True while an escape started by :meth:`boost_lookahead` is in force."""
        return self.local.follow_path and self.tracker is not None and t_now < self.gain_until

    def lookahead_point(
        self,
        pose: Pose2D,
        t_now: float = 0.0,
        obstacles: NDArray[np.float64] | None = None,
        speed: float = 0.0,
    ) -> NDArray[np.float64]:
        """The attraction target for ``pose`` at time ``t_now`` (advances the path progress,
        which only moves forward, and sets :attr:`carrot_distance`).

        With ``visible_lookahead`` and ``obstacles`` (M, 2) the target is the farthest path
        point within the lookahead that the body reaches in a straight line, clearing every
        obstacle point by ``collision_margin`` (a carrot past a corner pulls the robot
        across the corner); it is then pushed out along its own direction to the full
        lookahead point's distance, so the pull keeps its strength (the speed) and only its
        direction changes.

        With ``use_velocity_scaled_lookahead_dist`` the lookahead is the distance driven at
        ``speed`` (the measured forward speed, m/s) in ``lookahead_time``, clamped to
        ``[min_lookahead_dist, max_lookahead_dist]`` (Nav2 RPP): a fast robot looks
        further ahead, so it sees a turn while it can still brake and turn onto it."""
        assert self.goal is not None
        lp = self.local
        base = self.base_lookahead(speed)
        if not lp.follow_path or self.tracker is None:
            self.carrot_distance = base
            return self.goal
        gain = self.lookahead_gain if self.escaping(t_now) else 1.0
        tr = self.tracker
        dist = base * gain
        s = tr.update((pose.x, pose.y), window=max(1.0, 3.0 * dist))
        full = tr.point_at(s + dist)
        self.carrot_distance = dist
        if lp.visible_lookahead and obstacles is not None and obstacles.shape[0]:
            sv = tr.visible_s(
                (pose.x, pose.y), dist, obstacles, radius=self.body_radius + lp.collision_margin
            )
            if sv < s + dist - 1e-9:
                self.carrot_distance = sv - s
                p = tr.point_at(sv)
                dx, dy = float(p[0]) - pose.x, float(p[1]) - pose.y
                d_vis = math.hypot(dx, dy)
                d_full = math.hypot(float(full[0]) - pose.x, float(full[1]) - pose.y)
                if d_vis > 1e-6:
                    k = max(d_full, d_vis) / d_vis
                    return np.array([pose.x + k * dx, pose.y + k * dy])
        return full

    def base_lookahead(self, speed: float) -> float:
        """The lookahead distance (m) at forward speed ``speed`` (m/s), before an escape's
        boost: ``lookahead``, or with ``use_velocity_scaled_lookahead_dist``
        ``clip(|speed| lookahead_time, min_lookahead_dist, max_lookahead_dist)``."""
        lp = self.local
        lo = lp.min_lookahead_dist
        scaled = min(max(abs(speed) * lp.lookahead_time, lo), max(lp.max_lookahead_dist, lo))
        return scaled if lp.use_velocity_scaled_lookahead_dist else lp.lookahead

    def field_state(self, t_now: float) -> FieldState:
        """The field the controller applies at ``t_now`` from the current progress."""
        assert self.goal is not None
        lp = self.local
        escaping = self.escaping(t_now)
        gain = self.lookahead_gain if escaping else 1.0
        return FieldState(
            goal=self.goal,
            att_gain=lp.att_gain,
            conic_distance=lp.att_conic_distance * gain,
            rep_gain=lp.rep_gain,
            rho0=self.effective_rho0(),
            rep_scale=self.escape_rep_scale if escaping else 1.0,
            goal_factor=lp.goal_factor,  # type: ignore[arg-type]
            alpha_goal=lp.alpha_goal,
            ge_cui_n=lp.ge_cui_n,
            max_force=lp.max_force,
        )

    def forces_at(
        self,
        xy: NDArray[np.float64],
        target: NDArray[np.float64],
        obstacles: NDArray[np.float64],
        weights: NDArray[np.float64],
        *,
        t_now: float = 0.0,
    ) -> Forces:
        """Force components at position(s) ``xy`` (2,) or (..., 2) for a target and obstacle
        points, as the controller applies them at ``t_now`` (effective rho0, escape boosts)."""
        return field_forces(xy, target, obstacles, weights, self.field_state(t_now))

    def compute_velocity_commands(
        self,
        pose: Pose2D,
        velocity: Twist2D,
        scan: LaserScan | None,
        *,
        dt: float,
        t_now: float = 0.0,
        goal_checker: GoalChecker | None = None,
        obstacle_points: NDArray[np.float64] | None = None,
        beam_increment: float | None = None,
        sight_points: NDArray[np.float64] | None = None,
    ) -> Command:
        """One control step.

        Args:
            pose: the robot's pose (m, m, rad).
            velocity: its measured velocity (m/s, rad/s); the low-pass starts from it when
                there is no previous command (after :meth:`reset`).
            scan: the latest laser scan (None: no repulsion).
            dt: control period, s.
            t_now: time, s (for the escape boost).
            goal_checker: the goal checker of this goal; once it has the position
                (``xy_reached``) the controller aligns the goal's yaw.
            obstacle_points: (M, 2) world obstacle points that replace the scan's hits
                (the simulator passes the hits it already computed).
            beam_increment: angular spacing of ``obstacle_points`` (rad), for the weights.
            sight_points: (S, 2) world points for ``visible_lookahead``'s line of sight
                instead of ``obstacle_points`` (the navigator passes the laser hits, without
                the movers' predicted rims the field repels from).
        """
        lp = self.local
        goal = self.goal
        if goal is None:
            z = np.zeros(2)
            return Command(Twist2D(), Forces(z, z, z), np.array([pose.x, pose.y]), "idle", 0.0)
        if self.prev is None:
            self.prev = velocity
        obstacle_points, weights, sight = self._step_points(
            pose, scan, obstacle_points, beam_increment, sight_points
        )
        o = self.regulation
        tr = self.tracker
        following = lp.follow_path and tr is not None
        command: tuple[Any, ...] | None = None
        if following:
            target, field, forces, nearest, command = self._path_geometry(
                pose,
                t_now,
                obstacle_points,
                weights,
                sight=sight,
                speed=velocity.v,
                command=self._command_state(velocity, goal_checker, dt),
            )
        else:
            target = self.lookahead_point(pose, t_now, sight, speed=velocity.v)
            field = self.field_state(t_now)
            xy = np.array([pose.x, pose.y])
            forces = field_forces(xy, target, obstacle_points, weights, field)
            nearest = (
                footprint_clearance(
                    pose, obstacle_points, radius=self.body_radius, polygon=self.body_polygon
                )
                if o.use_proximity
                else math.inf
            )
        if command is None:
            total = forces.total
            command = apf_command(
                float(pose.x), float(pose.y), float(pose.theta), float(goal[0]), float(goal[1]),
                float(total[0]), float(total[1]), float(target[0]), float(target[1]),
                float(nearest), math.nan, *self._command_state(velocity, goal_checker, dt),
                *self._constants()[1],
            )  # fmt: skip
        return self._take_command(command, target, forces, field)

    def step_inputs(
        self,
        pose: Pose2D,
        velocity: Twist2D,
        *,
        dt: float,
        t_now: float,
        goal_checker: GoalChecker | None,
        obstacle_points: NDArray[np.float64] | None,
        beam_increment: float | None,
        sight_points: NDArray[np.float64] | None,
    ) -> tuple[tuple[Any, ...], tuple[NDArray[np.float64], ...], float, float] | None:
        """For a compiled step that goes on from the controller's (the local navigator's
        :func:`~planner.navigation.local_step.local_step`), what
        :meth:`compute_velocity_commands` would compute with these arguments (no ``scan``):
        ``(state, arrays, conic, rep_scale)``, the step's numbers in the order of
        :data:`~planner.navigation.local_step.STATE` up to ``pid_prev``, its arrays
        ``(path, path_s, pts, sight, weights, near_min, poly)`` (see
        :func:`~planner.control.apf_step.guard_geometry`), the conic distance and the
        repulsion scale; None when the controller is not following a path (no goal, no
        plan or ``follow_path`` off). :meth:`step_constants` are the parameters; hand the
        results to :meth:`take_step`."""
        if self.goal is None or not (self.local.follow_path and self.tracker is not None):
            return None
        if self.prev is None:
            self.prev = velocity
        pts, weights, sight = self._step_points(
            pose, None, obstacle_points, beam_increment, sight_points
        )
        head, arrays, conic, rep_scale = self._geometry_inputs(
            pose, t_now, pts, weights, sight=sight, speed=velocity.v
        )
        return (*head, *self._command_state(velocity, goal_checker, dt)), arrays, conic, rep_scale

    def step_constants(self) -> tuple[Any, ...]:
        """The parameters of the compiled step (:meth:`step_inputs`): guard_geometry's
        from ``visible`` on (see :meth:`_constants`), then :func:`~planner.control.
        command_step.command_constants`; the same tuple object while the parameters are."""
        self._constants()
        return self._consts_flat

    def take_step(
        self,
        geometry: tuple[Any, ...],
        command: tuple[Any, ...],
        out: NDArray[np.float64],
        conic: float,
        rep_scale: float,
    ) -> Command:
        """The controller's state after a compiled step of :meth:`step_inputs`' arguments
        (``geometry`` and ``command`` its two tuples, ``out`` (3, 2) the forces), and the
        step's :class:`Command`: as :meth:`compute_velocity_commands` leaves them."""
        target, field, forces, _ = self._take_geometry(geometry, conic, rep_scale, out)
        return self._take_command(command, target, forces, field)

    def _step_points(
        self,
        pose: Pose2D,
        scan: LaserScan | None,
        obstacle_points: NDArray[np.float64] | None,
        beam_increment: float | None,
        sight_points: NDArray[np.float64] | None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The step's obstacle points (M, 2), their weights (M,) and the line-of-sight
        points (S, 2) (see :meth:`compute_velocity_commands`)."""
        if obstacle_points is None and scan is not None:
            obstacle_points = scan.points_world(pose)
            weights = beam_weights(scan.angle_increment, obstacle_points.shape[0])
        else:
            obstacle_points = _EMPTY_2 if obstacle_points is None else obstacle_points
            inc = beam_increment if beam_increment is not None else 2 * math.pi / 360
            weights = beam_weights(inc, obstacle_points.shape[0])
        sight = obstacle_points if sight_points is None else sight_points
        return obstacle_points, weights, sight

    def _take_command(
        self,
        command: tuple[Any, ...],
        target: NDArray[np.float64],
        forces: Forces,
        field: FieldState | None,
    ) -> Command:
        """The controller's state after :func:`~planner.control.command_step.apf_command`'s
        tuple ``command`` (the force low-pass, the PID, the last command) and the step's
        :class:`Command`."""
        (v, w, code, e, lim, cs, ps, sa, near, has_filt, filt_x, filt_y, integral,
         has_pid_prev, pid_prev) = command  # fmt: skip
        pid = self.pid
        if has_filt:
            self._f_filt = (filt_x, filt_y)
        pid.integral = integral
        if has_pid_prev:
            pid.prev = pid_prev
        twist = Twist2D(v, w)
        self.prev = twist
        return Command(
            twist, forces, target, MODES[code], e, field, SpeedLimit(lim, cs, ps, sa, near)
        )

    def _path_geometry(
        self,
        pose: Pose2D,
        t_now: float,
        obstacle_points: NDArray[np.float64],
        weights: NDArray[np.float64],
        *,
        sight: NDArray[np.float64] | None = None,
        speed: float = 0.0,
        command: tuple[Any, ...] | None = None,
    ) -> tuple[NDArray[np.float64], FieldState, Forces, float, tuple[Any, ...] | None]:
        """:meth:`lookahead_point` (its line of sight against ``sight`` (S, 2), default
        ``obstacle_points``, at forward speed ``speed``, m/s), :meth:`field_state`, the
        forces at the robot and the footprint's clearance to the nearest of
        ``obstacle_points`` (M, 2; m, for the proximity regulation) while following a path,
        in one compiled call (:func:`~planner.control.apf_step.guard_geometry`; the same
        results). With ``command`` (:meth:`_command_state`) the same call goes on to the
        command (:func:`~planner.control.command_step.guard_step`): its
        :func:`~planner.control.command_step.apf_command` tuple is the fifth item (None
        without)."""
        args, conic, rep_scale = self._geometry_args(pose, t_now, obstacle_points, weights,
                                                     sight=sight, speed=speed)  # fmt: skip
        out = np.empty((3, 2))
        result = None
        if command is None:
            geometry = guard_geometry(*args, out)
        else:
            geometry, result = guard_step(*args, out, *command, *self._constants()[1])
        target, field, forces, nearest = self._take_geometry(geometry, conic, rep_scale, out)
        return target, field, forces, nearest, result

    def _geometry_args(
        self,
        pose: Pose2D,
        t_now: float,
        obstacle_points: NDArray[np.float64],
        weights: NDArray[np.float64],
        *,
        sight: NDArray[np.float64] | None,
        speed: float,
    ) -> tuple[tuple[Any, ...], float, float]:
        """:func:`~planner.control.apf_step.guard_geometry`'s arguments before ``out`` (see
        :meth:`_path_geometry`), the conic distance and the repulsion scale of this step."""
        head, arrays, conic, rep_scale = self._geometry_inputs(
            pose, t_now, obstacle_points, weights, sight=sight, speed=speed
        )
        x, y, th, progress, length, dist, window, gx, gy, rep, cone = head
        path, path_s, pts, sight_pts, w, near_min, poly = arrays
        (visible, visible_radius, rho0_lp, rho0_floor, eta, code, alpha_goal, ge_cui_n,
         att_gain, max_force, body_radius, proximity) = self._constants()[0]  # fmt: skip
        args = (
            x, y, th, path, path_s, progress, length, dist, window, visible, visible_radius,
            pts, sight_pts, w, near_min, rho0_lp, rho0_floor, eta, gx, gy, code, alpha_goal,
            ge_cui_n, rep, att_gain, cone, max_force, 2.0, body_radius, poly, proximity,
        )  # fmt: skip
        return args, conic, rep_scale

    def _geometry_inputs(
        self,
        pose: Pose2D,
        t_now: float,
        obstacle_points: NDArray[np.float64],
        weights: NDArray[np.float64],
        *,
        sight: NDArray[np.float64] | None,
        speed: float,
    ) -> tuple[tuple[float, ...], tuple[NDArray[np.float64], ...], float, float]:
        """The step's numbers ``(x, y, th, progress, length, dist, window, gx, gy,
        rep_scale, conic)`` and arrays ``(path, path_s, pts, sight, weights, near_min,
        poly)`` of :func:`~planner.control.apf_step.guard_geometry`, the conic distance and
        the repulsion scale (as given to the field)."""
        lp = self.local
        tr = self.tracker
        goal = self.goal
        assert tr is not None and goal is not None
        escaping = t_now < self.gain_until
        gain = self.lookahead_gain if escaping else 1.0
        rep_scale = self.escape_rep_scale if escaping else 1.0
        dist = self.base_lookahead(speed) * gain
        conic = lp.att_conic_distance * gain
        adaptive = lp.adaptive_rho0 and self.path_clearance is not None
        pts = as_points(obstacle_points)
        head = (
            float(pose.x), float(pose.y), float(pose.theta), tr.progress_s, tr.length,
            float(dist), float(max(1.0, 3.0 * dist)), float(goal[0]), float(goal[1]),
            float(rep_scale), float(conic),
        )  # fmt: skip
        arrays = (
            tr.path,
            tr.s,
            pts,
            pts if sight is None or sight is obstacle_points else as_points(sight),
            np.ascontiguousarray(weights, dtype=np.float64),
            self._near_min_arr if adaptive else _EMPTY_1,
            self._body_poly,
        )
        return head, arrays, conic, rep_scale

    def _take_geometry(
        self,
        geometry: tuple[Any, ...],
        conic: float,
        rep_scale: float,
        out: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], FieldState, Forces, float]:
        """The controller's state after the compiled geometry (the progress, the carrot
        distance, the field, kept while nothing in it changed) and the step's target (2,),
        field, forces (from ``out`` (3, 2)) and nearest-point clearance."""
        lp = self.local
        tr = self.tracker
        goal = self.goal
        assert tr is not None and goal is not None
        s, carrot, tx, ty, rho0, nearest = geometry
        tr.progress_s = float(s)
        self.carrot_distance = carrot
        field = self._field
        if field is not None and self._field_local is not lp:
            # other parameter objects: the field stays only if its parameters are equal
            if not (
                field.att_gain == lp.att_gain
                and field.rep_gain == lp.rep_gain
                and field.goal_factor == lp.goal_factor
                and field.alpha_goal == lp.alpha_goal
                and field.ge_cui_n == lp.ge_cui_n
                and field.max_force == lp.max_force
            ):
                field = None
        self._field_local = lp
        if not (
            field is not None
            and field.goal is goal
            and field.rho0 == rho0
            and field.conic_distance == conic
            and field.rep_scale == rep_scale
        ):
            # the same field as long as nothing in it changed (it is frozen)
            field = self._field = FieldState(
                goal=goal,
                att_gain=lp.att_gain,
                conic_distance=conic,
                rep_gain=lp.rep_gain,
                rho0=rho0,  # lp.rho0 itself unless adaptive_rho0 lowered it
                rep_scale=rep_scale,
                goal_factor=lp.goal_factor,  # type: ignore[arg-type]
                alpha_goal=lp.alpha_goal,
                ge_cui_n=lp.ge_cui_n,
                max_force=lp.max_force,
            )
        return np.array([tx, ty]), field, Forces(out[0], out[1], out[2]), nearest

    def _command_state(
        self, velocity: Twist2D, goal_checker: GoalChecker | None, dt: float
    ) -> tuple[Any, ...]:
        """The controller's state :func:`~planner.control.command_step.apf_command` takes
        (from ``speed`` to ``pid_prev``, in its order): the measured forward speed, the last
        command, the goal's yaw, whether the goal checker has the position, the low-passed
        force, the period and the heading PID."""
        prev = self.prev
        assert prev is not None
        filt = self._f_filt
        pid = self.pid
        goal_yaw = self.goal_yaw
        return (
            float(velocity.v), float(prev.v), float(prev.w),
            goal_yaw is not None, 0.0 if goal_yaw is None else float(goal_yaw),
            goal_checker is not None and goal_checker.xy_reached,
            filt is not None, 0.0 if filt is None else float(filt[0]),
            0.0 if filt is None else float(filt[1]), float(dt),
            float(pid.kp), float(pid.ki), float(pid.kd), float(pid.limit), float(pid.integral),
            pid.prev is not None, 0.0 if pid.prev is None else float(pid.prev),
        )  # fmt: skip

    def _constants(self) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
        """The parameters of the compiled step as its kernels take them (floats, bools):
        :func:`~planner.control.apf_step.guard_geometry`'s from ``visible`` on (those that
        do not change within a step: see :meth:`_path_geometry`) and
        :func:`~planner.control.command_step.command_constants`; built again when the local
        or robot parameters or the regulation options are other objects."""
        lp, robot, o = self.local, self.robot, self.regulation
        key = self._consts_key
        if key[0] is not lp or key[1] is not robot or key[2] is not o:
            geometry = (
                bool(lp.visible_lookahead),
                float(self.body_radius + lp.collision_margin),
                float(lp.rho0),
                float(self._inscribed + 0.02),
                float(lp.rep_gain),
                goal_factor_code(lp.goal_factor),
                float(lp.alpha_goal),
                float(lp.ge_cui_n),
                float(lp.att_gain),
                float(lp.max_force),
                float(self.body_radius),
                bool(o.use_proximity),
            )
            self._consts = (geometry, command_constants(lp, robot, o))
            self._consts_flat = (*self._consts[0], *self._consts[1])
            self._consts_key = (lp, robot, o)
        return self._consts

    def speed_limit(
        self,
        pose: Pose2D,
        target: NDArray[np.float64],
        obstacle_points: NDArray[np.float64],
        d_goal: float,
        *,
        nearest: float | None = None,
    ) -> SpeedLimit:
        """The regulated forward speed limit (m/s) at ``pose``, towards the lookahead point
        ``target`` (2,), with the obstacles ``obstacle_points`` (M, 2) and the goal
        ``d_goal`` metres away (see :mod:`planner.control.regulation`); ``nearest``: the
        footprint's clearance to the nearest point (m) when already known."""
        o = self.regulation
        top = min(self.local.max_speed, self.robot.max_vel_x)
        if not (o.use_curvature or o.use_proximity or o.use_approach):
            return SpeedLimit(top)
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        dx, dy = float(target[0]) - pose.x, float(target[1]) - pose.y
        local_xy = (c * dx + s * dy, -s * dx + c * dy)
        if nearest is None:
            nearest = (
                footprint_clearance(
                    pose, obstacle_points, radius=self.body_radius, polygon=self.body_polygon
                )
                if o.use_proximity
                else math.inf
            )
        tr = self.tracker
        remaining = (
            d_goal if tr is None or not self.local.follow_path else tr.length - tr.progress_s
        )
        return regulated_speed_limit(
            top,
            lookahead_xy=local_xy,
            nearest=nearest,
            remaining=max(remaining, d_goal),
            d_goal=d_goal,
            options=o,
        )

    def effective_rho0(self) -> float:
        """``rho0``, or the planned clearance at the progress point when that is smaller
        (``adaptive_rho0``; never below the footprint's inscribed radius plus 2 cm)."""
        lp = self.local
        if not lp.adaptive_rho0 or self.tracker is None or self.path_clearance is None:
            return lp.rho0
        tr = self.tracker
        near = self._near_min_arr
        k = min(max(bisect.bisect_right(tr.s_list, tr.progress_s) - 1, 0), near.shape[0] - 1)
        return min(lp.rho0, max(float(near[k]), self._inscribed + 0.02))

"""The APF local controller ("the guard"): forces -> (v, w) for a differential drive.

``ApfController.compute_velocity_commands`` (nav2_core::Controller shape) does, per step:

1. lookahead: the point ``lookahead`` metres along the A* path past the robot's progress
   index (the index only moves forward; fix 1). With ``follow_path`` off it attracts straight
   to the goal: pure APF;
2. forces: conic-quadratic attraction to that point, Khatib repulsion from every laser point
   within ``rho0`` (world frame), scaled near the goal by the GNRON factor (fix 2), clipped;
3. command: heading error of the total force, rotate in place above
   ``rotate_in_place_angle``, else ``v = max_speed cos(e)`` scaled by the force; ``w`` from a
   heading PID with anti-windup (fix 4; off = bang-bang steering);
4. a first-order low-pass on ``(v, w)`` (fix 4);
5. inside ``final_approach_radius`` of the goal: a direct servo onto the goal (fix 2).

Goal and progress checkers follow Nav2's SimpleGoalChecker / SimpleProgressChecker; the
stuck detector (slow and without progress for ``stuck_time``) asks the simulator to replan.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import NDArray

from planner.config.params import LocalPlannerParams, RobotParams
from planner.control.apf import (
    attractive_force,
    beam_weights,
    clip_norm,
    repulsive_force,
    repulsive_force_at,
)
from planner.types import LaserScan, Pose2D, Twist2D, wrap_angle


@dataclass(frozen=True)
class Forces:
    """Force components at the robot (world frame, (2,) each)."""

    attractive: NDArray[np.float64]
    repulsive: NDArray[np.float64]
    total: NDArray[np.float64]


@dataclass(frozen=True)
class Command:
    """One control output: the twist, the forces behind it and what the controller did."""

    twist: Twist2D
    forces: Forces
    lookahead_point: NDArray[np.float64]
    mode: str  # "apf", "rotate", "final_approach", "align_yaw", "idle"
    heading_error: float


@nb.njit(cache=True)
def _project_progress(
    path: NDArray[np.float64],
    s: NDArray[np.float64],
    progress: float,
    window: float,
    x: float,
    y: float,
) -> float:
    """Arc length of the nearest point to (x, y) on the path within [progress, progress +
    window], or ``progress`` if no segment lies there."""
    best_d = math.inf
    best_s = progress
    for k in range(path.shape[0] - 1):
        if s[k + 1] < progress - 1e-9:
            continue
        if s[k] > progress + window:
            break
        ax = path[k, 0]
        ay = path[k, 1]
        bx = path[k + 1, 0] - ax
        by = path[k + 1, 1] - ay
        l2 = max(bx * bx + by * by, 1e-18)
        t = min(max(((x - ax) * bx + (y - ay) * by) / l2, 0.0), 1.0)
        sp = s[k] + t * math.sqrt(l2)
        if sp < progress - 1e-9 or sp > progress + window:
            # Clamp onto the allowed interval of this segment.
            sp = min(max(sp, progress), progress + window)
            seg = s[k + 1] - s[k]
            t = 0.0 if seg <= 0 else min(max((sp - s[k]) / seg, 0.0), 1.0)
        dx = x - (ax + t * bx)
        dy = y - (ay + t * by)
        d = dx * dx + dy * dy
        if d < best_d:
            best_d = d
            best_s = s[k] + t * (s[k + 1] - s[k])
    return max(progress, best_s)


@nb.njit(cache=True)
def _point_at(path: NDArray[np.float64], s: NDArray[np.float64], at: float) -> tuple[float, float]:
    n = s.shape[0]
    at = min(max(at, 0.0), s[n - 1])
    k = min(max(np.searchsorted(s, at, side="right") - 1, 0), n - 2)
    seg = s[k + 1] - s[k]
    t = 0.0 if seg <= 0 else (at - s[k]) / seg
    return (
        path[k, 0] + t * (path[k + 1, 0] - path[k, 0]),
        path[k, 1] + t * (path[k + 1, 1] - path[k, 1]),
    )


@nb.njit(cache=True)
def _slice_path(
    path: NDArray[np.float64], s: NDArray[np.float64], s0: float, s1: float
) -> NDArray[np.float64]:
    """The path between arc lengths s0 and s1 as a polyline (K, 2)."""
    n = s.shape[0]
    out = np.empty((n + 2, 2), dtype=np.float64)
    x, y = _point_at(path, s, s0)
    out[0, 0] = x
    out[0, 1] = y
    m = 1
    for k in range(n):
        if s0 < s[k] < s1:
            out[m, 0] = path[k, 0]
            out[m, 1] = path[k, 1]
            m += 1
    x, y = _point_at(path, s, s1)
    out[m, 0] = x
    out[m, 1] = y
    return out[: m + 1].copy()


class PathTracker:
    """Progress along a path and the lookahead point; the progress only moves forward."""

    def __init__(self, path: NDArray[np.float64]) -> None:
        p = np.ascontiguousarray(path, dtype=np.float64).reshape(-1, 2)
        if p.shape[0] == 0:
            raise ValueError("path must have at least one point")
        if p.shape[0] == 1:
            p = np.vstack([p, p])
        self.path = p
        seg = np.hypot(*np.diff(p, axis=0).T)
        self.s = np.concatenate([[0.0], np.cumsum(seg)])  # arc length at each vertex
        self.s_list = self.s.tolist()
        self.length = float(self.s[-1])
        self.progress_s = 0.0

    def update(self, xy: NDArray[np.float64] | tuple[float, float], *, window: float) -> float:
        """Project ``xy`` on the path within ``window`` metres ahead of the progress; returns
        the new progress (arc length, never decreasing)."""
        self.progress_s = float(
            _project_progress(
                self.path, self.s, self.progress_s, window, float(xy[0]), float(xy[1])
            )
        )
        return self.progress_s

    def point_at(self, s: float) -> NDArray[np.float64]:
        """Point at arc length ``s`` (clamped to the path), (2,)."""
        x, y = _point_at(self.path, self.s, float(s))
        return np.array([x, y])

    def remaining(self, horizon: float) -> NDArray[np.float64]:
        """The path from the progress point up to ``horizon`` metres ahead (K, 2)."""
        s0 = self.progress_s
        out: NDArray[np.float64] = _slice_path(
            self.path, self.s, s0, min(self.length, s0 + horizon)
        )
        return out


class HeadingPid:
    """PID on the wrapped heading error, with output clamp and anti-windup."""

    def __init__(self, kp: float, ki: float, kd: float, limit: float) -> None:
        self.kp, self.ki, self.kd, self.limit = kp, ki, kd, limit
        self.integral = 0.0
        self.prev: float | None = None

    def reset(self) -> None:
        self.integral = 0.0
        self.prev = None

    def __call__(self, e: float, dt: float) -> float:
        de = 0.0 if self.prev is None or dt <= 0 else wrap_angle(e - self.prev) / dt
        self.prev = e
        out = self.kp * e + self.ki * self.integral + self.kd * de
        if abs(out) < self.limit:  # anti-windup: integrate only while not saturated
            self.integral += e * dt
        return float(min(max(out, -self.limit), self.limit))


class GoalChecker:
    """Nav2 SimpleGoalChecker (stateful): xy within tolerance, then yaw if the goal has one."""

    def __init__(self, xy_goal_tolerance: float, yaw_goal_tolerance: float) -> None:
        self.xy_tol = xy_goal_tolerance
        self.yaw_tol = yaw_goal_tolerance
        self.xy_reached = False

    def reset(self) -> None:
        self.xy_reached = False

    def is_goal_reached(
        self, pose: Pose2D, goal: NDArray[np.float64], goal_yaw: float | None
    ) -> bool:
        if not self.xy_reached:
            if math.hypot(goal[0] - pose.x, goal[1] - pose.y) > self.xy_tol:
                return False
            self.xy_reached = True
        if goal_yaw is None:
            return True
        return abs(wrap_angle(goal_yaw - pose.theta)) <= self.yaw_tol


class ProgressChecker:
    """Nav2 SimpleProgressChecker: fail if the robot stays within ``radius`` for ``allowance``."""

    def __init__(self, required_movement_radius: float, movement_time_allowance: float) -> None:
        self.radius = required_movement_radius
        self.allowance = movement_time_allowance
        self.anchor: tuple[float, float, float] | None = None

    def reset(self) -> None:
        self.anchor = None

    def check(self, pose: Pose2D, t: float) -> bool:
        """True while progress is fine."""
        if (
            self.anchor is None
            or math.hypot(pose.x - self.anchor[0], pose.y - self.anchor[1]) > self.radius
        ):
            self.anchor = (pose.x, pose.y, t)
            return True
        return t - self.anchor[2] <= self.allowance


class StuckDetector:
    """Stuck = mean speed below ``stuck_speed`` and less than ``stuck_progress`` metres moved
    over the last ``stuck_time`` seconds (fix 1). Resets after each detection."""

    def __init__(self, stuck_speed: float, stuck_time: float, stuck_progress: float) -> None:
        self.speed = stuck_speed
        self.window = stuck_time
        self.progress = stuck_progress
        self.hist: deque[tuple[float, float, float, float]] = deque()
        self._speed_sum = 0.0

    def reset(self) -> None:
        self.hist.clear()
        self._speed_sum = 0.0

    def update(self, t: float, pose: Pose2D, v: float) -> bool:
        self.hist.append((t, pose.x, pose.y, abs(v)))
        self._speed_sum += abs(v)
        while self.hist and t - self.hist[0][0] > self.window + 1e-9:
            self._speed_sum -= self.hist.popleft()[3]
        if t - self.hist[0][0] < self.window - 1e-9:
            return False
        moved = math.hypot(pose.x - self.hist[0][1], pose.y - self.hist[0][2])
        mean_v = self._speed_sum / len(self.hist)
        if mean_v < self.speed and moved < self.progress:
            self.reset()
            return True
        return False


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
        self.pid = HeadingPid(
            local.heading_kp, local.heading_ki, local.heading_kd, robot.max_vel_theta
        )
        self.tracker: PathTracker | None = None
        self.path_clearance: NDArray[np.float64] | None = None
        self._near_min: list[float] = []
        self.goal: NDArray[np.float64] | None = None
        self.goal_yaw: float | None = None
        self.prev = Twist2D()
        self._f_filt: NDArray[np.float64] | None = None
        self._gain_now = 1.0  # escape boost in force this step (lookahead and conic pull)
        self._rep_scale_now = 1.0
        self.escape_rep_scale = 1.0
        self.lookahead_gain = 1.0
        self.gain_until = -math.inf

    def set_params(self, local: LocalPlannerParams, robot: RobotParams) -> None:
        """Apply new parameters from the next step on (filter and PID state are kept)."""
        self.local = local
        self.robot = robot
        self.pid.kp, self.pid.ki, self.pid.kd = local.heading_kp, local.heading_ki, local.heading_kd
        self.pid.limit = robot.max_vel_theta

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
            # Smallest clearance within two vertices of each vertex, as a list for fast lookup.
            c = np.pad(self.path_clearance, 2, mode="edge")
            win = np.lib.stride_tricks.sliding_window_view(c, 5)
            self._near_min = [float(v) for v in win.min(axis=1)]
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
        self.prev = Twist2D()
        self._f_filt = None
        self.tracker = None
        self.lookahead_gain = 1.0
        self.gain_until = -math.inf

    def boost_lookahead(
        self, t_now: float, duration: float, gain: float, rep_scale: float = 1.0
    ) -> None:
        """Escape aid after a stuck event: for ``duration`` seconds look ``gain`` times further
        along the path (and pull as much harder), with the repulsion scaled by ``rep_scale``
        so the path planned on the inflated costmap leads the robot out."""
        self.lookahead_gain = gain
        self.escape_rep_scale = rep_scale
        self.gain_until = t_now + duration

    def lookahead_point(self, pose: Pose2D, t_now: float = 0.0) -> NDArray[np.float64]:
        """The attraction target for the current pose."""
        assert self.goal is not None
        lp = self.local
        if not lp.follow_path or self.tracker is None:
            return self.goal
        escaping = t_now < self.gain_until
        gain = self.lookahead_gain if escaping else 1.0
        self._gain_now = gain
        self._rep_scale_now = self.escape_rep_scale if escaping else 1.0
        s = self.tracker.update((pose.x, pose.y), window=max(1.0, 3.0 * lp.lookahead * gain))
        return self.tracker.point_at(s + lp.lookahead * gain)

    def forces_at(
        self,
        xy: NDArray[np.float64],
        target: NDArray[np.float64],
        obstacles: NDArray[np.float64],
        weights: NDArray[np.float64],
    ) -> Forces:
        """Force components at position(s) ``xy`` (..., 2) for a target and obstacle points,
        exactly as the controller applies them this step (effective rho0, escape boosts); the
        studio draws force fields with it."""
        lp = self.local
        att = attractive_force(
            xy, target, k_att=lp.att_gain, conic_distance=lp.att_conic_distance * self._gain_now
        )
        rep = self._repulsion(xy, obstacles, weights)
        total = clip_norm(att + rep, lp.max_force)
        return Forces(np.asarray(att), np.asarray(rep), np.asarray(total))

    def compute_velocity_commands(
        self,
        pose: Pose2D,
        velocity: Twist2D,
        scan: LaserScan | None,
        *,
        dt: float,
        t_now: float = 0.0,
        goal_reached_xy: bool = False,
        obstacle_points: NDArray[np.float64] | None = None,
        beam_increment: float | None = None,
    ) -> Command:
        """One control step.

        Args:
            pose, velocity: the robot's state (metres, radians, m/s, rad/s).
            scan: the latest laser scan (None: no repulsion).
            dt: control period, s.
            t_now: simulated time, s (for the escape lookahead boost).
            goal_reached_xy: the goal checker's position test passed (then align the yaw).
            obstacle_points: (M, 2) world obstacle points that replace the scan's hits
                (the simulator passes the hits it already computed).
            beam_increment: angular spacing of ``obstacle_points`` (rad), for the weights.
        """
        lp = self.local
        if self.goal is None:
            z = np.zeros(2)
            return Command(Twist2D(), Forces(z, z, z), np.array([pose.x, pose.y]), "idle", 0.0)
        xy = np.array([pose.x, pose.y])
        d_goal = math.hypot(self.goal[0] - pose.x, self.goal[1] - pose.y)
        if obstacle_points is None and scan is not None:
            obstacle_points = scan.points_world(pose)
            weights = beam_weights(scan.angle_increment, obstacle_points.shape[0])
        else:
            obstacle_points = np.zeros((0, 2)) if obstacle_points is None else obstacle_points
            inc = beam_increment if beam_increment is not None else 2 * math.pi / 360
            weights = beam_weights(inc, obstacle_points.shape[0])
        target = self.lookahead_point(pose, t_now)
        forces = self._forces_here(xy, target, obstacle_points, weights)
        max_vel_x = min(lp.max_speed, self.robot.max_vel_x)
        mode = "apf"
        if goal_reached_xy and self.goal_yaw is not None:
            e = float(wrap_angle(self.goal_yaw - pose.theta))
            v_t, w_t, mode = 0.0, self._steer(e, dt), "align_yaw"
        elif lp.final_approach_radius > 0 and d_goal <= lp.final_approach_radius:
            mode = "final_approach"
            heading = math.atan2(self.goal[1] - pose.y, self.goal[0] - pose.x)
            e = float(wrap_angle(heading - pose.theta))
            w_t = self._steer(e, dt)
            v_t = (
                0.0
                if abs(e) > lp.rotate_in_place_angle
                else min(max_vel_x, 1.0 * d_goal) * math.cos(e)
            )
        else:
            f = forces.total
            if lp.use_lowpass:
                # Fix 4 also filters the force the heading follows: near obstacles the Khatib
                # field changes steeply with position and laser noise, and an unfiltered
                # heading target flips from side to side.
                if self._f_filt is None:
                    self._f_filt = f.copy()
                else:
                    self._f_filt = lp.alpha * f + (1.0 - lp.alpha) * self._f_filt
                f = self._f_filt
            fn = float(np.hypot(f[0], f[1]))
            if fn < 1e-9:
                e, v_t, w_t = 0.0, 0.0, 0.0
            else:
                e = float(wrap_angle(math.atan2(f[1], f[0]) - pose.theta))
                w_t = self._steer(e, dt)
                if abs(e) > lp.rotate_in_place_angle:
                    v_t, mode = 0.0, "rotate"
                else:
                    nominal = max(lp.att_gain * lp.lookahead, 1e-6)
                    v_t = max_vel_x * max(0.0, math.cos(e)) * min(1.0, fn / nominal)
        if lp.use_lowpass:
            a = lp.alpha
            v_out = a * v_t + (1.0 - a) * self.prev.v
            w_out = a * w_t + (1.0 - a) * self.prev.w
        else:
            v_out, w_out = v_t, w_t
        twist = Twist2D(float(v_out), float(w_out))
        self.prev = twist
        return Command(twist, forces, target, mode, e)

    def effective_rho0(self) -> float:
        """``rho0``, or the planned clearance at the progress point when that is smaller
        (``adaptive_rho0``; never below the robot radius plus 2 cm)."""
        lp = self.local
        if not lp.adaptive_rho0 or self.tracker is None or self.path_clearance is None:
            return lp.rho0
        tr = self.tracker
        k = min(max(bisect.bisect_right(tr.s_list, tr.progress_s) - 1, 0), len(self._near_min) - 1)
        return min(lp.rho0, max(self._near_min[k], self.robot.robot_radius + 0.02))

    def _repulsion(
        self, xy: NDArray[np.float64], obstacles: NDArray[np.float64], weights: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Repulsion at ``xy`` ((2,) compiled, or (..., 2) vectorised) as applied this step:
        effective rho0, GNRON goal factor, escape damping."""
        lp = self.local
        fn = repulsive_force_at if np.shape(xy) == (2,) else repulsive_force
        rep = fn(
            xy,
            obstacles,
            eta=lp.rep_gain,
            rho0=self.effective_rho0(),
            weights=weights,
            goal=self.goal,
            goal_factor=lp.goal_factor,  # type: ignore[arg-type]
            alpha_goal=lp.alpha_goal,
            ge_cui_n=lp.ge_cui_n,
        )
        return np.asarray(rep * self._rep_scale_now)

    def _forces_here(
        self,
        xy: NDArray[np.float64],
        target: NDArray[np.float64],
        obstacles: NDArray[np.float64],
        weights: NDArray[np.float64],
    ) -> Forces:
        """:meth:`forces_at` for the robot's own position, in scalar arithmetic (hot path)."""
        lp = self.local
        dx = float(target[0] - xy[0])
        dy = float(target[1] - xy[1])
        dist = math.hypot(dx, dy)
        conic = lp.att_conic_distance * self._gain_now
        k = lp.att_gain * (conic / dist if dist > conic else 1.0)
        att = np.array([k * dx, k * dy])
        rep = self._repulsion(xy, obstacles, weights)
        tot = att + rep
        n = math.hypot(tot[0], tot[1])
        if n > lp.max_force:
            tot = tot * (lp.max_force / n)
        return Forces(att, rep, tot)

    def _steer(self, e: float, dt: float) -> float:
        lim = self.robot.max_vel_theta
        if self.local.use_pid:
            return self.pid(e, dt)
        # Without the PID: bang-bang steering at full rate, the naive zig-zag maker.
        if abs(e) < 1e-3:
            return 0.0
        return math.copysign(lim, e)

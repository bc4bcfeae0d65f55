"""The controller's command from its forces in one compiled call (steps 3-6 of
:mod:`planner.control.controller`).

Given the step's geometry (the lookahead target, the total force, the nearest obstacle's
clearance), :func:`apf_command` computes the regulated speed limit
(:func:`~planner.control.regulation.regulate`), picks the mode (align the goal's yaw, final
approach, rotate in place or APF), low-passes the force the heading follows, steers with
the heading PID (:func:`~planner.control.pid.pid_step`) or bang-bang, and low-passes the
command: the arithmetic of the Python steps it replaced, operation for operation (Python's
``min`` / ``max`` and ``wrap_angle`` as :mod:`planner.control.pymath`'s, CPython's
``math.hypot`` as ``py_hypot``; the force norm is the C library's ``hypot``, as numpy's).
``tests/planner/test_command_step.py`` checks it bit for bit against that plain Python.
"""

from __future__ import annotations

import math
from typing import Any

from planner.config.params import LocalPlannerParams, RobotParams
from planner.control.apf_step import guard_geometry
from planner.control.pid import pid_step
from planner.control.pymath import py_hypot, py_max, py_min, py_wrap_angle
from planner.control.regulation import RegulationOptions, regulate
from planner.kernels import njit

#: :func:`apf_command`'s mode codes, and their names in ``Command.mode``
MODE_APF, MODE_ROTATE, MODE_FINAL_APPROACH, MODE_ALIGN_YAW = 0, 1, 2, 3
MODES = ("apf", "rotate", "final_approach", "align_yaw")


def command_constants(
    local: LocalPlannerParams, robot: RobotParams, regulation: RegulationOptions
) -> tuple[Any, ...]:
    """The parameters :func:`apf_command` takes after the step's state, in its order (as
    the float and bool types it is compiled for)."""
    lp = local
    return (
        float(lp.final_approach_radius),
        bool(lp.use_lowpass),
        float(lp.alpha),
        float(lp.rotate_in_place_angle),
        float(lp.max_speed),
        float(robot.max_vel_x),
        float(robot.max_vel_theta),
        float(lp.lookahead),
        bool(lp.use_velocity_scaled_lookahead_dist),
        float(lp.lookahead_time),
        float(lp.min_lookahead_dist),
        float(lp.max_lookahead_dist),
        float(lp.att_conic_distance),
        float(lp.att_gain),
        bool(lp.use_pid),
        *regulation.kernel_args(),
    )


@njit(cache=True)
def apf_command(
    x,
    y,
    th,
    gx,
    gy,
    force_x,
    force_y,
    tx,
    ty,
    nearest,
    remaining,
    speed,
    prev_v,
    prev_w,
    has_goal_yaw,
    goal_yaw,
    xy_reached,
    has_filt,
    filt_x,
    filt_y,
    dt,
    kp,
    ki,
    kd,
    pid_limit,
    integral,
    has_pid_prev,
    pid_prev,
    final_approach_radius,
    use_lowpass,
    alpha,
    rotate_angle,
    max_speed,
    max_vel_x_robot,
    max_vel_theta,
    lookahead,
    scaled_lookahead,
    lookahead_time,
    min_lookahead,
    max_lookahead,
    conic_distance,
    att_gain,
    use_pid,
    use_curvature,
    min_radius,
    min_speed,
    use_proximity,
    cost_scaling_dist,
    cost_scaling_gain,
    use_approach,
    approach_dist,
    min_approach_speed,
):
    """One command of the controller (see the module doc).

    Args:
        x, y, th: the robot's pose (m, m, rad); ``gx, gy`` the goal (m).
        force_x, force_y: the total force at the robot; ``tx, ty`` the target (m).
        nearest: the footprint's clearance to the nearest obstacle point (m; inf: none).
        remaining: the path length left (m) when following a path; NaN when not (the
            distance to the goal counts).

        The controller's state, in the order of ``ApfController._command_state``:

        speed: the measured forward speed (m/s).
        prev_v, prev_w: the last command (m/s, rad/s), where the low-pass goes on from.
        has_goal_yaw, goal_yaw: the goal's yaw (rad), if it has one.
        xy_reached: the goal checker has the position (then the yaw is aligned).
        has_filt, filt_x, filt_y: the low-passed force so far (``has_filt`` False: none).
        dt: the control period (s).
        kp, ki, kd, pid_limit, integral, has_pid_prev, pid_prev: the heading PID and its
            state (see :func:`~planner.control.pid.pid_step`).

        The parameters, in the order of :func:`command_constants`:

        final_approach_radius: m (0: no final approach).
        use_lowpass, alpha: the low-pass of the force and the command.
        rotate_angle: heading error above which the robot turns in place (rad).
        max_speed, max_vel_x_robot, max_vel_theta: the command's and the robot's limits.
        lookahead, scaled_lookahead, lookahead_time, min_lookahead, max_lookahead,
            conic_distance, att_gain: the nominal pull's parameters (m, s, -).
        use_pid: the heading PID (else bang-bang steering at ``max_vel_theta``).
        use_curvature ... min_approach_speed: the regulation options
            (:class:`~planner.control.regulation.RegulationOptions`' fields in order).

    Returns:
        ``(v, w, mode, heading_error, limit, curvature_scale, proximity_scale,
        approach_scale, nearest, has_filt, filt_x, filt_y, integral, has_pid_prev,
        pid_prev)``: the command (m/s, rad/s), a code of :data:`MODES`, the heading error
        (rad), the speed limit and its parts (``nearest`` inf when no regulation is on),
        and the new low-pass and PID state.
    """
    d_goal = py_hypot(gx - x, gy - y)
    # ---- the regulated speed limit (ApfController.speed_limit)
    top = py_min(max_speed, max_vel_x_robot)
    cs = 1.0
    ps = 1.0
    sa = 1.0
    if not (use_curvature or use_proximity or use_approach):
        limit = top
        nearest = math.inf
    else:
        c = math.cos(th)
        s = math.sin(th)
        dx = tx - x
        dy = ty - y
        rem = d_goal if math.isnan(remaining) else remaining
        limit, cs, ps, sa = regulate(
            top, c * dx + s * dy, -s * dx + c * dy, nearest, py_max(rem, d_goal), d_goal,
            use_curvature, min_radius, min_speed, use_proximity, cost_scaling_dist,
            cost_scaling_gain, use_approach, approach_dist, min_approach_speed,
        )  # fmt: skip
    # ---- the mode and the target command
    max_vel_x = py_min(max_speed, max_vel_x_robot)
    mode = MODE_APF
    steer = False
    e = 0.0
    v_t = 0.0
    fn = 0.0
    if xy_reached and has_goal_yaw:
        e = py_wrap_angle(goal_yaw - th)
        steer = True
        mode = MODE_ALIGN_YAW
    elif final_approach_radius > 0 and d_goal <= final_approach_radius:
        mode = MODE_FINAL_APPROACH
        e = py_wrap_angle(math.atan2(gy - y, gx - x) - th)
        steer = True
    else:
        fx = force_x
        fy = force_y
        if use_lowpass:
            if has_filt:
                fx = alpha * fx + (1.0 - alpha) * filt_x
                fy = alpha * fy + (1.0 - alpha) * filt_y
            has_filt = True
            filt_x = fx
            filt_y = fy
        fn = math.hypot(fx, fy)
        if not fn < 1e-9:
            e = py_wrap_angle(math.atan2(fy, fx) - th)
            steer = True
    w_t = 0.0
    if steer:
        if use_pid:
            w_t, integral = pid_step(kp, ki, kd, pid_limit, integral, has_pid_prev, pid_prev, e, dt)
            has_pid_prev = True
            pid_prev = e
        elif abs(e) < 1e-3:
            w_t = 0.0
        else:
            w_t = math.copysign(max_vel_theta, e)
        if mode == MODE_FINAL_APPROACH:
            v_t = 0.0 if abs(e) > rotate_angle else py_min(max_vel_x, 1.0 * d_goal) * math.cos(e)
            v_t = py_min(v_t, limit)
        elif mode == MODE_APF:
            if abs(e) > rotate_angle:
                mode = MODE_ROTATE
            else:
                la = lookahead
                if scaled_lookahead:
                    lo = min_lookahead
                    base = py_min(
                        py_max(abs(speed) * lookahead_time, lo), py_max(max_lookahead, lo)
                    )
                    la = py_min(base, conic_distance)
                nominal = py_max(att_gain * la, 1e-6)
                v_t = max_vel_x * py_max(0.0, math.cos(e)) * py_min(1.0, fn / nominal)
                v_t = py_min(v_t, limit)
    if use_lowpass:
        v_out = alpha * v_t + (1.0 - alpha) * prev_v
        w_out = alpha * w_t + (1.0 - alpha) * prev_w
    else:
        v_out = v_t
        w_out = w_t
    return (
        v_out, w_out, mode, e, limit, cs, ps, sa, nearest, has_filt, filt_x, filt_y,
        integral, has_pid_prev, pid_prev,
    )  # fmt: skip


@njit(cache=True)
def guard_step(
    x,
    y,
    th,
    path,
    path_s,
    progress,
    length,
    dist,
    window,
    visible,
    visible_radius,
    pts,
    sight,
    weights,
    near_min,
    rho0,
    rho0_floor,
    eta,
    gx,
    gy,
    goal_code,
    alpha_goal,
    ge_cui_n,
    rep_scale,
    field_att_gain,
    conic,
    max_force,
    two,
    body_radius,
    poly,
    proximity,
    out,
    speed,
    prev_v,
    prev_w,
    has_goal_yaw,
    goal_yaw,
    xy_reached,
    has_filt,
    filt_x,
    filt_y,
    dt,
    kp,
    ki,
    kd,
    pid_limit,
    integral,
    has_pid_prev,
    pid_prev,
    final_approach_radius,
    use_lowpass,
    alpha,
    rotate_angle,
    max_speed,
    max_vel_x_robot,
    max_vel_theta,
    lookahead,
    scaled_lookahead,
    lookahead_time,
    min_lookahead,
    max_lookahead,
    conic_distance,
    att_gain,
    use_pid,
    use_curvature,
    min_radius,
    min_speed,
    use_proximity,
    cost_scaling_dist,
    cost_scaling_gain,
    use_approach,
    approach_dist,
    min_approach_speed,
):
    """The whole step of the path-following controller in one call:
    :func:`~planner.control.apf_step.guard_geometry` (its arguments first, in its order;
    ``field_att_gain`` is its ``att_gain``), then :func:`apf_command` on its target, total
    force and nearest-point clearance, with the path length left past the new progress
    (the controller's state and parameters after, in :func:`apf_command`'s order).

    Returns:
        ``(geometry, command)``: :func:`~planner.control.apf_step.guard_geometry`'s tuple
        and :func:`apf_command`'s (``out`` is filled with the forces).
    """
    s, carrot, tx, ty, r0, nearest = guard_geometry(
        x, y, th, path, path_s, progress, length, dist, window, visible, visible_radius, pts, sight,
        weights, near_min, rho0, rho0_floor, eta, gx, gy, goal_code, alpha_goal, ge_cui_n,
        rep_scale, field_att_gain, conic, max_force, two, body_radius, poly, proximity, out,
    )  # fmt: skip
    command = apf_command(
        x, y, th, gx, gy, out[2, 0], out[2, 1], tx, ty, nearest, length - s, speed, prev_v,
        prev_w, has_goal_yaw, goal_yaw, xy_reached, has_filt, filt_x, filt_y, dt, kp, ki, kd,
        pid_limit, integral, has_pid_prev, pid_prev, final_approach_radius, use_lowpass, alpha,
        rotate_angle, max_speed, max_vel_x_robot, max_vel_theta, lookahead, scaled_lookahead,
        lookahead_time, min_lookahead, max_lookahead, conic_distance, att_gain, use_pid,
        use_curvature, min_radius, min_speed, use_proximity, cost_scaling_dist, cost_scaling_gain,
        use_approach, approach_dist, min_approach_speed,
    )  # fmt: skip
    return (s, carrot, tx, ty, r0, nearest), command

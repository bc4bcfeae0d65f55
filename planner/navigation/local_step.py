"""The local navigator's control step in one compiled call, while it follows a path.

:meth:`~planner.navigation.local_navigator.LocalNavigator.compute` does, per step: the
controller's step (:func:`~planner.control.command_step.guard_step`: lookahead, forces,
regulated command), the robot's velocity and acceleration limits on that command
(:func:`~planner.control.kinematics.limit_twist`), the collision predictor's decision on the
limited command (:func:`~planner.control.collision._predict`, its rollouts following the
path from the new progress with the new lookahead), and the limits again on the twist the
predictor sends instead. :func:`local_step` does the four in one call, the same kernels in
the same order on the same numbers, so its results are bit for bit those of the four calls
(``tests/planner/navigation/test_local_step.py``); the navigator takes this path whenever it
follows a path with the predictor on.
"""

from __future__ import annotations

import numpy as np

from planner.control.collision import _predict
from planner.control.command_step import guard_step
from planner.control.kinematics import limit_twist
from planner.control.pymath import py_max
from planner.kernels import njit

#: what the predictor code of :func:`local_step` is when the command went through unchanged
FREE = 0

#: the names of :func:`local_step`'s ``state`` (one float64 each; a bool is 1.0 or 0.0):
#: guard_geometry's numbers, apf_command's controller state (from ``speed``, the measured
#: forward speed, to ``pid_prev``), the measured turn rate and the placement of the
#: predictor's map
STATE = (
    "x", "y", "th", "progress", "length", "dist", "window", "gx", "gy", "rep_scale", "conic",
    "speed", "prev_v", "prev_w", "has_goal_yaw", "goal_yaw", "xy_reached", "has_filt",
    "filt_x", "filt_y", "dt", "kp", "ki", "kd", "pid_limit", "integral", "has_pid_prev",
    "pid_prev", "meas_w", "map_ox", "map_oy", "map_res",
)  # fmt: skip

#: the names of :func:`local_step`'s ``consts``: guard_geometry's parameters, apf_command's
#: (:func:`~planner.control.command_step.command_constants`), the robot's limits and the
#: predictor's (its map disc radius ``circ``; whether its rollouts follow the path, with the
#: heading gain, rotate-in-place angle and turn-rate limit they follow it with)
CONSTS = (
    "visible", "visible_radius", "rho0", "rho0_floor", "eta", "goal_code", "alpha_goal",
    "ge_cui_n", "field_att_gain", "max_force", "body_radius", "proximity",
    "final_approach_radius", "use_lowpass", "alpha", "rotate_angle", "max_speed",
    "max_vel_x_robot", "max_vel_theta", "lookahead", "scaled_lookahead", "lookahead_time",
    "min_lookahead", "max_lookahead", "conic_distance", "att_gain", "use_pid",
    "use_curvature", "min_radius", "min_speed", "use_proximity", "cost_scaling_dist",
    "cost_scaling_gain", "use_approach", "approach_dist", "min_approach_speed",
    "v_lo", "v_hi", "w_hi", "acc_x", "decel_x", "acc_theta",
    "p_step", "n_steps", "horizon", "p_radius", "p_circ", "stop_margin", "slow_margin",
    "slow_ratio", "v_min", "v_max", "w_max", "follow", "f_kp", "f_rotate", "f_w",
)  # fmt: skip


@njit(cache=True)
def local_step(
    state,
    consts,
    path,
    path_s,
    pts,
    sight,
    weights,
    near_min,
    poly,
    p_pts,
    p_poly,
    p_dist,
    movers,
    scratch,
    best,
):
    """Guard step, limits, prediction and limits, in one call.

    Args:
        state: (32,) float64, the step's numbers, named by :data:`STATE`.
        consts: (57,) float64, the parameters, named by :data:`CONSTS`.
        path, path_s, pts, sight, weights, near_min, poly: the arrays of
            :func:`~planner.control.apf_step.guard_geometry`.
        p_pts, p_poly, p_dist, movers, scratch, best: the predictor's
            (:func:`~planner.control.collision._predict`'s ``pts``, ``poly``, ``dist``,
            ``movers``, ``scratch``, ``best``).

    Returns:
        ``(geometry, command, limited, prediction, sent, forces, trail)``:
        :func:`~planner.control.command_step.guard_step`'s two tuples; the command after the
        limits ``(v, w)``; the predictor's ``(code, v, w, scale, t_contact)``; the twist to
        send ``(v, w)`` (the limited command when the code is :data:`FREE`, else the
        predictor's twist after the limits); the (3, 2) forces and the (n_steps + 1, 3)
        rollout of the sent command.
    """
    st = state
    c = consts
    x = st[0]
    y = st[1]
    th = st[2]
    speed = st[11]
    meas_w = st[28]
    dt = st[20]
    out = np.empty((3, 2))
    geometry, command = guard_step(
        x, y, th, path, path_s, st[3], st[4], st[5], st[6], c[0] != 0.0, c[1], pts, sight,
        weights, near_min, c[2], c[3], c[4], st[7], st[8], int(c[5]), c[6], c[7], st[9], c[8],
        st[10], c[9], 2.0, c[10], poly, c[11] != 0.0, out,
        speed, st[12], st[13], st[14] != 0.0, st[15], st[16] != 0.0, st[17] != 0.0, st[18],
        st[19], dt, st[21], st[22], st[23], st[24], st[25], st[26] != 0.0, st[27],
        c[12], c[13] != 0.0, c[14], c[15], c[16], c[17], c[18], c[19], c[20] != 0.0, c[21],
        c[22], c[23], c[24], c[25], c[26] != 0.0, c[27] != 0.0, c[28], c[29], c[30] != 0.0,
        c[31], c[32], c[33] != 0.0, c[34], c[35],
    )  # fmt: skip
    v_lo = c[36]
    v_hi = c[37]
    w_hi = c[38]
    acc_x = c[39]
    decel_x = c[40]
    acc_theta = c[41]
    lv, lw = limit_twist(
        command[0], command[1], speed, meas_w, v_lo, v_hi, w_hi, acc_x, decel_x, acc_theta, dt
    )
    n_steps = int(c[43])
    trail = np.empty((n_steps + 1, 3))
    no_path = np.zeros((0, 2))
    no_s = np.zeros(0)
    if c[53] != 0.0 and path.shape[0] >= 2:
        prediction = _predict(
            x, y, th, speed, meas_w, lv, lw, acc_x, decel_x, acc_theta, c[42], n_steps, c[44],
            p_pts, c[45], p_poly, c[46], p_dist, st[29], st[30], st[31], movers, c[47], c[48],
            c[49], c[50], c[51], c[52], trail, scratch, best, path, path_s, geometry[0],
            py_max(geometry[1], 0.1), c[54], c[55], c[56], no_path, no_s,
        )  # fmt: skip
    else:
        prediction = _predict(
            x, y, th, speed, meas_w, lv, lw, acc_x, decel_x, acc_theta, c[42], n_steps, c[44],
            p_pts, c[45], p_poly, c[46], p_dist, st[29], st[30], st[31], movers, c[47], c[48],
            c[49], c[50], c[51], c[52], trail, scratch, best, no_path, no_s, 0.0, 0.0, 0.0,
            0.0, 0.0, no_path, no_s,
        )  # fmt: skip
    sv = lv
    sw = lw
    if prediction[0] != FREE:
        sv, sw = limit_twist(
            prediction[1], prediction[2], speed, meas_w, v_lo, v_hi, w_hi, acc_x, decel_x,
            acc_theta, dt,
        )  # fmt: skip
    return geometry, command, (lv, lw), prediction, (sv, sw), out, trail

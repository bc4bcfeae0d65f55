"""The controller's compiled command (command_step.apf_command, pid_step, regulate) equals
the plain Python it replaced, bit for bit.

The references below are the Python steps of ``ApfController.compute_velocity_commands``,
``HeadingPid.__call__`` and ``regulated_speed_limit`` as they were before they were
compiled (builtin ``min`` / ``max``, ``math.hypot``, numpy's ``hypot`` for the force norm,
``wrap_angle``), run on random states that reach every mode and branch.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.control.command_step import MODES, apf_command
from planner.control.pid import pid_step
from planner.control.regulation import regulate
from planner.types import wrap_angle


def _ref_pid(kp, ki, kd, limit, integral, prev, e, dt):  # noqa: ANN001, ANN202
    de = 0.0 if prev is None or dt <= 0 else wrap_angle(e - prev) / dt
    out = kp * e + ki * integral + kd * de
    if abs(out) < limit:
        integral += e * dt
    return float(min(max(out, -limit), limit)), integral


def _ref_regulate(max_speed, lx, ly, nearest, remaining, d_goal, o):  # noqa: ANN001, ANN202
    (use_c, min_radius, min_speed, use_p, cs_dist, cs_gain, use_a, a_dist, min_a) = o
    v = max_speed
    cs = ps = 1.0
    if use_c and min_radius > 0:
        d2 = lx * lx + ly * ly
        k = abs(0.0 if d2 < 1e-12 else 2.0 * ly / d2)
        radius = math.inf if k < 1e-9 else 1.0 / k
        if radius < min_radius:
            cs = radius / min_radius
    if use_p and cs_dist > 0 and nearest < cs_dist:
        ps = min(1.0, cs_gain * max(nearest, 0.0) / cs_dist)
    if cs < 1.0 or ps < 1.0:
        v = max(min(max_speed * cs, max_speed * ps), min(min_speed, max_speed))
    scale_a = 1.0
    if use_a and a_dist > 0 and remaining < a_dist:
        scale_a = min(1.0, d_goal / a_dist)
        v = min(v, max(v * scale_a, min(min_a, v)))
    return v, cs, ps, scale_a


def _ref_command(state, consts):  # noqa: ANN001, ANN202, C901, PLR0912, PLR0915
    """The old Python body of compute_velocity_commands from the forces on."""
    (x, y, th, speed, prev_v, prev_w, gx, gy, has_yaw, goal_yaw, xy_reached, fx, fy, tx, ty,
     nearest, has_rem, rem, has_filt, filt_x, filt_y, dt, kp, ki, kd, pid_limit, integral,
     has_pp, pp) = state  # fmt: skip
    (fa_radius, use_lowpass, alpha, rot, max_speed, robot_vx, robot_w, lookahead, scaled,
     la_time, min_la, max_la, conic, att_gain, use_pid, *reg) = consts  # fmt: skip
    pid = {"integral": integral, "prev": pp if has_pp else None}
    filt = (filt_x, filt_y) if has_filt else None

    def steer(e: float) -> float:
        if use_pid:
            out, pid["integral"] = _ref_pid(
                kp, ki, kd, pid_limit, pid["integral"], pid["prev"], e, dt
            )
            pid["prev"] = e
            return out
        if abs(e) < 1e-3:
            return 0.0
        return math.copysign(robot_w, e)

    d_goal = math.hypot(gx - x, gy - y)
    top = min(max_speed, robot_vx)
    if not (reg[0] or reg[3] or reg[6]):
        lim = (top, 1.0, 1.0, 1.0, math.inf)
    else:
        c, s = math.cos(th), math.sin(th)
        dx, dy = tx - x, ty - y
        remaining = rem if has_rem else d_goal
        v, cs, ps, sa = _ref_regulate(
            top, c * dx + s * dy, -s * dx + c * dy, nearest, max(remaining, d_goal), d_goal, reg
        )
        lim = (v, cs, ps, sa, nearest)
    max_vel_x = min(max_speed, robot_vx)
    mode = "apf"
    if xy_reached and has_yaw:
        e = float(wrap_angle(goal_yaw - th))
        v_t, w_t, mode = 0.0, steer(e), "align_yaw"
    elif fa_radius > 0 and d_goal <= fa_radius:
        mode = "final_approach"
        e = float(wrap_angle(math.atan2(gy - y, gx - x) - th))
        w_t = steer(e)
        v_t = 0.0 if abs(e) > rot else min(max_vel_x, 1.0 * d_goal) * math.cos(e)
        v_t = min(v_t, lim[0])
    else:
        if use_lowpass:
            if filt is not None:
                fx = alpha * fx + (1.0 - alpha) * filt[0]
                fy = alpha * fy + (1.0 - alpha) * filt[1]
            filt = (fx, fy)
        fn = float(np.hypot(fx, fy))
        if fn < 1e-9:
            e, v_t, w_t = 0.0, 0.0, 0.0
        else:
            e = float(wrap_angle(math.atan2(fy, fx) - th))
            w_t = steer(e)
            if abs(e) > rot:
                v_t, mode = 0.0, "rotate"
            else:
                la = lookahead
                if scaled:
                    base = min(max(abs(speed) * la_time, min_la), max(max_la, min_la))
                    la = min(base, conic)
                nominal = max(att_gain * la, 1e-6)
                v_t = max_vel_x * max(0.0, math.cos(e)) * min(1.0, fn / nominal)
                v_t = min(v_t, lim[0])
    if use_lowpass:
        v_out = alpha * v_t + (1.0 - alpha) * prev_v
        w_out = alpha * w_t + (1.0 - alpha) * prev_w
    else:
        v_out, w_out = v_t, w_t
    f = filt if filt is not None else (filt_x, filt_y)
    p = pid["prev"]
    return (v_out, w_out, mode, e, *lim, filt is not None, *f, pid["integral"], p is not None,
            pp if p is None else p)  # fmt: skip


def _bits(values: tuple[object, ...]) -> list[object]:
    return [np.float64(v).tobytes() if isinstance(v, float) else v for v in values]


def _random_case(rng: np.random.Generator) -> tuple[tuple[object, ...], tuple[object, ...]]:
    u = rng.uniform
    b = lambda p=0.5: bool(rng.random() < p)  # noqa: E731
    x, y, th = u(-5, 5), u(-5, 5), u(-4, 4)
    near_goal = b(0.3)
    gx = x + (u(-0.3, 0.3) if near_goal else u(-5, 5))
    gy = y + (u(-0.3, 0.3) if near_goal else u(-5, 5))
    scale = 10.0 ** u(-1.5, 0.5)
    force = (0.0, 0.0) if b(0.05) else (scale * u(-1, 1), scale * u(-1, 1))
    if b(0.05):
        force = (u(-1e-10, 1e-10), u(-1e-10, 1e-10))
    has_pp = b(0.7)
    state = (
        x, y, th, u(-0.3, 1.0), u(-0.3, 1.0), u(-2, 2), gx, gy, b(0.4), u(-4, 4), b(0.2),
        *force, x + u(-2, 2), y + u(-2, 2), math.inf if b(0.2) else u(-0.2, 1.0), b(0.8),
        u(0, 1.0), b(0.7), u(-3, 3), u(-3, 3), float(rng.choice([0.05, 0.1, 0.0])),
        u(0, 4), u(0, 1) if b() else 0.0, u(0, 0.5), u(0.5, 3), u(-1, 1), has_pp,
        u(-4, 4) if has_pp else 0.0,
    )  # fmt: skip
    consts = (
        u(0, 0.5) if b() else 0.0, b(0.8), u(0.1, 1.0), u(0.3, 1.6), u(0.1, 1.5), u(0.1, 1.5),
        u(0.5, 3), u(0.2, 1.5), b(0.3), u(0.3, 2.0), u(0.1, 0.5), u(0.5, 2.0), u(0.3, 2.0),
        u(0.5, 2.0), b(0.8), b(0.7), u(0, 1.5), u(0, 0.3), b(0.7), u(0, 1.0), u(0.5, 2.0),
        b(0.7), u(0, 1.0), u(0, 0.2),
    )  # fmt: skip
    return state, consts


def test_apf_command_equals_the_python_steps_on_random_states() -> None:
    rng = np.random.default_rng(17)
    modes = set()
    for _ in range(20000):
        state, consts = _random_case(rng)
        # the kernel takes the geometry's outputs first, then the controller's state
        # (the path length left is NaN when there is none)
        remaining = state[17] if state[16] else math.nan
        got = apf_command(*state[0:3], *state[6:8], *state[11:16], remaining, *state[3:6],
                          *state[8:11], *state[18:], *consts)  # fmt: skip
        got = (got[0], got[1], MODES[got[2]], *got[3:])
        want = _ref_command(state, consts)
        assert _bits(got) == _bits(want), (state, consts)
        modes.add(got[2])
    assert modes == set(MODES)


@pytest.mark.parametrize("has_prev", [False, True])
def test_pid_step_equals_the_python_pid(has_prev: bool) -> None:
    rng = np.random.default_rng(3 + has_prev)
    for _ in range(2000):
        args = (rng.uniform(0, 5), rng.uniform(0, 2), rng.uniform(0, 1), rng.uniform(0.1, 3))
        integral, prev, e = rng.uniform(-2, 2), rng.uniform(-4, 4), rng.uniform(-7, 7)
        dt = float(rng.choice([0.05, 0.0, -0.1, 0.2]))
        got = pid_step(*args, integral, has_prev, prev, e, dt)
        want = _ref_pid(*args, integral, prev if has_prev else None, e, dt)
        assert _bits(tuple(got)) == _bits(want)


def test_regulate_equals_the_python_regulation() -> None:
    rng = np.random.default_rng(5)
    for _ in range(3000):
        o = (
            bool(rng.random() < 0.8), rng.uniform(0, 1.5), rng.uniform(0, 0.3),
            bool(rng.random() < 0.8), rng.uniform(0, 1.0), rng.uniform(0.5, 2.0),
            bool(rng.random() < 0.8), rng.uniform(0, 1.0), rng.uniform(0, 0.2),
        )  # fmt: skip
        args = (
            rng.uniform(0.1, 2), rng.uniform(-2, 2), rng.uniform(-2, 2) * (rng.random() < 0.9),
            rng.uniform(-0.1, 1.5), rng.uniform(0, 2), rng.uniform(0, 2),
        )  # fmt: skip
        assert _bits(tuple(regulate(*args, *o))) == _bits(_ref_regulate(*args, o))

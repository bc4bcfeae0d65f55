"""The heading PID of the controller (fix 4): wrapped error, clamp, anti-windup.

One step is the compiled :func:`pid_step` (the controller's command kernel,
:mod:`planner.control.command_step`, calls it too); :class:`HeadingPid` holds its state.

Example::

    pid = HeadingPid(kp=2.5, ki=0.0, kd=0.15, limit=2.84)
    w = pid(0.3, dt=0.05)   # rad/s towards a heading error of 0.3 rad
"""

from __future__ import annotations

from planner.control.pymath import py_max, py_min, py_wrap_angle
from planner.kernels import njit


@njit(cache=True)
def pid_step(kp, ki, kd, limit, integral, has_prev, prev, e, dt):
    """One PID step on the heading error ``e`` (rad) over ``dt`` (s), gains ``kp, ki, kd``
    and output clamp ``limit`` (rad/s); ``prev`` the last error (ignored unless
    ``has_prev``). Returns ``(output, new_integral)``: the clamped turn rate (rad/s) and
    the integral, grown by ``e dt`` only while the unclamped output is within the limit
    (anti-windup). The next step's ``prev`` is ``e``."""
    de = 0.0 if not has_prev or dt <= 0.0 else py_wrap_angle(e - prev) / dt
    out = kp * e + ki * integral + kd * de
    if abs(out) < limit:
        integral += e * dt
    return py_min(py_max(out, -limit), limit), integral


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
        prev = self.prev
        out, integral = pid_step(
            float(self.kp),
            float(self.ki),
            float(self.kd),
            float(self.limit),
            float(self.integral),
            prev is not None,
            0.0 if prev is None else float(prev),
            float(e),
            float(dt),
        )
        self.prev = e
        self.integral = float(integral)
        return float(out)

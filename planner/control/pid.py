"""The heading PID of the controller (fix 4): wrapped error, clamp, anti-windup.

Example::

    pid = HeadingPid(kp=2.5, ki=0.0, kd=0.15, limit=2.84)
    w = pid(0.3, dt=0.05)   # rad/s towards a heading error of 0.3 rad
"""

from __future__ import annotations

from planner.types import wrap_angle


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

"""Differential-drive (unicycle) kinematics: command limits, exact integration, the robot.

Units are SI throughout: metres, seconds, radians, m/s, rad/s, m/s^2, rad/s^2. Angles are
wrapped to ``(-pi, pi]``.

Example::

    robot = DiffDriveRobot(Pose2D(0.0, 0.0, 0.0))
    for _ in range(100):
        robot.step(Twist2D(v=0.2, w=0.5), dt=0.05)
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from planner.errors import ParameterError
from planner.kernels import njit
from planner.types import Pose2D, Twist2D, wrap_angle

_TWO_PI = 2.0 * math.pi
#: Below this |w| (rad/s) a step is integrated as a straight line.
STRAIGHT_W_EPS = 1e-9


@dataclass(frozen=True)
class RobotLimits:
    """Footprint and dynamic limits of a differential-drive robot.

    Defaults follow a TurtleBot3 Burger: footprint radius 0.105 m, top speed 0.22 m/s,
    top yaw rate 2.84 rad/s (the Burger's published maxima); a small reverse speed
    (``min_vel_x = -0.1`` m/s) is allowed for recoveries such as backing up. The acceleration
    limits (2.5 m/s^2 linear, 3.2 rad/s^2 angular) are the values used by the TurtleBot3
    navigation configurations.

    Attributes:
        radius: circumscribed footprint radius, m (> 0).
        max_vel_x: largest forward speed, m/s (>= 0).
        min_vel_x: smallest (most negative) speed, m/s (<= 0; 0 forbids reversing).
        max_vel_theta: largest yaw-rate magnitude, rad/s (>= 0).
        acc_lim_x: largest increase of ``v`` per second, m/s^2 (> 0).
        decel_lim_x: largest decrease of ``v`` per second, m/s^2 (> 0, given as a magnitude).
        acc_lim_theta: largest change of ``w`` per second in either direction, rad/s^2 (> 0).
    """

    radius: float = 0.105
    max_vel_x: float = 0.22
    min_vel_x: float = -0.1
    max_vel_theta: float = 2.84
    acc_lim_x: float = 2.5
    decel_lim_x: float = 2.5
    acc_lim_theta: float = 3.2

    def __post_init__(self) -> None:
        for name in (
            "radius",
            "max_vel_x",
            "min_vel_x",
            "max_vel_theta",
            "acc_lim_x",
            "decel_lim_x",
            "acc_lim_theta",
        ):
            value = getattr(self, name)
            if not isinstance(value, numbers.Real) or not math.isfinite(value):
                raise ParameterError(f"RobotLimits.{name} must be a finite number, got {value!r}")
        if self.radius <= 0:
            raise ParameterError(f"RobotLimits.radius must be > 0, got {self.radius!r}")
        if self.max_vel_x < 0:
            raise ParameterError(f"RobotLimits.max_vel_x must be >= 0, got {self.max_vel_x!r}")
        if self.min_vel_x > 0:
            raise ParameterError(f"RobotLimits.min_vel_x must be <= 0, got {self.min_vel_x!r}")
        if self.max_vel_theta < 0:
            raise ParameterError(
                f"RobotLimits.max_vel_theta must be >= 0, got {self.max_vel_theta!r}"
            )
        for name in ("acc_lim_x", "decel_lim_x", "acc_lim_theta"):
            if getattr(self, name) <= 0:
                raise ParameterError(f"RobotLimits.{name} must be > 0, got {getattr(self, name)!r}")


def limit_command(cmd: Twist2D, prev: Twist2D, limits: RobotLimits, dt: float) -> Twist2D:
    """Clamp a command to the robot's velocity and rate limits.

    ``v`` is first clamped to ``[min_vel_x, max_vel_x]``, then to the rate window
    ``[v_prev - decel_lim_x*dt, v_prev + acc_lim_x*dt]``; ``w`` to
    ``[-max_vel_theta, max_vel_theta]`` and
    ``[w_prev - acc_lim_theta*dt, w_prev + acc_lim_theta*dt]``. The velocity limits are applied
    once more at the end, so they win over the rate limits if ``prev`` itself was out of range
    (for example after the limits were tightened).

    Non-finite components (NaN, +-inf) of ``cmd`` or ``prev`` are treated as 0.

    Args:
        cmd: the requested twist (m/s, rad/s).
        prev: the twist currently applied (m/s, rad/s).
        limits: the robot's limits.
        dt: time since ``prev`` was applied, s (finite, >= 0).

    Returns:
        The twist the robot can actually execute.

    Raises:
        ValueError: if ``dt`` is negative or not finite.
    """
    dt = float(dt)
    if not math.isfinite(dt) or dt < 0:
        raise ValueError(f"dt must be a finite number >= 0, got {dt!r}")
    # non-finite components read as 0, then clamps written out (this runs twice per step;
    # :func:`limit_twist` is the same arithmetic compiled, for compiled callers)
    isfinite = math.isfinite
    v_prev, w_prev, v, w = float(prev.v), float(prev.w), float(cmd.v), float(cmd.w)
    v_prev = v_prev if isfinite(v_prev) else 0.0
    w_prev = w_prev if isfinite(w_prev) else 0.0
    v = v if isfinite(v) else 0.0
    w = w if isfinite(w) else 0.0
    v_lo, v_hi, w_hi = limits.min_vel_x, limits.max_vel_x, limits.max_vel_theta
    w_lo = -w_hi
    v = v_lo if v < v_lo else v_hi if v > v_hi else v
    w = w_lo if w < w_lo else w_hi if w > w_hi else w
    lo, hi = v_prev - limits.decel_lim_x * dt, v_prev + limits.acc_lim_x * dt
    v = lo if v < lo else hi if v > hi else v
    lo, hi = w_prev - limits.acc_lim_theta * dt, w_prev + limits.acc_lim_theta * dt
    w = lo if w < lo else hi if w > hi else w
    v = v_lo if v < v_lo else v_hi if v > v_hi else v
    w = w_lo if w < w_lo else w_hi if w > w_hi else w
    return Twist2D(v=v, w=w)


@njit(cache=True)
def limit_twist(
    v: float,
    w: float,
    v_prev: float,
    w_prev: float,
    v_lo: float,
    v_hi: float,
    w_hi: float,
    acc_x: float,
    decel_x: float,
    acc_theta: float,
    dt: float,
) -> tuple[float, float]:
    """:func:`limit_command` on plain numbers, operation for operation (compiled, for the
    local navigator's one-call step; ``tests/planner/test_kinematics.py`` checks the two
    against each other bit for bit): the command ``(v, w)`` (m/s, rad/s)
    limited from ``(v_prev, w_prev)`` with the velocity range ``[v_lo, v_hi]``, the turn
    rate limit ``w_hi`` and the rates ``acc_x``, ``decel_x`` (m/s^2), ``acc_theta``
    (rad/s^2) over ``dt`` (s, finite and >= 0). Non-finite components read as 0."""
    v_prev = v_prev if math.isfinite(v_prev) else 0.0
    w_prev = w_prev if math.isfinite(w_prev) else 0.0
    v = v if math.isfinite(v) else 0.0
    w = w if math.isfinite(w) else 0.0
    w_lo = -w_hi
    v = v_lo if v < v_lo else v_hi if v > v_hi else v
    w = w_lo if w < w_lo else w_hi if w > w_hi else w
    lo = v_prev - decel_x * dt
    hi = v_prev + acc_x * dt
    v = lo if v < lo else hi if v > hi else v
    lo = w_prev - acc_theta * dt
    hi = w_prev + acc_theta * dt
    w = lo if w < lo else hi if w > hi else w
    v = v_lo if v < v_lo else v_hi if v > v_hi else v
    w = w_lo if w < w_lo else w_hi if w > w_hi else w
    return v, w


def integrate(pose: Pose2D, twist: Twist2D, dt: float) -> Pose2D:
    """Advance a pose by a constant twist for ``dt`` seconds along the exact arc.

    For ``|w| < 1e-9`` rad/s the motion is a straight line; otherwise the closed-form arc
    ``x += v/w (sin(th + w dt) - sin th)``, ``y -= v/w (cos(th + w dt) - cos th)``. It is
    evaluated in the algebraically identical form
    ``x += v dt sinc(w dt / 2) cos(th + w dt / 2)`` (and ``sin`` for ``y``), which does not
    lose precision when ``w`` is small. Because the arc is exact, the result does not depend on
    how a constant-twist interval is split into steps.

    Args:
        pose: start pose (m, m, rad).
        twist: body-frame twist (m/s, rad/s).
        dt: duration, s.

    Returns:
        The new pose with ``theta`` wrapped to ``(-pi, pi]``.
    """
    v = float(twist.v)
    w = float(twist.w)
    dt = float(dt)
    th = float(pose.theta)
    if abs(w) < STRAIGHT_W_EPS:
        dx = v * dt * math.cos(th)
        dy = v * dt * math.sin(th)
        th_new = th + w * dt
    else:
        half = 0.5 * w * dt
        k = v * dt * (math.sin(half) / half) if half != 0.0 else v * dt
        mid = th + half
        dx = k * math.cos(mid)
        dy = k * math.sin(mid)
        th_new = th + w * dt
    return Pose2D(pose.x + dx, pose.y + dy, wrap_angle(th_new))


@njit(cache=True)
def drive_step(
    v: float,
    w: float,
    v_prev: float,
    w_prev: float,
    v_lo: float,
    v_hi: float,
    w_hi: float,
    acc_x: float,
    decel_x: float,
    acc_theta: float,
    dt: float,
    x: float,
    y: float,
    th: float,
) -> tuple[float, float, float, float, float]:
    """:func:`limit_command` then :func:`integrate` on plain numbers, operation for
    operation (compiled, for :meth:`DiffDriveRobot.step`; ``tests/planner/test_robot.py``
    checks it against the two bit for bit): the command ``(v, w)`` limited from the twist
    ``(v_prev, w_prev)`` (see :func:`limit_twist`'s arguments) and the pose ``(x, y, th)``
    (m, m, rad) after it for ``dt`` s. Returns ``(v, w, x, y, theta)``, theta wrapped to
    ``(-pi, pi]`` (NaN for a non-finite heading)."""
    v, w = limit_twist(v, w, v_prev, w_prev, v_lo, v_hi, w_hi, acc_x, decel_x, acc_theta, dt)
    if abs(w) < STRAIGHT_W_EPS:
        dx = v * dt * math.cos(th)
        dy = v * dt * math.sin(th)
    else:
        half = 0.5 * w * dt
        k = v * dt * (math.sin(half) / half) if half != 0.0 else v * dt
        mid = th + half
        dx = k * math.cos(mid)
        dy = k * math.sin(mid)
    th_new = th + w * dt
    if not math.isfinite(th_new):
        th_new = math.nan
    else:
        r = math.pi - (math.pi - th_new) % _TWO_PI
        th_new = r + _TWO_PI if r <= -math.pi else r
    return v, w, x + dx, y + dy, th_new


class DiffDriveRobot:
    """A simulated differential-drive robot with mutable state.

    Attributes:
        pose: current pose (m, m, rad).
        twist: twist applied during the last step (m/s, rad/s).
        limits: the robot's limits.
    """

    def __init__(
        self,
        pose: Pose2D | None = None,
        *,
        limits: RobotLimits | None = None,
        twist: Twist2D | None = None,
    ) -> None:
        self.limits: RobotLimits = limits if limits is not None else RobotLimits()
        self._limits_of: RobotLimits | None = None  # what _lim was read from
        self._lim: tuple[float, ...] = ()
        self.pose: Pose2D = pose if pose is not None else Pose2D(0.0, 0.0, 0.0)
        self.twist: Twist2D = twist if twist is not None else Twist2D()

    def step(self, cmd: Twist2D, dt: float) -> Pose2D:
        """Apply ``cmd`` (after :func:`limit_command`) for ``dt`` seconds; return the new pose.

        Raises:
            ValueError: if ``dt`` is negative or not finite.
        """
        dt = float(dt)
        if not math.isfinite(dt) or dt < 0:
            raise ValueError(f"dt must be a finite number >= 0, got {dt!r}")
        lim = self.limits
        if self._limits_of is not lim:
            self._limits_of = lim
            self._lim = (
                float(lim.min_vel_x), float(lim.max_vel_x), float(lim.max_vel_theta),
                float(lim.acc_lim_x), float(lim.decel_lim_x), float(lim.acc_lim_theta),
            )  # fmt: skip
        tw = self.twist
        pose = self.pose
        v, w, x, y, th = drive_step(
            float(cmd.v), float(cmd.w), float(tw.v), float(tw.w), *self._lim, dt,
            float(pose.x), float(pose.y), float(pose.theta),
        )  # fmt: skip
        self.twist = Twist2D(v, w)
        self.pose = pose = Pose2D(x, y, th)
        return pose

    def reset(self, pose: Pose2D, *, twist: Twist2D | None = None) -> None:
        """Teleport to ``pose`` and set the twist (default: at rest)."""
        self.pose = pose
        self.twist = twist if twist is not None else Twist2D()

    def __repr__(self) -> str:
        return f"DiffDriveRobot(pose={self.pose!r}, twist={self.twist!r})"

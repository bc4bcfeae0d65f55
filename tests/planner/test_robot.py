from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planner.control.kinematics import DiffDriveRobot, RobotLimits, integrate, limit_command
from planner.types import Pose2D, Twist2D, wrap_angle

FREE = RobotLimits(
    max_vel_x=10.0,
    min_vel_x=-10.0,
    max_vel_theta=10.0,
    acc_lim_x=1e9,
    decel_lim_x=1e9,
    acc_lim_theta=1e9,
)


# --- wrap_angle -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("a", "expected"),
    [
        (0.0, 0.0),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3 * math.pi, math.pi),
        (-3 * math.pi, math.pi),
        (2 * math.pi, 0.0),
        (math.pi / 2 + 4 * math.pi, math.pi / 2),
        (-math.pi / 2 - 2 * math.pi, -math.pi / 2),
    ],
)
def test_wrap_angle_scalars(a: float, expected: float) -> None:
    out = wrap_angle(a)
    assert isinstance(out, float)
    assert out == pytest.approx(expected, abs=1e-12)


def test_wrap_angle_array_keeps_shape() -> None:
    a = np.array([[0.0, math.pi], [-math.pi, 7.0]])
    out = wrap_angle(a)
    assert isinstance(out, np.ndarray)
    assert out.shape == (2, 2)
    np.testing.assert_allclose(out, [[0.0, math.pi], [math.pi, 7.0 - 2 * math.pi]], atol=1e-12)


def test_wrap_angle_tiny_negative_stays_in_range() -> None:
    assert -math.pi < wrap_angle(-1e-20) <= math.pi
    out = wrap_angle(np.array([-1e-20, 1e-20]))
    assert np.all((out > -math.pi) & (out <= math.pi))


@given(st.floats(min_value=-1e6, max_value=1e6, allow_nan=False))
def test_wrap_angle_range_and_equivalence(a: float) -> None:
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-9)
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-9)
    assert float(wrap_angle(np.array([a]))[0]) == pytest.approx(w, abs=1e-12)


# --- integrate --------------------------------------------------------------------------------


def test_integrate_straight_line() -> None:
    p = integrate(Pose2D(1.0, 2.0, math.pi / 2), Twist2D(v=0.5, w=0.0), 2.0)
    assert p.x == pytest.approx(1.0, abs=1e-15)
    assert p.y == pytest.approx(3.0, abs=1e-15)
    assert p.theta == pytest.approx(math.pi / 2)


def test_integrate_rotation_in_place() -> None:
    p = integrate(Pose2D(1.0, 2.0, 0.0), Twist2D(v=0.0, w=1.0), 0.5)
    assert (p.x, p.y) == (1.0, 2.0)
    assert p.theta == pytest.approx(0.5)


def test_integrate_quarter_arc() -> None:
    # v = 1, w = 1: circle of radius 1 about (0, 1); a quarter turn lands at (1, 1).
    p = integrate(Pose2D(0.0, 0.0, 0.0), Twist2D(v=1.0, w=1.0), math.pi / 2)
    assert p.x == pytest.approx(1.0, abs=1e-15)
    assert p.y == pytest.approx(1.0, abs=1e-15)
    assert p.theta == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("n", [7, 100, 1000, 6283])
def test_integrate_full_circle_returns_to_start(n: int) -> None:
    start = Pose2D(0.3, -0.2, 0.7)
    dt = 2 * math.pi / n
    p = start
    for _ in range(n):
        p = integrate(p, Twist2D(v=1.0, w=1.0), dt)
    assert abs(p.x - start.x) < 1e-9
    assert abs(p.y - start.y) < 1e-9
    assert abs(wrap_angle(p.theta - start.theta)) < 1e-9


def test_integrate_matches_textbook_arc_formula() -> None:
    pose = Pose2D(0.5, -1.0, 2.0)
    v, w, dt = 0.3, -0.8, 0.7
    p = integrate(pose, Twist2D(v, w), dt)
    x = pose.x + v / w * (math.sin(pose.theta + w * dt) - math.sin(pose.theta))
    y = pose.y - v / w * (math.cos(pose.theta + w * dt) - math.cos(pose.theta))
    assert p.x == pytest.approx(x, abs=1e-14)
    assert p.y == pytest.approx(y, abs=1e-14)
    assert p.theta == pytest.approx(wrap_angle(pose.theta + w * dt))


def test_integrate_small_w_is_continuous_with_straight_line() -> None:
    pose = Pose2D(0.0, 0.0, 0.3)
    straight = integrate(pose, Twist2D(1.0, 0.0), 1.0)
    for w in (1e-9, 1e-8, 1e-6):
        p = integrate(pose, Twist2D(1.0, w), 1.0)
        assert math.hypot(p.x - straight.x, p.y - straight.y) < 2 * w


def test_integrate_wraps_theta() -> None:
    p = integrate(Pose2D(0.0, 0.0, 3.0), Twist2D(0.0, 1.0), 1.0)
    assert p.theta == pytest.approx(4.0 - 2 * math.pi)


@given(
    v=st.floats(-1, 1),
    w=st.floats(-3, 3),
    dt=st.floats(0.01, 2.0),
    k=st.integers(1, 20),
)
def test_integrate_is_independent_of_step_split(v: float, w: float, dt: float, k: int) -> None:
    start = Pose2D(0.1, 0.2, -0.4)
    one = integrate(start, Twist2D(v, w), dt)
    p = start
    for _ in range(k):
        p = integrate(p, Twist2D(v, w), dt / k)
    assert p.x == pytest.approx(one.x, abs=1e-9)
    assert p.y == pytest.approx(one.y, abs=1e-9)
    assert abs(wrap_angle(p.theta - one.theta)) < 1e-9


# --- limit_command ----------------------------------------------------------------------------


def test_default_limits_are_turtlebot3_burger() -> None:
    lim = RobotLimits()
    assert (lim.radius, lim.max_vel_x, lim.min_vel_x, lim.max_vel_theta) == (
        0.105,
        0.22,
        -0.1,
        2.84,
    )
    assert (lim.acc_lim_x, lim.decel_lim_x, lim.acc_lim_theta) == (2.5, 2.5, 3.2)


def test_limit_command_clamps_velocity() -> None:
    lim = RobotLimits(acc_lim_x=1e9, decel_lim_x=1e9, acc_lim_theta=1e9)
    out = limit_command(Twist2D(5.0, -9.0), Twist2D(), lim, 0.1)
    assert out == Twist2D(0.22, -2.84)
    out = limit_command(Twist2D(-5.0, 9.0), Twist2D(), lim, 0.1)
    assert out == Twist2D(-0.1, 2.84)


def test_limit_command_passes_feasible_command() -> None:
    out = limit_command(Twist2D(0.1, 0.2), Twist2D(0.1, 0.1), RobotLimits(), 0.1)
    assert out == Twist2D(0.1, 0.2)


def test_limit_command_rate_limits() -> None:
    lim = RobotLimits(
        max_vel_x=10.0, max_vel_theta=10.0, acc_lim_x=1.0, decel_lim_x=2.0, acc_lim_theta=3.0
    )
    dt = 0.1
    up = limit_command(Twist2D(5.0, 5.0), Twist2D(1.0, 1.0), lim, dt)
    assert up.v == pytest.approx(1.1)
    assert up.w == pytest.approx(1.3)
    down = limit_command(Twist2D(0.0, -5.0), Twist2D(1.0, 1.0), lim, dt)
    assert down.v == pytest.approx(0.8)
    assert down.w == pytest.approx(0.7)


def test_limit_command_velocity_limits_win_over_rate_limits() -> None:
    # prev above the (new) top speed: the result respects max_vel_x even if that is a jump.
    out = limit_command(Twist2D(1.0, 0.0), Twist2D(1.0, 0.0), RobotLimits(), 0.01)
    assert out.v == 0.22


def test_limit_command_zero_dt_keeps_previous() -> None:
    out = limit_command(Twist2D(0.2, 1.0), Twist2D(0.05, -0.5), RobotLimits(), 0.0)
    assert out == Twist2D(0.05, -0.5)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_limit_command_non_finite_is_zero(bad: float) -> None:
    lim = RobotLimits()
    out = limit_command(Twist2D(bad, bad), Twist2D(0.0, 0.0), lim, 0.1)
    assert out == Twist2D(0.0, 0.0)
    out = limit_command(Twist2D(0.0, 0.0), Twist2D(bad, bad), lim, 0.1)
    assert out == Twist2D(0.0, 0.0)


@pytest.mark.parametrize("dt", [-0.1, math.nan, math.inf])
def test_limit_command_rejects_bad_dt(dt: float) -> None:
    with pytest.raises(ValueError, match="dt"):
        limit_command(Twist2D(), Twist2D(), RobotLimits(), dt)


@given(
    v=st.floats(allow_nan=True, allow_infinity=True),
    w=st.floats(allow_nan=True, allow_infinity=True),
    pv=st.floats(-0.1, 0.22),
    pw=st.floats(-2.84, 2.84),
    dt=st.floats(0.0, 1.0),
)
def test_limit_command_always_within_limits(
    v: float, w: float, pv: float, pw: float, dt: float
) -> None:
    lim = RobotLimits()
    out = limit_command(Twist2D(v, w), Twist2D(pv, pw), lim, dt)
    assert lim.min_vel_x <= out.v <= lim.max_vel_x
    assert -lim.max_vel_theta <= out.w <= lim.max_vel_theta
    assert pv - lim.decel_lim_x * dt - 1e-12 <= out.v <= pv + lim.acc_lim_x * dt + 1e-12
    assert abs(out.w - pw) <= lim.acc_lim_theta * dt + 1e-12


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"radius": 0.0}, "radius"),
        ({"max_vel_x": -1.0}, "max_vel_x"),
        ({"min_vel_x": 0.5}, "min_vel_x"),
        ({"max_vel_theta": -1.0}, "max_vel_theta"),
        ({"acc_lim_x": 0.0}, "acc_lim_x"),
        ({"decel_lim_x": -1.0}, "decel_lim_x"),
        ({"acc_lim_theta": 0.0}, "acc_lim_theta"),
        ({"max_vel_x": math.nan}, "max_vel_x"),
    ],
)
def test_robot_limits_validation(kwargs: dict[str, float], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        RobotLimits(**kwargs)


# --- DiffDriveRobot ---------------------------------------------------------------------------


def test_robot_step_applies_limits_then_integrates() -> None:
    robot = DiffDriveRobot(Pose2D(0.0, 0.0, 0.0))
    dt = 0.05
    p = robot.step(Twist2D(1.0, 0.0), dt)
    # accelerates by acc_lim_x * dt = 0.125 m/s in the first step
    assert robot.twist.v == pytest.approx(0.125)
    assert p.x == pytest.approx(0.125 * dt)
    assert robot.pose is p
    for _ in range(20):
        robot.step(Twist2D(1.0, 0.0), dt)
    assert robot.twist.v == pytest.approx(0.22)


def test_robot_drives_full_circle() -> None:
    robot = DiffDriveRobot(Pose2D(1.0, 1.0, 0.0), limits=FREE, twist=Twist2D(1.0, 1.0))
    n = 500
    for _ in range(n):
        robot.step(Twist2D(1.0, 1.0), 2 * math.pi / n)
    assert robot.pose.x == pytest.approx(1.0, abs=1e-9)
    assert robot.pose.y == pytest.approx(1.0, abs=1e-9)


def test_robot_reset() -> None:
    robot = DiffDriveRobot()
    robot.step(Twist2D(0.2, 1.0), 0.1)
    robot.reset(Pose2D(3.0, 4.0, 1.0))
    assert robot.pose == Pose2D(3.0, 4.0, 1.0)
    assert robot.twist == Twist2D()
    robot.reset(Pose2D(0.0, 0.0, 0.0), twist=Twist2D(0.1, 0.0))
    assert robot.twist == Twist2D(0.1, 0.0)


def test_pose_as_array() -> None:
    np.testing.assert_array_equal(Pose2D(1.0, 2.0, 3.0).as_array(), [1.0, 2.0, 3.0])


# --- the compiled step -----------------------------------------------------------------------


def _bits(values: tuple[float, ...]) -> tuple[str, ...]:
    return tuple(float(v).hex() if v == v else "nan" for v in values)


def test_robot_step_is_limit_command_then_integrate_bit_for_bit() -> None:
    """DiffDriveRobot.step (one compiled call) gives what limit_command then integrate give,
    bit for bit: random limits, commands, twists and poses with NaN, inf, signed zeros,
    straight and near-straight turn rates, headings far outside (-pi, pi] and dt 0."""
    rng = np.random.default_rng(11)
    special = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e-12, -1e-10]
    kinds = {"straight": 0, "arc": 0}
    for _ in range(4000):
        lim = RobotLimits(
            min_vel_x=-float(rng.uniform(0.0, 0.5)),
            max_vel_x=float(rng.uniform(0.0, 2.0)),
            max_vel_theta=float(rng.uniform(0.0, 3.0)),
            acc_lim_x=float(rng.uniform(0.1, 3.0)),
            decel_lim_x=float(rng.uniform(0.1, 3.0)),
            acc_lim_theta=float(rng.uniform(0.1, 5.0)),
        )
        vals = [
            float(rng.choice(special)) if rng.random() < 0.1 else float(rng.normal(scale=2.0))
            for _ in range(4)
        ]
        th = float(rng.choice([rng.uniform(-40.0, 40.0), math.pi, -math.pi, math.nan]))
        pose = Pose2D(float(rng.normal(scale=5.0)), float(rng.normal(scale=5.0)), th)
        dt = float(rng.choice([0.0, 0.05, float(rng.uniform(0.0, 0.5))]))
        twist = limit_command(Twist2D(vals[0], vals[1]), Twist2D(vals[2], vals[3]), lim, dt)
        want = integrate(pose, twist, dt)
        kinds["straight" if abs(twist.w) < 1e-9 else "arc"] += 1
        robot = DiffDriveRobot(pose, limits=lim, twist=Twist2D(vals[2], vals[3]))
        got = robot.step(Twist2D(vals[0], vals[1]), dt)
        assert robot.pose is got
        assert _bits((robot.twist.v, robot.twist.w, got.x, got.y, got.theta)) == _bits(
            (twist.v, twist.w, want.x, want.y, want.theta)
        ), (vals, pose, dt)
    assert min(kinds.values()) > 100, kinds


def test_robot_step_rejects_a_bad_period_and_follows_new_limits() -> None:
    robot = DiffDriveRobot(Pose2D(0.0, 0.0, 0.0), limits=FREE)
    for dt in (-0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match="dt must be a finite number >= 0"):
            robot.step(Twist2D(1.0, 0.0), dt)
    robot.step(Twist2D(1.0, 0.0), 0.1)
    assert robot.twist.v == 1.0
    robot.limits = RobotLimits(max_vel_x=0.3)  # another limits object: read again
    robot.step(Twist2D(1.0, 0.0), 0.1)
    assert robot.twist.v == 0.3

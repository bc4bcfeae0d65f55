"""Tests for planner.control.controller: path tracking, PID, checkers, the APF controller."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.config.params import LocalPlannerParams, RobotParams
from planner.control.apf import (
    attractive_force,
    beam_weights,
    clip_norm,
    field_forces,
    repulsive_force,
)
from planner.control.checkers import GoalChecker, ProgressChecker, StuckDetector
from planner.control.controller import ApfController, Command
from planner.control.path_tracker import PathTracker
from planner.control.pid import HeadingPid
from planner.types import Pose2D, Twist2D

L_PATH = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])  # 4 m, corner at s = 2


def local(**kw: object) -> LocalPlannerParams:
    return dataclasses.replace(LocalPlannerParams(), **kw)  # type: ignore[arg-type]


def controller(**kw: object) -> ApfController:
    return ApfController(local(**kw), RobotParams())


def step(
    ctrl: ApfController,
    pose: Pose2D,
    *,
    pts: np.ndarray | None = None,
    dt: float = 0.05,
    **kw: object,
) -> Command:
    return ctrl.compute_velocity_commands(
        pose,
        Twist2D(),
        None,
        dt=dt,
        obstacle_points=np.zeros((0, 2)) if pts is None else pts,
        beam_increment=2 * math.pi / 360,
        **kw,  # type: ignore[arg-type]
    )


# ------------------------------------------------------------------------------ PathTracker


def test_tracker_arc_length() -> None:
    tr = PathTracker(L_PATH)
    assert tr.length == pytest.approx(4.0)
    assert tr.progress_s == 0.0
    np.testing.assert_allclose(tr.s, [0.0, 2.0, 4.0])


def test_tracker_progress_projects_and_never_decreases() -> None:
    tr = PathTracker(L_PATH)
    assert tr.update((0.5, 0.1), window=1.0) == pytest.approx(0.5)
    assert tr.update((1.2, -0.2), window=1.0) == pytest.approx(1.2)
    # moving back along the path does not reduce the progress
    assert tr.update((0.3, 0.0), window=1.0) == pytest.approx(1.2)
    assert tr.update((-1.0, 0.0), window=1.0) == pytest.approx(1.2)
    assert tr.progress_s == pytest.approx(1.2)
    # round the corner: (2.1, 0.6) projects onto the second leg at s = 2.6
    assert tr.update((2.1, 0.6), window=2.0) == pytest.approx(2.6)


def test_tracker_progress_is_limited_to_the_window() -> None:
    tr = PathTracker(L_PATH)
    tr.update((0.5, 0.0), window=1.0)
    # a point far ahead on the path can only advance the progress by the window
    assert tr.update((2.0, 1.5), window=1.0) == pytest.approx(1.5)
    assert tr.update((2.0, 1.5), window=1.0) == pytest.approx(2.5)
    assert tr.update((2.0, 1.5), window=1.0) == pytest.approx(3.5)
    assert tr.update((2.0, 1.5), window=1.0) == pytest.approx(3.5)


@settings(max_examples=80, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-1.0, 3.0), st.floats(-1.0, 3.0)), min_size=1, max_size=30),
    st.floats(0.1, 3.0),
)
def test_tracker_progress_is_monotone_for_any_positions(
    positions: list[tuple[float, float]], window: float
) -> None:
    tr = PathTracker(L_PATH)
    prev = 0.0
    for xy in positions:
        s = tr.update(xy, window=window)
        assert prev - 1e-12 <= s <= min(prev + window, tr.length) + 1e-9
        prev = s


def test_tracker_point_at_follows_the_arc_and_clamps() -> None:
    tr = PathTracker(L_PATH)
    np.testing.assert_allclose(tr.point_at(0.0), [0.0, 0.0])
    np.testing.assert_allclose(tr.point_at(1.5), [1.5, 0.0])
    np.testing.assert_allclose(tr.point_at(2.0), [2.0, 0.0])
    np.testing.assert_allclose(tr.point_at(2.5), [2.0, 0.5])  # along the arc, round the corner
    np.testing.assert_allclose(tr.point_at(4.0), [2.0, 2.0])
    np.testing.assert_allclose(tr.point_at(10.0), [2.0, 2.0])
    np.testing.assert_allclose(tr.point_at(-1.0), [0.0, 0.0])


def test_tracker_remaining_horizon() -> None:
    tr = PathTracker(L_PATH)
    tr.update((0.5, 0.0), window=1.0)
    np.testing.assert_allclose(tr.remaining(2.0), [[0.5, 0.0], [2.0, 0.0], [2.0, 0.5]])
    np.testing.assert_allclose(tr.remaining(1.0), [[0.5, 0.0], [1.5, 0.0]])
    np.testing.assert_allclose(tr.remaining(100.0), [[0.5, 0.0], [2.0, 0.0], [2.0, 2.0]])
    r = tr.remaining(2.0)
    assert float(np.sum(np.hypot(*np.diff(r, axis=0).T))) == pytest.approx(2.0)


def test_tracker_degenerate_paths() -> None:
    tr = PathTracker(np.array([[1.0, 2.0]]))
    assert tr.length == 0.0
    np.testing.assert_allclose(tr.point_at(0.5), [1.0, 2.0])
    assert tr.update((5.0, 5.0), window=1.0) == 0.0
    with pytest.raises(ValueError):
        PathTracker(np.zeros((0, 2)))


def test_lookahead_point_is_lookahead_ahead_along_the_arc() -> None:
    ctrl = controller(lookahead=0.5)
    ctrl.set_plan(L_PATH, goal=(2.0, 2.0))
    np.testing.assert_allclose(ctrl.lookahead_point(Pose2D(1.0, 0.05, 0.0)), [1.5, 0.0])
    # near the corner the point is 0.5 m of arc ahead, not 0.5 m away in a straight line
    np.testing.assert_allclose(ctrl.lookahead_point(Pose2D(1.8, 0.0, 0.0)), [2.0, 0.3])
    np.testing.assert_allclose(ctrl.lookahead_point(Pose2D(2.0, 1.0, 0.0)), [2.0, 1.5])
    # clamped at the end of the path
    np.testing.assert_allclose(ctrl.lookahead_point(Pose2D(2.0, 1.8, 0.0)), [2.0, 2.0])
    # backing away does not move the target back
    np.testing.assert_allclose(ctrl.lookahead_point(Pose2D(1.0, 0.0, 0.0)), [2.0, 2.0])


def test_lookahead_boost_for_a_while() -> None:
    ctrl = controller(lookahead=0.5)
    ctrl.set_plan(np.array([[0.0, 0.0], [10.0, 0.0]]), goal=(10.0, 0.0))
    ctrl.boost_lookahead(t_now=1.0, duration=2.0, gain=3.0)
    np.testing.assert_allclose(ctrl.lookahead_point(Pose2D(1.0, 0.0, 0.0), 2.0), [2.5, 0.0])
    np.testing.assert_allclose(ctrl.lookahead_point(Pose2D(1.0, 0.0, 0.0), 3.5), [1.5, 0.0])


# ------------------------------------------------------------------------------- HeadingPid


def test_pid_proportional_and_clamp() -> None:
    pid = HeadingPid(2.0, 0.0, 0.0, limit=1.0)
    assert pid(0.25, 0.1) == pytest.approx(0.5)
    assert pid(3.0, 0.1) == 1.0
    assert pid(-3.0, 0.1) == -1.0
    for e in np.linspace(-math.pi, math.pi, 41):
        assert abs(pid(float(e), 0.1)) <= 1.0


def test_pid_integrates_while_unsaturated() -> None:
    pid = HeadingPid(0.0, 1.0, 0.0, limit=10.0)
    outs = [pid(0.5, 0.1) for _ in range(5)]
    np.testing.assert_allclose(outs, [0.0, 0.05, 0.1, 0.15, 0.2], atol=1e-12)
    assert pid.integral == pytest.approx(0.25)


def test_pid_anti_windup() -> None:
    pid = HeadingPid(10.0, 1.0, 0.0, limit=1.0)
    for _ in range(200):  # long saturation: 20 s at e = 1
        assert pid(1.0, 0.1) == 1.0
    assert pid.integral == pytest.approx(0.0)
    # as soon as the error is small, the output is the small proportional term
    assert pid(0.05, 0.1) == pytest.approx(0.5)
    # reference without anti-windup: the integral would be 20 and the output saturate
    pid.reset()
    assert pid.integral == 0.0 and pid.prev is None


def test_pid_derivative_uses_the_wrapped_error_difference() -> None:
    pid = HeadingPid(0.0, 0.0, 1.0, limit=100.0)
    assert pid(3.1, 0.1) == 0.0  # no previous error: no derivative kick
    # 3.1 -> -3.1 is a change of +0.083 rad across the +-pi seam, not -6.2
    assert pid(-3.1, 0.1) == pytest.approx((2 * math.pi - 6.2) / 0.1)
    assert pid(-3.0, 0.1) == pytest.approx(1.0)


# ------------------------------------------------------------------------------ GoalChecker


def test_goal_checker_xy_only() -> None:
    gc = GoalChecker(0.25, 0.25)
    goal = np.array([1.0, 1.0])
    assert not gc.is_goal_reached(Pose2D(1.3, 1.0, 0.0), goal, None)
    assert gc.is_goal_reached(Pose2D(1.2, 1.1, 2.0), goal, None)  # any yaw


def test_goal_checker_xy_then_yaw_is_stateful() -> None:
    gc = GoalChecker(0.25, 0.25)
    goal = np.array([1.0, 1.0])
    assert not gc.is_goal_reached(Pose2D(2.0, 1.0, 0.0), goal, 1.0)
    assert not gc.xy_reached
    # position reached, yaw off: not yet, but xy is latched
    assert not gc.is_goal_reached(Pose2D(1.1, 1.0, 0.0), goal, 1.0)
    assert gc.xy_reached
    # drifting outside the xy tolerance while turning does not un-latch it (Nav2 stateful)
    assert gc.is_goal_reached(Pose2D(1.4, 1.0, 0.9), goal, 1.0)
    gc.reset()
    assert not gc.xy_reached
    assert not gc.is_goal_reached(Pose2D(1.4, 1.0, 0.9), goal, 1.0)


def test_goal_checker_yaw_wraps() -> None:
    gc = GoalChecker(0.25, 0.2)
    goal = np.array([0.0, 0.0])
    assert gc.is_goal_reached(Pose2D(0.0, 0.0, -3.1), goal, 3.1)  # 0.083 rad apart


# --------------------------------------------------------------------------- ProgressChecker


def test_progress_checker_semantics() -> None:
    pc = ProgressChecker(0.5, 10.0)
    assert pc.check(Pose2D(0.0, 0.0, 0.0), 0.0)
    assert pc.check(Pose2D(0.3, 0.2, 1.0), 5.0)
    assert pc.check(Pose2D(0.4, 0.0, 0.0), 10.0)  # allowance is inclusive
    assert not pc.check(Pose2D(0.4, 0.0, 0.0), 10.1)  # stayed within 0.5 m for > 10 s
    assert not pc.check(Pose2D(0.0, 0.49, 0.0), 12.0)
    # leaving the radius resets the anchor at the new pose and time
    assert pc.check(Pose2D(0.6, 0.0, 0.0), 13.0)
    assert pc.anchor == (0.6, 0.0, 13.0)
    assert pc.check(Pose2D(0.7, 0.0, 0.0), 23.0)
    assert not pc.check(Pose2D(0.7, 0.0, 0.0), 23.05)
    pc.reset()
    assert pc.check(Pose2D(0.7, 0.0, 0.0), 100.0)


# ----------------------------------------------------------------------------- StuckDetector


def test_stuck_detector_fires_after_stuck_time_and_resets() -> None:
    sd = StuckDetector(stuck_speed=0.05, stuck_time=2.0, stuck_progress=0.1)
    pose = Pose2D(1.0, 1.0, 0.0)
    fired = [k * 0.1 for k in range(0, 70) if sd.update(k * 0.1, pose, 0.0)]
    # first after exactly stuck_time, then a full stuck_time after the step following each
    # detection (the history restarts there)
    assert fired == pytest.approx([2.0, 4.1, 6.2])


def test_stuck_detector_needs_slow_and_no_progress() -> None:
    dt = 0.1
    # moving at 0.2 m/s: never stuck
    sd = StuckDetector(0.05, 2.0, 0.1)
    assert not any(sd.update(k * dt, Pose2D(0.2 * k * dt, 0.0, 0.0), 0.2) for k in range(100))
    # a slow reported speed, but 0.3 m of progress in 2 s: not stuck
    sd = StuckDetector(0.05, 2.0, 0.1)
    assert not any(sd.update(k * dt, Pose2D(0.15 * k * dt, 0.0, 0.0), 0.03) for k in range(100))
    # creeping at 0.02 m/s (0.04 m in 2 s): stuck
    sd = StuckDetector(0.05, 2.0, 0.1)
    assert any(sd.update(k * dt, Pose2D(0.02 * k * dt, 0.0, 0.0), 0.02) for k in range(30))


def test_stuck_detector_reset_clears_the_history() -> None:
    sd = StuckDetector(0.05, 2.0, 0.1)
    pose = Pose2D(0.0, 0.0, 0.0)
    for k in range(15):
        assert not sd.update(k * 0.1, pose, 0.0)
    sd.reset()
    # a fresh window is needed after the reset
    assert not any(sd.update(1.5 + k * 0.1, pose, 0.0) for k in range(20))
    assert sd.update(1.5 + 20 * 0.1, pose, 0.0)


# ----------------------------------------------------------------------------- ApfController


def test_idle_without_a_goal() -> None:
    cmd = step(controller(), Pose2D(0.0, 0.0, 0.0))
    assert cmd.mode == "idle"
    assert cmd.twist == Twist2D()


def test_rotates_in_place_above_the_angle() -> None:
    ctrl = controller(use_lowpass=False, follow_path=False)
    ctrl.set_goal((0.0, 3.0), None)  # 90 degrees to the left
    cmd = step(ctrl, Pose2D(0.0, 0.0, 0.0))
    assert cmd.mode == "rotate"
    assert cmd.twist.v == 0.0
    assert cmd.twist.w > 0.0
    assert cmd.heading_error == pytest.approx(math.pi / 2)
    # to the right: turns the other way
    ctrl2 = controller(use_lowpass=False, follow_path=False)
    ctrl2.set_goal((0.0, -3.0), None)
    cmd2 = step(ctrl2, Pose2D(0.0, 0.0, 0.0))
    assert cmd2.mode == "rotate" and cmd2.twist.v == 0.0 and cmd2.twist.w < 0.0


@pytest.mark.parametrize("e", [0.0, 0.2, 0.5, -0.7, 0.78])
def test_speed_scales_with_cos_of_the_heading_error(e: float) -> None:
    ctrl = controller(use_lowpass=False, follow_path=False, rotate_in_place_angle=0.785)
    ctrl.set_goal((5.0 * math.cos(e), 5.0 * math.sin(e)), None)  # far: full conic pull
    cmd = step(ctrl, Pose2D(0.0, 0.0, 0.0))
    assert cmd.mode == "apf"
    max_vel_x = min(ctrl.local.max_speed, ctrl.robot.max_vel_x)
    assert cmd.twist.v == pytest.approx(max_vel_x * math.cos(e), rel=1e-9)
    assert cmd.heading_error == pytest.approx(e, abs=1e-12)
    assert math.copysign(1.0, cmd.twist.w) == math.copysign(1.0, e) or e == 0.0


def test_just_above_the_rotate_angle_stops() -> None:
    ctrl = controller(use_lowpass=False, follow_path=False, rotate_in_place_angle=0.5)
    ctrl.set_goal((5.0 * math.cos(0.55), 5.0 * math.sin(0.55)), None)
    assert step(ctrl, Pose2D(0.0, 0.0, 0.0)).twist.v == 0.0


def test_max_speed_is_respected() -> None:
    rng = np.random.default_rng(0)
    for max_speed in (0.05, 0.1, 0.25):
        ctrl = controller(max_speed=max_speed, follow_path=False, final_approach_radius=0.0)
        ctrl.set_goal((3.0, 0.5), None)
        for _ in range(60):
            x, y = rng.uniform(-2, 2, size=2)
            pose = Pose2D(float(x), float(y), float(rng.uniform(-math.pi, math.pi)))
            pts = rng.uniform(-2, 2, size=(20, 2))
            cmd = step(ctrl, pose, pts=pts)
            assert 0.0 <= cmd.twist.v <= max_speed + 1e-12
            assert abs(cmd.twist.w) <= ctrl.robot.max_vel_theta + 1e-12


def test_robot_max_v_also_limits_the_speed() -> None:
    ctrl = ApfController(
        local(use_lowpass=False, follow_path=False, max_speed=0.5),
        dataclasses.replace(RobotParams(), max_vel_x=0.2),
    )
    ctrl.set_goal((5.0, 0.0), None)
    assert step(ctrl, Pose2D(0.0, 0.0, 0.0)).twist.v == pytest.approx(0.2)


def test_low_pass_formula_exact() -> None:
    """out_k = a * target_k + (1 - a) * out_{k-1}, for v and w, from rest."""
    a = 0.35
    raw = controller(use_lowpass=False, follow_path=False)
    filt = controller(use_lowpass=True, alpha=a, follow_path=False)
    for c in (raw, filt):
        c.set_goal((3.0, 1.5), None)
    pose = Pose2D(0.0, 0.0, 0.2)
    prev = Twist2D()
    for _ in range(6):
        target = step(raw, pose).twist
        out = step(filt, pose).twist
        assert out.v == pytest.approx(a * target.v + (1 - a) * prev.v, rel=1e-9, abs=1e-15)
        assert out.w == pytest.approx(a * target.w + (1 - a) * prev.w, rel=1e-9, abs=1e-15)
        prev = out
    assert prev.v > 0 and prev.w > 0


def test_low_pass_off_passes_the_target_through() -> None:
    ctrl = controller(use_lowpass=False, follow_path=False)
    ctrl.set_goal((5.0, 0.0), None)
    v1 = step(ctrl, Pose2D(0.0, 0.0, 0.0)).twist.v
    v2 = step(ctrl, Pose2D(0.0, 0.0, 0.0)).twist.v
    assert v1 == v2 == pytest.approx(0.25)


def test_follow_path_false_attracts_straight_to_the_goal() -> None:
    ctrl = controller(follow_path=False, use_lowpass=False)
    path = np.array([[0.0, 0.0], [0.0, 2.0], [3.0, 2.0]])  # a detour the APF must ignore
    ctrl.set_plan(path, goal=(3.0, 0.0))
    cmd = step(ctrl, Pose2D(0.0, 0.0, 0.0))
    np.testing.assert_allclose(cmd.lookahead_point, [3.0, 0.0])
    att = cmd.forces.attractive
    assert att[1] == pytest.approx(0.0, abs=1e-12) and att[0] > 0
    assert cmd.twist.v > 0 and cmd.mode == "apf"


def test_follow_path_true_attracts_to_the_path() -> None:
    ctrl = controller(follow_path=True, use_lowpass=False, lookahead=0.5)
    path = np.array([[0.0, 0.0], [0.0, 2.0], [3.0, 2.0]])
    ctrl.set_plan(path, goal=(3.0, 0.0))
    cmd = step(ctrl, Pose2D(0.0, 0.0, 0.0))
    np.testing.assert_allclose(cmd.lookahead_point, [0.0, 0.5])
    np.testing.assert_allclose(cmd.forces.attractive, [0.0, 1.5 * 0.5], atol=1e-12)
    assert cmd.mode == "rotate"  # path goes up, robot faces +x


def test_final_approach_inside_the_radius() -> None:
    ctrl = controller(use_lowpass=False, final_approach_radius=0.15, follow_path=False)
    ctrl.set_goal((1.0, 1.0), None)
    pose = Pose2D(1.0 - 0.1 * math.cos(0.3), 1.0 - 0.1 * math.sin(0.3), 0.0)
    # a wall point right behind the goal would stall a pure APF approach
    cmd = step(ctrl, pose, pts=np.array([[1.1, 1.0]]))
    assert cmd.mode == "final_approach"
    assert cmd.heading_error == pytest.approx(0.3)
    assert cmd.twist.v == pytest.approx(0.1 * math.cos(0.3))  # min(max_vel_x, d) cos e
    # outside the radius the APF runs
    far = step(ctrl, Pose2D(0.7, 1.0, 0.0))
    assert far.mode == "apf"
    # radius 0 disables it
    off = controller(use_lowpass=False, final_approach_radius=0.0, follow_path=False)
    off.set_goal((1.0, 1.0), None)
    assert step(off, pose).mode == "apf"


def test_align_yaw_after_the_position_is_reached() -> None:
    ctrl = controller(use_lowpass=False, follow_path=False)
    ctrl.set_goal((1.0, 1.0), 1.0)
    checker = GoalChecker(xy_goal_tolerance=0.1, yaw_goal_tolerance=0.25)
    assert step(ctrl, Pose2D(1.0, 1.0, 0.0), goal_checker=checker).mode != "align_yaw"
    assert not checker.is_goal_reached(Pose2D(1.0, 1.0, 0.0), np.array([1.0, 1.0]), 1.0)
    cmd = step(ctrl, Pose2D(1.0, 1.0, 0.0), goal_checker=checker)
    assert cmd.mode == "align_yaw"
    assert cmd.twist.v == 0.0 and cmd.twist.w > 0
    assert cmd.heading_error == pytest.approx(1.0)


def test_bang_bang_steering_without_the_pid() -> None:
    ctrl = controller(use_lowpass=False, use_pid=False, follow_path=False)
    ctrl.set_goal((3.0, 0.5), None)
    cmd = step(ctrl, Pose2D(0.0, 0.0, 0.0))
    assert cmd.twist.w == pytest.approx(ctrl.robot.max_vel_theta)


def test_forces_are_consistent() -> None:
    """total == clip(att + rep, max_force), att/rep match planner.control.apf, forces_at agrees."""
    ctrl = controller(use_lowpass=False, follow_path=False, max_force=1.0, goal_factor="off")
    goal = np.array([4.0, 0.3])
    ctrl.set_goal(goal, None)
    pose = Pose2D(0.0, 0.0, 0.0)
    pts = np.array([[0.15, 0.2], [0.3, -0.1], [-0.2, 0.25], [2.0, 2.0]])
    inc = 2 * math.pi / 360
    cmd = ctrl.compute_velocity_commands(
        pose, Twist2D(), None, dt=0.05, obstacle_points=pts, beam_increment=inc
    )
    lp = ctrl.local
    w = beam_weights(inc, len(pts))
    att = attractive_force(
        [0.0, 0.0], goal, k_att=lp.att_gain, conic_distance=lp.att_conic_distance
    )
    rep = repulsive_force([0.0, 0.0], pts, eta=lp.rep_gain, rho0=lp.rho0, weights=w)
    f = cmd.forces
    np.testing.assert_allclose(f.attractive, att, rtol=1e-12)
    np.testing.assert_allclose(f.repulsive, rep, rtol=1e-10)
    np.testing.assert_allclose(f.total, clip_norm(f.attractive + f.repulsive, 1.0), rtol=1e-12)
    assert np.hypot(*(f.attractive + f.repulsive)) > 1.0  # the clip is exercised
    assert np.hypot(*f.total) == pytest.approx(1.0)
    again = ctrl.forces_at(np.zeros(2), goal, pts, w)
    np.testing.assert_allclose(again.total, f.total, rtol=1e-10)
    # vectorised over positions: each row equals the single-point result
    grid = np.array([[0.0, 0.0], [1.0, 0.5], [-0.5, -0.5]])
    many = ctrl.forces_at(grid, goal, pts, w)
    assert many.total.shape == (3, 2)
    for i, xy in enumerate(grid):
        one = ctrl.forces_at(xy, goal, pts, w)
        np.testing.assert_allclose(many.total[i], one.total, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(many.repulsive[i], one.repulsive, rtol=1e-10, atol=1e-12)


def test_forces_with_goal_factor_use_the_goal() -> None:
    ctrl = controller(use_lowpass=False, follow_path=False, goal_factor="exp", alpha_goal=4.0)
    goal = np.array([0.3, 0.0])
    ctrl.set_goal(goal, None)
    pts = np.array([[0.45, 0.0]])
    w = np.ones(1)
    plain = repulsive_force(np.zeros(2), pts, eta=ctrl.local.rep_gain, rho0=ctrl.local.rho0)
    f = ctrl.forces_at(np.zeros(2), goal, pts, w)
    np.testing.assert_allclose(f.repulsive, plain * (1 - math.exp(-4.0 * 0.09)), rtol=1e-10)


def test_obstacle_on_the_left_steers_right() -> None:
    ctrl = controller(use_lowpass=False, follow_path=False, goal_factor="off")
    ctrl.set_goal((5.0, 0.0), None)
    pts = np.array([[0.1, 0.2], [0.2, 0.2], [0.0, 0.2]])
    cmd = step(ctrl, Pose2D(0.0, 0.0, 0.0), pts=pts)
    assert cmd.forces.repulsive[1] < 0  # pushed towards -y
    assert cmd.twist.w < 0  # turns right


def test_escape_ends_when_the_path_is_no_longer_followed() -> None:
    """Switching follow_path off during an escape must not leave the repulsion damped."""
    ctrl = controller(use_lowpass=False, goal_factor="off")
    ctrl.set_plan(np.array([[0.0, 0.0], [4.0, 0.0]]), goal=(4.0, 0.0))
    ctrl.boost_lookahead(t_now=0.0, duration=5.0, gain=2.0, rep_scale=0.3)
    pts = np.array([[0.2, 0.2]])
    during = step(ctrl, Pose2D(0.0, 0.0, 0.0), pts=pts)
    assert during.field is not None and during.field.rep_scale == 0.3
    ctrl.set_params(dataclasses.replace(ctrl.local, follow_path=False), ctrl.robot)
    after = step(ctrl, Pose2D(0.0, 0.0, 0.0), pts=pts)
    assert after.field is not None and after.field.rep_scale == 1.0
    assert np.hypot(*after.forces.repulsive) == pytest.approx(
        np.hypot(*during.forces.repulsive) / 0.3, rel=1e-9
    )


def test_lookahead_point_is_a_query_of_the_escape_state() -> None:
    ctrl = controller()
    ctrl.set_plan(np.array([[0.0, 0.0], [4.0, 0.0]]), goal=(4.0, 0.0))
    ctrl.boost_lookahead(t_now=0.0, duration=1.0, gain=3.0, rep_scale=0.5)
    before = (ctrl.lookahead_gain, ctrl.escape_rep_scale, ctrl.gain_until)
    ctrl.lookahead_point(Pose2D(0.0, 0.0, 0.0), t_now=5.0)
    assert (ctrl.lookahead_gain, ctrl.escape_rep_scale, ctrl.gain_until) == before
    assert ctrl.escaping(0.5) and not ctrl.escaping(5.0)


def test_the_command_carries_the_applied_field() -> None:
    """Evaluating the command's field at the robot gives the applied forces exactly."""
    ctrl = controller(goal_factor="exp", adaptive_rho0=True)
    path = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]])
    ctrl.set_plan(path, goal=(4.0, 0.0), clearance=np.array([0.2, 0.2, 0.2]))
    ctrl.boost_lookahead(t_now=0.0, duration=2.0, gain=2.0, rep_scale=0.3)
    pts = np.array([[0.3, 0.15], [0.25, -0.2]])
    inc = 2 * math.pi / 360
    cmd = step(ctrl, Pose2D(0.0, 0.0, 0.0), pts=pts)
    f = cmd.field
    assert f is not None
    assert f.rho0 == pytest.approx(0.2) and f.rep_scale == 0.3
    assert f.conic_distance == pytest.approx(2.0 * ctrl.local.att_conic_distance)
    w = beam_weights(inc, len(pts))
    again = field_forces(np.zeros(2), cmd.lookahead_point, pts, w, f)
    np.testing.assert_array_equal(again.total, cmd.forces.total)
    many = field_forces(np.zeros((1, 2)), cmd.lookahead_point, pts, w, f)
    np.testing.assert_allclose(many.total[0], cmd.forces.total, rtol=1e-10, atol=1e-12)


def test_the_lowpass_starts_from_the_measured_velocity_after_a_reset() -> None:
    ctrl = controller(use_lowpass=True, alpha=0.5, follow_path=False)
    ctrl.set_goal((5.0, 0.0), None)
    ctrl.reset()
    moving = ctrl.compute_velocity_commands(
        Pose2D(0.0, 0.0, 0.0), Twist2D(0.2, 0.0), None, dt=0.05, obstacle_points=np.zeros((0, 2))
    )
    ctrl.reset()
    still = ctrl.compute_velocity_commands(
        Pose2D(0.0, 0.0, 0.0), Twist2D(0.0, 0.0), None, dt=0.05, obstacle_points=np.zeros((0, 2))
    )
    assert moving.twist.v == pytest.approx(still.twist.v + 0.5 * 0.2)


@pytest.mark.parametrize("scaled", [True, False])
def test_the_lookahead_scales_with_the_speed(scaled: bool) -> None:
    """With ``use_velocity_scaled_lookahead_dist`` the carrot is the distance driven in
    ``lookahead_time`` at the measured speed, within [min, max] (Nav2 RPP); the pull the
    speed is normalised by follows it, so a robot starting from rest is not held slow."""
    lp = local(
        lookahead=0.5,
        use_velocity_scaled_lookahead_dist=scaled,
        lookahead_time=1.0,
        min_lookahead_dist=0.3,
        max_lookahead_dist=1.2,
        visible_lookahead=False,
        max_speed=2.0,
    )
    ctrl = ApfController(lp, RobotParams(max_vel_x=2.0))
    path = np.array([[0.0, 0.0], [5.0, 0.0]])
    for v, want in ((0.0, 0.3), (0.8, 0.8), (2.0, 1.2)):
        ctrl.reset()
        ctrl.set_plan(path, goal=(5.0, 0.0))
        cmd = ctrl.compute_velocity_commands(
            Pose2D(0.0, 0.0, 0.0),
            Twist2D(v, 0.0),
            None,
            dt=0.05,
            obstacle_points=np.zeros((0, 2)),
        )
        expect = want if scaled else 0.5
        assert ctrl.carrot_distance == pytest.approx(expect)
        assert cmd.lookahead_point[0] == pytest.approx(expect)
        # free space: the target speed is the top speed whatever the lookahead
        v_t = (cmd.twist.v - 0.6 * v) / 0.4
        assert v_t == pytest.approx(2.0)


def test_a_reversed_lookahead_range_is_refused_naming_both_keys() -> None:
    """min_lookahead_dist above max_lookahead_dist would quietly pin the carrot at the
    minimum: the tree refuses it in one line (sliders, CLI and YAML alike)."""
    from planner.config.params import Params, with_values
    from planner.errors import ParameterError

    with pytest.raises(ParameterError, match="min_lookahead_dist .* must not exceed .*max_") as e:
        with_values(
            Params(), {"apf_local.min_lookahead_dist": 1.5, "apf_local.max_lookahead_dist": 0.3}
        )
    assert "\n" not in str(e.value)
    ok = with_values(
        Params(), {"apf_local.min_lookahead_dist": 0.4, "apf_local.max_lookahead_dist": 0.4}
    )
    assert ok.local_planner.min_lookahead_dist == ok.local_planner.max_lookahead_dist == 0.4


@pytest.mark.parametrize("visible", [True, False])
def test_the_carrot_is_not_past_a_corner(visible: bool) -> None:
    """The path turns left around a block whose corner is at (0.5, 0.15): the lookahead
    point 0.8 m along lies past the corner, and aiming at it would cut across the block.
    With ``visible_lookahead`` the robot aims at the farthest path point it reaches in a
    straight line (pushed out to the lookahead's distance for the pull's strength)."""
    ctrl = controller(lookahead=0.8, visible_lookahead=visible)
    path = np.array([[0.0, 0.0], [0.7, 0.0], [0.7, 1.0]])
    ctrl.set_plan(path, goal=(0.7, 1.0))
    block = np.array([[x, y] for x in np.linspace(0.3, 0.5, 9) for y in np.linspace(0.15, 0.6, 10)])
    target = ctrl.lookahead_point(Pose2D(0.0, 0.0, 0.0), 0.0, block)
    tr = ctrl.tracker
    assert tr is not None
    full = tr.point_at(0.8)
    if not visible:
        assert np.allclose(target, full) and ctrl.carrot_distance == pytest.approx(0.8)
        return
    assert ctrl.carrot_distance < 0.8
    aim = target / np.hypot(*target)
    # the straight line along the aim keeps the body off the block
    for d in np.linspace(0.0, np.hypot(*full), 40):
        q = aim * d
        if d <= np.hypot(*tr.point_at(ctrl.carrot_distance)):
            assert np.min(np.hypot(*(block - q).T)) > ctrl.body_radius
    assert np.hypot(*target) == pytest.approx(np.hypot(*full))

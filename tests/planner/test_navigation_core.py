"""Tests for planner.navigation: the one core the simulator and the ROS nodes both run."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from planner.config.params import GlobalPlannerParams, Params, default_params
from planner.control.path_tracker import PathTracker
from planner.navigation.clearance import StaticClearance
from planner.navigation.global_navigator import GlobalNavigator, trap_discs
from planner.navigation.local_navigator import LocalNavigator
from planner.navigation.observed import observed_grid
from planner.navigation.replan import ReplanPolicy, path_blocked
from planner.types import LaserScan, Pose2D, Twist2D
from planner.world.geometry import distance_to_cells
from planner.world.grid import OccupancyGrid

RES = 0.05


def open_grid(w: int = 80, h: int = 40) -> OccupancyGrid:
    data = np.zeros((h, w), np.int8)
    data[0, :] = data[-1, :] = 100
    data[:, 0] = data[:, -1] = 100
    return OccupancyGrid(data, resolution=RES)


def with_sections(p: Params, **sections: dict[str, object]) -> Params:
    return dataclasses.replace(
        p, **{k: dataclasses.replace(getattr(p, k), **v) for k, v in sections.items()}
    )


class Events(list[tuple[str, str, str]]):
    def __call__(self, kind: str, reason: str, message: str) -> None:
        self.append((kind, reason, message))

    def kinds(self) -> list[tuple[str, str]]:
        return [(k, r) for k, r, _ in self]


# ---------------------------------------------------------------------------- replan policy


def test_events_replan_at_once_requests_wait_for_the_throttle() -> None:
    gp = GlobalPlannerParams(min_replan_interval=1.5, planner_frequency=0.0)
    pol = ReplanPolicy()
    never = lambda: False  # noqa: E731
    pol.planned(10.0)
    pol.request("stuck")
    assert pol.due(10.5, gp, blocked=never) is None  # throttled
    assert pol.due(11.6, gp, blocked=never) == "stuck"
    assert pol.pending is None
    pol.planned(11.6)
    for reason in ("goal_changed", "params", "map"):
        pol.request(reason)
        assert pol.due(11.7, gp, blocked=never) == reason  # no throttle for events


def test_forced_request_replaces_the_pending_one_and_lifts_the_throttle() -> None:
    pol = ReplanPolicy()
    pol.planned(1.0)
    pol.request("stuck")
    pol.request("blocked")  # not forced: the first stays
    assert pol.pending == "stuck"
    pol.request("goal_changed", force=True)
    assert pol.pending == "goal_changed" and pol.last_replan_t == -math.inf


def test_periodic_and_blocked_replans_respect_the_interval() -> None:
    pol = ReplanPolicy()
    periodic = GlobalPlannerParams(planner_frequency=10.0, min_replan_interval=1.0)
    pol.planned(0.0)
    assert pol.due(0.5, periodic, blocked=lambda: True) is None
    assert pol.due(1.0, periodic, blocked=lambda: True) == "periodic"
    asked: list[float] = []
    blocked = GlobalPlannerParams(planner_frequency=0.0, min_replan_interval=1.0)
    pol.planned(0.0)
    assert pol.due(0.5, blocked, blocked=lambda: asked.append(0.5) or True) is None
    assert asked == []  # the laser check is not even run inside the interval
    assert pol.due(1.2, blocked, blocked=lambda: True) == "blocked"
    off = dataclasses.replace(blocked, replan_on_block=False)
    assert pol.due(5.0, off, blocked=lambda: True) is None


def test_path_blocked_looks_only_at_the_path_ahead() -> None:
    tr = PathTracker(np.array([[0.0, 0.0], [10.0, 0.0]]))
    tr.update((3.0, 0.0), window=5.0)
    on_path_ahead = np.array([[4.0, 0.05]])
    behind = np.array([[1.0, 0.0]])
    too_far = np.array([[6.5, 0.0]])
    beside = np.array([[4.0, 0.5]])
    kw = {"horizon": 3.0, "radius": 0.2}
    assert path_blocked(tr, on_path_ahead, **kw)
    assert not path_blocked(tr, behind, **kw)
    assert not path_blocked(tr, too_far, **kw)
    assert not path_blocked(tr, beside, **kw)
    assert not path_blocked(None, on_path_ahead, **kw)
    assert not path_blocked(tr, np.zeros((0, 2)), **kw)


# ---------------------------------------------------------------------------- observed map


def test_observed_grid_marks_points_and_discs_but_not_the_robot_cell() -> None:
    grid = open_grid()
    out = observed_grid(
        grid, np.array([[1.02, 1.02]]), discs=[(2.0, 1.0, 0.1)], keep_xy=(1.02, 1.02)
    )
    assert out.data[20, 20] == 0  # the point under the robot is not marked
    centres = grid.geometry.grid_to_world(*np.meshgrid(np.arange(80), np.arange(40)))
    inside = np.hypot(centres[..., 0] - 2.0, centres[..., 1] - 1.0) <= 0.1
    assert np.all(out.data[inside] == 100)
    changed = (out.data != grid.data) & ~inside
    assert not changed.any()
    assert observed_grid(grid, None) is grid


# ---------------------------------------------------------------------------- clearance


def test_static_clearance_is_the_distance_to_the_nearest_lethal_square() -> None:
    rng = np.random.default_rng(3)
    data = np.where(rng.random((30, 30)) < 0.05, 100, 0).astype(np.int8)
    grid = OccupancyGrid(data, resolution=0.1, origin=(-1.0, 0.5, 0.0))
    sc = StaticClearance(grid, lethal_threshold=65)
    iy, ix = np.nonzero(sc.occupied)
    for _ in range(60):
        p = grid.geometry.grid_to_world(0, 0) + rng.random(2) * 2.8
        x0 = -1.0 + ix * 0.1
        y0 = 0.5 + iy * 0.1
        dx = np.maximum(np.maximum(x0 - p[0], p[0] - (x0 + 0.1)), 0.0)
        dy = np.maximum(np.maximum(y0 - p[1], p[1] - (y0 + 0.1)), 0.0)
        brute = float(np.min(np.hypot(dx, dy)))
        got = sc.at(p, window=0.6)
        if brute <= 0.6:
            assert got == pytest.approx(brute, abs=1e-9)
        else:
            assert 0.6 <= got <= brute + 1e-9  # a lower bound beyond the window
    assert sc.at((-5.0, -5.0), window=0.6) == 0.0  # outside the map touches a wall


def _clearance_reference(sc: StaticClearance, x: float, y: float, window: float) -> float:
    """StaticClearance.at as it was written in Python before it was compiled."""
    geo = sc.grid.geometry
    res = geo.resolution
    fx = (x - geo.origin_x) / res
    fy = (y - geo.origin_y) / res
    cx, cy = int(math.floor(fx)), int(math.floor(fy))
    if not (0 <= cx < geo.width and 0 <= cy < geo.height):
        return 0.0
    r = int(math.ceil(window / res)) + 1
    d = float(distance_to_cells(sc.occupied, fx, fy, r)) * res
    if d <= window:
        return d
    return max(window, float(sc.distance[cy, cx]) - res)


def test_the_compiled_clearance_is_the_python_one_bit_for_bit() -> None:
    """Random maps, points in, on the edge of and outside the map, and windows; a
    non-finite point reads 0 (outside the map) instead of raising."""
    rng = np.random.default_rng(8)
    for _ in range(30):
        h, w = int(rng.integers(5, 40)), int(rng.integers(5, 40))
        data = np.where(rng.random((h, w)) < rng.uniform(0.0, 0.2), 100, 0).astype(np.int8)
        res = float(rng.choice([0.05, 0.1, 0.25]))
        grid = OccupancyGrid(data, resolution=res, origin=(float(rng.normal()), 0.5, 0.0))
        sc = StaticClearance(grid, lethal_threshold=65)
        ox, oy = grid.geometry.origin_x, grid.geometry.origin_y
        for _ in range(40):
            x = ox + float(rng.uniform(-0.2, 1.2)) * w * res
            y = oy + float(rng.uniform(-0.2, 1.2)) * h * res
            if rng.random() < 0.1:  # exactly on a cell boundary or the map's edge
                x = ox + int(rng.integers(0, w + 1)) * res
            window = float(rng.uniform(0.0, 1.0))
            got = sc.at((x, y), window)
            assert got == _clearance_reference(sc, x, y, window), (x, y, window)
        for bad in ((math.nan, 1.0), (1.0, math.inf), (-math.inf, math.nan)):
            assert sc.at(bad, 0.5) == 0.0


def test_clearance_along_a_path_is_the_centre_distance_less_half_a_cell() -> None:
    grid = open_grid()
    sc = StaticClearance(grid, lethal_threshold=65)
    path = np.array([[1.0, 1.0], [2.0, 1.0]])
    ix, iy = grid.world_to_grid(path)
    np.testing.assert_allclose(sc.along(path), sc.distance[iy, ix] - 0.5 * RES)


# ---------------------------------------------------------------------------- global navigator


def test_stuck_marks_traps_ahead_only_with_mark_traps() -> None:
    tr = PathTracker(np.array([[0.5, 1.0], [3.5, 1.0]]))
    tr.update((1.0, 1.0), window=2.0)
    for mark in (True, False):
        p = with_sections(default_params(), recovery={"mark_traps": mark, "trap_radius": 0.2})
        ev = Events()
        nav = GlobalNavigator(open_grid(), p, on_event=ev)
        nav.set_goal(np.array([3.5, 1.0]), None)
        nav.report_stuck(tr)
        assert nav.policy.pending in ("goal_changed", "stuck")
        if mark:
            assert nav.virtual_obstacles == trap_discs(tr, 0.2)
            assert [d[0] for d in nav.virtual_obstacles] == pytest.approx([1.1, 1.3])
            assert ("escape", "trap") in ev.kinds()
        else:
            assert nav.virtual_obstacles == [] and ev == []


@pytest.mark.parametrize("only_blocked", [True, False])
def test_a_gap_the_body_fits_through_is_no_trap(only_blocked: bool) -> None:
    """Stuck in front of a gap 0.41 m wide (10 cm to spare each side) that the path goes
    through: with ``traps_only_when_blocked`` no trap closes the gap; a wall across the path
    is still marked. Off: both are marked."""
    tr = PathTracker(np.array([[0.5, 1.0], [3.5, 1.0]]))
    tr.update((1.0, 1.0), window=2.0)
    xs = np.linspace(1.0, 1.8, 17)
    gap = np.concatenate([np.stack([xs, 1.205 + 0 * xs], 1), np.stack([xs, 0.795 + 0 * xs], 1)])
    wall = np.stack([np.full(9, 1.3), np.linspace(0.8, 1.2, 9)], 1)
    p = with_sections(
        default_params(), recovery={"trap_radius": 0.2, "traps_only_when_blocked": only_blocked}
    )
    for hits, blocked in ((gap, False), (np.concatenate([gap, wall]), True)):
        ev = Events()
        nav = GlobalNavigator(open_grid(), p, on_event=ev)
        nav.set_goal(np.array([3.5, 1.0]), None)
        nav.report_stuck(tr, hits)
        assert nav.policy.pending in ("goal_changed", "stuck")
        marked = blocked or not only_blocked
        assert (nav.virtual_obstacles == trap_discs(tr, 0.2)) == marked
        assert (("escape", "no_trap") in ev.kinds()) == (not marked)


def test_traps_that_close_every_way_are_forgotten() -> None:
    # A corridor one way only: a trap across it leaves no path, so the navigator plans again
    # without the traps (and says so).
    data = np.full((20, 80), 100, np.int8)
    data[5:15, 1:79] = 0
    grid = OccupancyGrid(data, resolution=RES)
    p = with_sections(default_params(), recovery={"trap_radius": 0.4})
    ev = Events()
    nav = GlobalNavigator(grid, p, on_event=ev)
    start = Pose2D(0.3, 0.5, 0.0)
    nav.set_goal(np.array([3.7, 0.5]), None)
    first = nav.update(0.0, start, None, progress=None)
    assert first is not None and first.plan is not None
    tr = PathTracker(first.plan.path)
    tr.update((1.5, 0.5), window=2.0)
    nav.report_stuck(tr)
    assert nav.virtual_obstacles
    out = nav.update(10.0, Pose2D(1.5, 0.5, 0.0), np.zeros((0, 2)), progress=tr)
    assert out is not None and out.reason == "stuck" and out.plan is not None
    assert ("escape", "traps_cleared") in ev.kinds() and nav.virtual_obstacles == []
    assert nav.replans == 1 and ev.kinds()[-1] == ("replan", "stuck")


def test_parameter_changes_rebuild_only_what_they_affect() -> None:
    p = default_params()
    nav = GlobalNavigator(open_grid(), p)
    nav.set_goal(np.array([3.0, 1.0]), None)
    nav.update(0.0, Pose2D(0.5, 1.0, 0.0), None, progress=None)
    v = nav.costmap_version
    local_only = with_sections(p, local_planner={"att_gain": 2.0})
    assert nav.set_params(local_only) == {"local_planner"}
    assert nav.costmap_version == v and nav.policy.pending is None
    weight = with_sections(local_only, global_planner={"weight": 1.5})
    nav.set_params(weight)
    assert nav.costmap_version == v and nav.policy.pending == "params"
    assert nav.planner.options.weight == 1.5
    nav.policy.pending = None
    wider = with_sections(weight, costmap={"inflation_radius": 0.8})
    nav.set_params(wider)
    assert nav.costmap_version == v + 1 and nav.policy.pending == "params"


# ---------------------------------------------------------------------------- local navigator


def empty_scan(t: float) -> LaserScan:
    return LaserScan(-math.pi, math.pi, math.pi / 2, 0.1, 3.5, np.full(4, np.inf), stamp=t)


def test_commands_respect_the_acceleration_limits_from_the_measured_velocity() -> None:
    p = with_sections(
        default_params(), robot={"acc_lim_x": 0.5, "acc_lim_theta": 1.0}, local_planner={}
    )
    nav = LocalNavigator(p)
    nav.set_goal(np.array([3.0, 1.5]), None)
    nav.set_plan(np.array([[0.0, 0.0], [3.0, 1.5]]))
    cmd = nav.compute(Pose2D(0.0, 0.0, 0.0), Twist2D(), empty_scan(0.0), hits=None, t=0.0)
    dt = p.local_planner.dt
    assert 0.0 < cmd.twist.v <= 0.5 * dt + 1e-12
    assert abs(cmd.twist.w) <= 1.0 * dt + 1e-12
    fast = nav.compute(
        Pose2D(0.0, 0.0, 0.0), Twist2D(0.2, 0.0), empty_scan(0.05), hits=None, t=0.05, dt=0.1
    )
    decel = p.robot.decel_lim_x
    assert 0.2 - decel * 0.1 - 1e-12 <= fast.twist.v <= 0.2 + 0.5 * 0.1 + 1e-12
    assert fast.twist.v < 0.2  # the controller asks for less than 0.2: decelerating
    slow = dataclasses.replace(p, robot=dataclasses.replace(p.robot, decel_lim_x=0.1))
    nav.set_params(slow)
    again = nav.compute(
        Pose2D(0.0, 0.0, 0.0), Twist2D(0.2, 0.0), empty_scan(0.1), hits=None, t=0.1, dt=0.1
    )
    assert again.twist.v == pytest.approx(0.2 - 0.1 * 0.1)


def test_stuck_escapes_then_gives_up_and_progress_is_reported_once() -> None:
    p = with_sections(
        default_params(),
        recovery={"stuck_time": 1.0, "max_stuck_replans": 2, "movement_time_allowance": 2.0},
    )
    ev = Events()
    nav = LocalNavigator(p, on_event=ev)
    nav.set_goal(np.array([3.0, 1.0]), None)
    nav.set_plan(np.array([[0.5, 1.0], [3.0, 1.0]]))
    here = Pose2D(0.5, 1.0, 0.0)
    states = []
    progress = []
    for k in range(60):
        t = 0.05 * k
        states.append(nav.check_stuck(t, here, 0.0))
        progress.append(nav.check_progress(t, here))
        if states[-1] == "gave_up":
            break
    assert states.count("stuck") == 1 and states[-1] == "gave_up"
    assert nav.controller.escaping(1.05) and nav.stuck_events == 2
    assert ev.kinds()[:2] == [("stuck", ""), ("escape", "lookahead")]
    assert progress[-1] is False and [k for k, _ in ev.kinds()].count("no_progress") == 1
    nav.set_goal(np.array([2.0, 1.0]), None)
    assert nav.stuck_events == 0


def test_the_plan_is_followed_only_with_follow_path() -> None:
    path = np.array([[0.5, 1.0], [3.0, 1.0]])
    for follow in (True, False):
        p = with_sections(default_params(), local_planner={"follow_path": follow})
        nav = LocalNavigator(p, clearance=StaticClearance(open_grid(), lethal_threshold=65))
        nav.set_goal(np.array([3.0, 1.0]), None)
        nav.set_plan(path)
        assert (nav.progress is not None) is follow
        if follow:
            assert nav.controller.path_clearance is not None

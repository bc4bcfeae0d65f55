"""Tests for planner.sim.simulator: determinism, snapshots, live changes, statuses, clearance."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from planner.config.params import Params, with_value, with_values
from planner.errors import ParameterError, StartOutsideMapBounds
from planner.sim.scenario import Scenario, load_scenario
from planner.sim.simulator import TERMINAL, Simulator, with_seed
from planner.types import Pose2D
from planner.world.grid import OccupancyGrid
from planner.world.obstacles import DynamicObstacleSpec

SCEN = Path(__file__).resolve().parents[2] / "maps" / "scenarios"
RES = 0.05


@pytest.fixture(scope="module")
def wall_goal() -> Scenario:
    return load_scenario(SCEN / "wall_goal.yaml")


def room(
    w_m: float = 4.0, h_m: float = 3.0, blocks: tuple[tuple[float, float, float, float], ...] = ()
) -> OccupancyGrid:
    """A walled room (one-cell border) with solid rectangles ``(x0, y0, x1, y1)`` in metres."""
    w, h = round(w_m / RES), round(h_m / RES)
    occ = np.zeros((h, w), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    for x0, y0, x1, y1 in blocks:
        occ[round(y0 / RES) : round(y1 / RES), round(x0 / RES) : round(x1 / RES)] = True
    return OccupancyGrid.from_bool(occ, resolution=RES)


def events_of(sim: Simulator, kind: str) -> list[tuple[str, str]]:
    return [(e.kind, e.reason) for e in sim.events if e.kind == kind]


# ------------------------------------------------------------------------------ determinism


def test_same_scenario_and_seed_give_identical_runs(wall_goal: Scenario) -> None:
    a = wall_goal.make_simulator()
    b = wall_goal.make_simulator()
    ma, mb = a.run(), b.run()
    assert ma.status == "reached"
    assert ma == mb
    ta, tb = a.snapshot.trajectory, b.snapshot.trajectory
    assert ta.shape == tb.shape and ta.shape[0] == a.k + 1
    assert np.array_equal(ta, tb)
    assert np.array_equal(a.log.view(), b.log.view())


def test_reset_replays_the_same_run(wall_goal: Scenario) -> None:
    sim = wall_goal.make_simulator()
    sim.run(max_steps=80)
    first = sim.log.view().copy()
    sim.run()
    sim.reset()
    assert sim.t == 0.0 and sim.k == 0 and sim.status == "planning"
    assert sim.snapshot.trajectory.shape == (1, 2)
    sim.run(max_steps=80)
    assert np.array_equal(sim.log.view(), first)


def test_other_seed_changes_the_laser_noise_but_still_succeeds(wall_goal: Scenario) -> None:
    a = wall_goal.make_simulator(seed=0)
    b = wall_goal.make_simulator(seed=1)
    a.step()
    b.step()
    assert a.scan is not None and b.scan is not None
    ra, rb = a.scan.ranges, b.scan.ranges
    finite = np.isfinite(ra) & np.isfinite(rb)
    assert finite.sum() > 100
    assert not np.array_equal(ra[finite], rb[finite])
    # noise_std is 0.01 m: the ranges differ by noise, not by anything systematic
    assert float(np.max(np.abs(ra[finite] - rb[finite]))) < 0.1
    assert b.run().status == "reached"
    assert a.run().status == "reached"
    assert not np.array_equal(a.log.view(), b.log.view())


def test_with_seed() -> None:
    p = with_seed(Params(), 7)
    assert p.simulation.seed == 7
    assert dataclasses.replace(p, simulation=Params().simulation) == Params()


# -------------------------------------------------------------------------------- snapshots


def test_snapshot_arrays_are_read_only(wall_goal: Scenario) -> None:
    sim = wall_goal.make_simulator()
    for _ in range(5):
        sim.step()
    snap = sim.snapshot
    assert snap.status == "running" and snap.step == 5
    assert snap.t == pytest.approx(5 * sim.params.local_planner.dt)
    arrays = {
        "path": snap.path,
        "trajectory": snap.trajectory,
        "lookahead": snap.lookahead,
        "obstacles_xy": snap.obstacles_xy,
        "obstacles_r": snap.obstacles_r,
    }
    assert snap.scan is not None
    arrays["scan.ranges"] = snap.scan.ranges
    assert snap.path.shape[0] >= 2
    for name, arr in arrays.items():
        assert not arr.flags.writeable, name
        if arr.size:
            with pytest.raises(ValueError):
                arr.flat[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(snap, "t", 1.0)  # noqa: B010 - the frozen dataclass must refuse


def test_an_old_snapshot_does_not_change(wall_goal: Scenario) -> None:
    sc = wall_goal.with_changes(params=with_value(wall_goal.params, "simulation.time_limit", 200.0))
    sim = sc.make_simulator()
    for _ in range(10):
        sim.step()
    snap = sim.snapshot
    assert sim.snapshot is snap  # cached until the next step
    saved = {
        "t": snap.t,
        "pose": snap.pose,
        "trajectory": snap.trajectory.copy(),
        "path": snap.path.copy(),
        "lookahead": snap.lookahead.copy(),
        "distance": snap.distance,
        "events": snap.events,
    }
    sim.step()
    assert sim.snapshot is not snap
    sim.set_goal((1.5, 3.0))  # a replan replaces the path
    sim.run()
    assert sim.status == "reached"
    assert snap.t == saved["t"] and snap.pose == saved["pose"]
    assert np.array_equal(snap.trajectory, saved["trajectory"])
    assert np.array_equal(snap.path, saved["path"])
    assert np.array_equal(snap.lookahead, saved["lookahead"])
    assert snap.distance == saved["distance"] and snap.events == saved["events"]
    assert sim.snapshot.trajectory.shape[0] > snap.trajectory.shape[0]


def test_snapshot_survives_log_growth() -> None:
    """The log's buffer is reallocated after 1024 rows; earlier views keep their values."""
    grid = room(6.0, 2.0)
    p = with_values(Params(), {"simulation.time_limit": 300.0})
    sim = Simulator(grid, start=Pose2D(0.5, 1.0, 0.0), goal=(5.5, 1.0), params=p)
    sim.run(max_steps=200)
    snap = sim.snapshot
    saved = snap.trajectory.copy()
    goals = [(0.5, 1.0), (5.5, 1.0)]
    for i in range(6):
        if sim.log.n > 1100:
            break
        sim.set_goal(goals[i % 2])
        sim.run()
    assert sim.log.n > 1024  # the buffer did grow
    assert np.array_equal(snap.trajectory, saved)


# ------------------------------------------------------------------------- live parameters


def test_local_params_do_not_rebuild_the_costmap(wall_goal: Scenario) -> None:
    sim = wall_goal.make_simulator()
    for _ in range(5):
        sim.step()
    v0 = sim.snapshot.costmap_version
    costmap, plan_version = sim.costmap, sim.plan_version
    changed = sim.set_params(with_value(sim.params, "apf_local.att_gain", 2.0))
    assert changed == {"local_planner"}
    assert sim.controller.local.att_gain == 2.0
    for _ in range(5):
        sim.step()
    assert sim.snapshot.costmap_version == v0
    assert sim.costmap is costmap
    assert sim.plan_version == plan_version  # no replan either
    assert ("params", "local_planner") in events_of(sim, "params")
    # the same values again change nothing
    assert sim.set_params(sim.params) == set()


def test_inflation_radius_rebuilds_the_costmap_and_replans(wall_goal: Scenario) -> None:
    sim = wall_goal.make_simulator()
    for _ in range(5):
        sim.step()
    v0 = sim.snapshot.costmap_version
    old = sim.costmap
    changed = sim.set_params(with_value(sim.params, "inflation_layer.inflation_radius", 0.8))
    assert changed == {"costmap"}
    assert sim.costmap is not old
    sim.step()
    snap = sim.snapshot
    assert snap.costmap_version == v0 + 1
    assert ("replan", "params") in events_of(sim, "replan")
    assert snap.replans == 1
    assert sim.run().status == "reached"


def test_global_planner_params_replan_without_a_new_costmap(wall_goal: Scenario) -> None:
    sim = wall_goal.make_simulator()
    for _ in range(5):
        sim.step()
    v0 = sim.snapshot.costmap_version
    sim.set_params(with_value(sim.params, "astar_global.weight", 1.0))
    sim.step()
    assert sim.snapshot.costmap_version == v0
    assert ("replan", "params") in events_of(sim, "replan")


def test_invalid_params_are_rejected(wall_goal: Scenario) -> None:
    sim = wall_goal.make_simulator()
    bad = dataclasses.replace(
        sim.params, local_planner=dataclasses.replace(sim.params.local_planner, att_gain=math.nan)
    )
    with pytest.raises(ParameterError, match="att_gain"):
        sim.set_params(bad)
    with pytest.raises(ParameterError, match="att_gain"):
        wall_goal.make_simulator(params=bad)
    assert sim.params == wall_goal.params


# ------------------------------------------------------------------------------------ goals


def test_set_goal_mid_run_replans_and_reaches_the_new_goal(wall_goal: Scenario) -> None:
    sim = wall_goal.make_simulator()
    for _ in range(100):
        sim.step()
    assert sim.status == "running"
    sim.set_goal((1.5, 3.0))
    assert sim.snapshot.goal == (1.5, 3.0)
    sim.step()
    assert ("goal_changed", "") in events_of(sim, "goal_changed")
    # a new goal is planned, not counted as a replan (a goal drag is not 49 replans)
    assert ("plan", "goal_changed") in events_of(sim, "plan")
    assert sim.replans == 0
    m = sim.run()
    assert m.status == "reached"
    pose = sim.robot.pose
    assert math.hypot(pose.x - 1.5, pose.y - 3.0) <= sim.params.local_planner.xy_goal_tolerance


def test_set_goal_after_reaching_revives_the_run(wall_goal: Scenario) -> None:
    sim = wall_goal.make_simulator()
    assert sim.run().status == "reached"
    sim.set_goal((2.0, 1.0))
    assert sim.status == "running"
    assert sim.run().status == "reached"
    assert math.hypot(sim.robot.pose.x - 2.0, sim.robot.pose.y - 1.0) <= 0.1


def test_goal_inside_a_wall_is_no_path() -> None:
    grid = room(blocks=((2.5, 1.0, 3.5, 2.0),))
    sim = Simulator(grid, start=Pose2D(0.6, 1.5, 0.0), goal=(3.0, 1.5), params=Params())
    sim.run(max_steps=5)
    assert sim.status == "no_path"
    assert sim.done
    assert sim.message.startswith("GoalOccupied")
    assert "goal (3.000, 1.500)" in sim.message and "goal_tolerance" in sim.message
    assert sim.k == 0  # nothing moved
    assert ("status", "no_path") in events_of(sim, "status")


def test_unreachable_goal_in_an_enclosed_region_is_no_path() -> None:
    ring = ((2.2, 0.8, 3.6, 0.9), (2.2, 2.1, 3.6, 2.2), (2.2, 0.8, 2.3, 2.2), (3.5, 0.8, 3.6, 2.2))
    grid = room(blocks=ring)
    sim = Simulator(grid, start=Pose2D(0.6, 1.5, 0.0), goal=(2.9, 1.5), params=Params())
    sim.run(max_steps=5)
    assert sim.status == "no_path"
    assert sim.message.startswith("NoValidPathCouldBeFound")


def test_start_outside_the_map_is_a_clear_error() -> None:
    with pytest.raises(StartOutsideMapBounds, match=r"start \(-1, 1.5\) is outside the map"):
        Simulator(room(), start=Pose2D(-1.0, 1.5, 0.0), goal=(2.0, 1.5), params=Params())
    sim = Simulator(room(), start=Pose2D(0.6, 1.5, 0.0), goal=(2.0, 1.5), params=Params())
    with pytest.raises(StartOutsideMapBounds):
        sim.set_start(Pose2D(math.nan, 1.0, 0.0))
    assert sim.start == Pose2D(0.6, 1.5, 0.0)  # unchanged


def test_goal_outside_the_map_is_a_clear_error() -> None:
    sim = Simulator(room(), start=Pose2D(0.6, 1.5, 0.0), goal=(9.0, 1.5), params=Params())
    sim.run(max_steps=5)
    assert sim.status == "no_path"
    assert sim.message.startswith("GoalOutsideMapBounds")


@pytest.mark.parametrize("goal", [(1.0,), (1.0, 2.0, 3.0, 4.0), (math.nan, 1.0), (1.0, math.inf)])
def test_bad_goal_shapes_raise(goal: tuple[float, ...]) -> None:
    with pytest.raises(ValueError, match="goal"):
        Simulator(room(), start=Pose2D(0.6, 1.5, 0.0), goal=goal, params=Params())


def test_goal_with_yaw_is_aligned() -> None:
    sim = Simulator(room(), start=Pose2D(0.6, 1.5, 0.0), goal=(2.5, 1.5, 1.5), params=Params())
    assert sim.run().status == "reached"
    assert abs(sim.robot.pose.theta - 1.5) <= sim.params.local_planner.yaw_goal_tolerance


# ------------------------------------------------------------------------- terminal statuses


def test_collision_with_a_dynamic_obstacle() -> None:
    """A disc driven fast into the robot: status collision, counted once, run stops."""
    fast = DynamicObstacleSpec(0.2, ((3.5, 1.5), (0.3, 1.5)), speed=1.0, loop=False)
    sim = Simulator(
        room(), start=Pose2D(0.8, 1.5, 0.0), goal=(3.0, 1.5), params=Params(), obstacles=[fast]
    )
    m = sim.run(max_steps=200)
    assert m.status == "collision"
    assert m.collisions == 1
    assert sim.message.startswith("collision at")
    assert not m.success and m.time_to_goal is None
    assert sim.snapshot.clearance < 0.0
    assert m.min_clearance < 0.0
    # robot and disc overlap at the end
    d = float(np.hypot(*(sim.obstacles.positions(sim.t)[0] - [sim.robot.pose.x, sim.robot.pose.y])))
    assert d < 0.2 + sim.params.robot.robot_radius
    k = sim.k
    sim.step()
    assert sim.k == k  # terminal: no more steps


def _fixed_limit(sc: Scenario, seconds: float) -> Scenario:
    """``sc`` with a fixed time limit (not scaled to the plan)."""
    p = with_value(sc.params, "simulation.time_limit_factor", 0.0)
    return sc.with_changes(params=with_value(p, "simulation.time_limit", seconds))


def test_timeout(wall_goal: Scenario) -> None:
    sc = _fixed_limit(wall_goal, 1.0)
    sim = sc.make_simulator()
    m = sim.run(max_steps=1000)
    assert m.status == "timeout"
    assert sim.k == 20 and sim.t == pytest.approx(1.0)
    assert sim.message.startswith("time limit 1 s for this goal reached; not reached, ")
    assert m.goal_distance is not None and sim.message.endswith(f"{m.goal_distance:.2f} m short")
    assert m.time_to_goal is None and not m.success
    assert "timeout" in TERMINAL


def test_raising_the_time_limit_resumes_a_timed_out_run(wall_goal: Scenario) -> None:
    sc = _fixed_limit(wall_goal, 1.0)
    sim = sc.make_simulator()
    sim.run()
    assert sim.status == "timeout"
    sim.set_params(with_value(sim.params, "simulation.time_limit", 60.0))
    assert sim.status == "running"
    assert sim.run().status == "reached"


def test_metrics_of_a_successful_run(wall_goal: Scenario) -> None:
    sim = wall_goal.make_simulator()
    m = sim.run()
    snap = sim.snapshot
    assert m.success and m.status == "reached"
    assert m.time_to_goal == pytest.approx(snap.t)
    assert m.sim_time == pytest.approx(snap.t)
    assert m.distance == pytest.approx(snap.distance, rel=1e-9)
    assert sim.plan is not None and m.path_length == pytest.approx(sim.initial_plan_length)
    assert m.path_ratio == pytest.approx(m.distance / m.path_length)
    # the plan is an unsmoothed 8-connected grid path, so driving can be a little shorter
    assert 0.8 <= m.path_ratio < 1.5
    assert m.min_clearance == pytest.approx(snap.min_clearance)
    assert m.min_clearance > 0.0
    assert m.collisions == 0
    pose = sim.robot.pose
    assert math.hypot(pose.x - 5.3, pose.y - 2.0) <= 0.1


# ------------------------------------------------------------------------------- clearance


def wall_grid() -> OccupancyGrid:
    """3 x 3 m room with an inner wall x in [2.0, 2.05), y in [1.0, 2.05)."""
    return room(3.0, 3.0, blocks=((2.0, 1.0, 2.05, 2.05),))


def test_clearance_exact_next_to_a_wall_face() -> None:
    sim = Simulator(wall_grid(), start=Pose2D(0.6, 0.6, 0.0), goal=(0.6, 2.4), params=Params())
    r = sim.params.robot.robot_radius
    assert sim.clearance_at(np.array([1.7, 1.5])) == pytest.approx(0.3 - r, abs=1e-12)
    assert sim.clearance_at(np.array([1.9, 1.234])) == pytest.approx(0.1 - r, abs=1e-12)
    # the other side of the wall, from its far face at x = 2.05
    assert sim.clearance_at(np.array([2.3, 1.5])) == pytest.approx(0.25 - r, abs=1e-12)
    # diagonal to the wall's lower corner (2.0, 1.0): 0.3, 0.4 -> 0.5
    assert sim.clearance_at(np.array([1.7, 0.6])) == pytest.approx(0.5 - r, abs=1e-12)
    # inside the wall: overlap, negative
    assert sim.clearance_at(np.array([2.02, 1.5])) == pytest.approx(-r)


def test_clearance_includes_dynamic_obstacles() -> None:
    still = DynamicObstacleSpec(0.2, ((1.0, 2.5),), speed=0.0)
    sim = Simulator(
        wall_grid(),
        start=Pose2D(0.6, 0.6, 0.0),
        goal=(0.6, 1.4),
        params=Params(),
        obstacles=[still],
    )
    r = sim.params.robot.robot_radius
    assert sim.clearance_at(np.array([1.0, 2.0])) == pytest.approx(0.5 - 0.2 - r, abs=1e-12)
    # far from the disc the static map decides again
    assert sim.clearance_at(np.array([1.7, 1.5])) == pytest.approx(0.3 - r, abs=1e-12)


def test_start_clearance_is_logged() -> None:
    sim = Simulator(wall_grid(), start=Pose2D(1.7, 1.5, 0.0), goal=(0.6, 0.6), params=Params())
    assert sim.snapshot.clearance == pytest.approx(0.3 - 0.105, abs=1e-12)
    assert sim.log.view()[0, 6] == pytest.approx(0.3 - 0.105, abs=1e-12)


def test_set_start_restarts_the_run(wall_goal: Scenario) -> None:
    sim = wall_goal.make_simulator()
    sim.run(max_steps=30)
    sim.set_start(Pose2D(1.5, 1.0, 0.5))
    snap = sim.snapshot
    assert snap.t == 0.0 and snap.status == "planning"
    assert snap.pose == Pose2D(1.5, 1.0, 0.5)
    np.testing.assert_allclose(snap.trajectory, [[1.5, 1.0]])
    assert sim.run().status == "reached"

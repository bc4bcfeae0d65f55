"""Speed regulation, collision prediction and the moving-obstacle tracker (issue 12).

Each fix is shown on and off: unit checks of the formulas, then scenarios built to need
them (a crossing obstacle timed to meet the robot, an obstacle walking head-on down a
corridor)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.config.params import default_params, with_values
from planner.control.collision import (
    CollisionPredictor,
    PathFollow,
    PredictionOptions,
    footprint_clearance,
)
from planner.control.regulation import RegulationOptions, curvature_to, regulated_speed_limit
from planner.navigation.tracking import ObstacleTracker, TrackerOptions, cluster_points, disc_points
from planner.sim.dynamic_worlds import dynamic_world
from planner.sim.simulator import Simulator
from planner.types import Pose2D, Twist2D

ACC = (2.5, 2.5, 3.2)
WALL = np.array([[1.0, y] for y in np.linspace(-1.0, 1.0, 81)])

# ---------------------------------------------------------------------------- regulation


def limit(**kw: float) -> float:
    args = {"lookahead_xy": (1.0, 0.0), "nearest": 5.0, "remaining": 10.0, "d_goal": 10.0}
    args.update(kw)
    opts = RegulationOptions(min_speed=0.1, min_approach_speed=0.05)
    return regulated_speed_limit(2.0, options=opts, **args).limit  # type: ignore[arg-type]


def test_curvature_of_the_arc_to_the_lookahead_point() -> None:
    assert curvature_to((1.0, 0.0)) == 0.0
    assert curvature_to((0.0, 1.0)) == pytest.approx(2.0)  # a half circle of radius 0.5
    assert curvature_to((1.0, 1.0)) == pytest.approx(1.0)


def test_tight_turns_scale_by_radius_over_min_radius() -> None:
    assert limit() == 2.0
    # radius 1 / 1.0 = 1.0 >= 0.9: no scaling; radius 0.5: 2.0 * 0.5 / 0.9
    assert limit(lookahead_xy=(1.0, 1.0)) == 2.0
    assert limit(lookahead_xy=(0.0, 1.0)) == pytest.approx(2.0 * 0.5 / 0.9)


def test_proximity_scales_by_distance_and_keeps_a_minimum_speed() -> None:
    assert limit(nearest=0.3) == pytest.approx(2.0 * 0.3 / 0.6)
    assert limit(nearest=0.0) == pytest.approx(0.1)  # never below min_speed


def test_approach_scaling_near_the_goal() -> None:
    assert limit(remaining=0.3, d_goal=0.3) == pytest.approx(1.0)
    assert limit(remaining=0.01, d_goal=0.01) == pytest.approx(0.05)
    off = RegulationOptions(use_curvature=False, use_proximity=False, use_approach=False)
    got = regulated_speed_limit(
        2.0, lookahead_xy=(0.0, 1.0), nearest=0.0, remaining=0.0, d_goal=0.0, options=off
    )
    assert got.limit == 2.0


# ---------------------------------------------------------------------------- prediction


def check(v: float, pts: np.ndarray = WALL, **kw: object):  # type: ignore[no-untyped-def]
    pred = CollisionPredictor(PredictionOptions(horizon=1.5))
    return pred.check(
        Pose2D(0.0, 0.0, 0.0), Twist2D(v, 0.0), Twist2D(v, 0.0), pts, radius=0.1, acc=ACC, **kw
    )


def test_free_space_is_free_and_the_trail_is_the_rollout() -> None:
    out = check(0.5, np.zeros((0, 2)))
    assert out.behaviour == "free" and out.twist == Twist2D(0.5, 0.0)
    assert out.trail[-1, 0] == pytest.approx(0.75)


def test_approach_keeps_the_braking_distance() -> None:
    out = check(1.0)  # wall 0.9 m from the robot's surface, 1.5 m of travel predicted
    assert out.behaviour == "approach" and 0.0 < out.scale < 1.0
    assert out.time_to_collision < 1.5
    # the chosen command's rollout (braking/slowing from 1 m/s) stays clear of the wall
    assert np.max(out.trail[:, 0]) < 1.0 - 0.1 - 0.03 + 1e-9


def test_stop_when_even_braking_touches() -> None:
    out = check(2.0, WALL - [0.3, 0.0])  # 0.6 m away at 2 m/s: braking needs 0.8 m
    assert out.behaviour == "stop" and out.twist.v == 0.0


def test_a_robot_already_close_may_drive_away() -> None:
    pts = np.array([[-0.12, 0.0]])  # 2 cm behind the robot's surface
    assert check(0.5, pts).behaviour == "free"


def test_disabled_predictor_passes_the_command() -> None:
    pred = CollisionPredictor(PredictionOptions(enabled=False))
    out = pred.check(Pose2D(0, 0, 0), Twist2D(2, 0), Twist2D(2, 0), WALL, radius=0.1, acc=ACC)
    assert out.behaviour == "off" and out.twist == Twist2D(2.0, 0.0)


def test_a_crossing_mover_is_seen_where_it_will_be() -> None:
    # a disc 1 m ahead and 1 m to the side, walking into the robot's way at 1 m/s
    mover = np.array([[1.0, -1.0, 0.0, 1.0, 0.2]])
    out = check(0.8, np.zeros((0, 2)), movers=mover)
    assert out.behaviour in ("approach", "stop") and out.twist.v < 0.8
    # static, where it is now, it would not be in the way
    still = mover.copy()
    still[0, 3] = 0.0
    assert check(0.8, np.zeros((0, 2)), movers=still).behaviour == "free"


def test_evade_steps_out_of_the_way_of_a_mover() -> None:
    # standing still, a disc comes straight at the robot from the side
    pred = CollisionPredictor(PredictionOptions(horizon=1.5))
    mover = np.array([[0.0, -1.0, 0.0, 1.0, 0.2]])
    args = dict(radius=0.1, acc=ACC, movers=mover)
    stop = pred.check(Pose2D(0, 0, 0), Twist2D(), Twist2D(0.1, 0.0), np.zeros((0, 2)), **args)
    assert stop.behaviour == "stop"  # no speed range: it cannot evade
    out = pred.check(
        Pose2D(0, 0, 0), Twist2D(), Twist2D(0.1, 0.0), np.zeros((0, 2)),
        v_range=(-0.1, 0.5), w_max=2.0, **args,
    )  # fmt: skip
    assert out.behaviour == "evade" and out.twist.v != 0.0


def test_polygon_footprint_clearance() -> None:
    square = np.array([[0.2, 0.2], [-0.2, 0.2], [-0.2, -0.2], [0.2, -0.2]])
    pts = np.array([[0.5, 0.0]])
    assert footprint_clearance(Pose2D(0, 0, 0), pts, radius=0.3, polygon=square) == (
        pytest.approx(0.3)
    )
    rotated = footprint_clearance(Pose2D(0, 0, math.pi / 4), pts, radius=0.3, polygon=square)
    assert rotated == pytest.approx(0.5 - 0.2 * math.sqrt(2))
    assert (
        footprint_clearance(Pose2D(0, 0, 0), np.array([[0.1, 0.0]]), radius=0.3, polygon=square) < 0
    )


# ---------------------------------------------------------------------------- tracking


def test_clusters_keep_small_things_and_drop_walls() -> None:
    wall = np.array([[3.0, y] for y in np.linspace(-2.0, 2.0, 60)])
    disc = disc_points(1.5, 0.0, 0.2)
    cl = cluster_points(np.concatenate([disc, wall]), (0.0, 0.0), tolerance=0.15, max_size=1.0)
    assert cl.centres.shape == (1, 2)
    np.testing.assert_allclose(cl.centres[0], [1.5, 0.0], atol=0.05)
    assert np.all(cl.labels[: len(disc)] == 0) and np.all(cl.labels[len(disc) :] == -1)


def test_tracker_estimates_the_velocity_of_a_moving_disc() -> None:
    tr = ObstacleTracker(TrackerOptions())
    rng = np.random.default_rng(0)
    for k in range(40):
        t = 0.05 * k
        pts = disc_points(1.0 + 0.8 * t, 2.0 - 0.4 * t, 0.2) + rng.normal(0, 0.01, (9, 2))
        movers = tr.update(pts, sensor_xy=(0.0, 0.0), t=t)
    assert movers.shape == (1, 5)
    np.testing.assert_allclose(movers[0, 2:4], [0.8, -0.4], atol=0.12)
    assert tr.moving_mask.all()


def test_a_static_disc_is_not_a_mover() -> None:
    tr = ObstacleTracker(TrackerOptions())
    rng = np.random.default_rng(1)
    for k in range(40):
        pts = disc_points(1.0, 1.0, 0.2) + rng.normal(0, 0.01, (9, 2))
        movers = tr.update(pts, sensor_xy=(0.0, 0.0), t=0.05 * k)
    assert movers.shape == (0, 5) and len(tr.tracks) == 1


# ---------------------------------------------------------------------------- scenarios

ALL_OFF = {
    "use_regulated_linear_velocity_scaling": False,
    "use_cost_regulated_linear_velocity_scaling": False,
    "use_approach_linear_velocity_scaling": False,
    "use_collision_detection": False,
    "use_obstacle_tracking": False,
}


def run_dynamic(kind: str, seed: int, **overrides: object) -> Simulator:
    base = {"max_speed": 0.5, "max_vel_x": 0.5, "time_limit": 100.0, "xy_goal_tolerance": 0.3}
    p = with_values(default_params(), {**base, **overrides})
    w = dynamic_world(kind, seed)
    sim = Simulator(w.grid, start=w.start, goal=w.goal, params=p, obstacles=w.obstacles)
    sim.run()
    return sim


@pytest.mark.parametrize(("kind", "seed"), [("crossing", 0), ("head_on", 0)])
def test_tracking_and_prediction_let_the_robot_yield(kind: str, seed: int) -> None:
    off = run_dynamic(kind, seed, **ALL_OFF)
    assert off.status == "collision"  # the scenario needs the fix: it is hit
    no_tracking = run_dynamic(kind, seed, use_obstacle_tracking=False)
    assert no_tracking.status == "collision"  # prediction alone sees only where it is now
    on = run_dynamic(kind, seed)
    assert on.status == "reached" and on.collisions == 0


def test_collision_cause_separates_being_run_into() -> None:
    from planner.sim.dynamic_worlds import _box
    from planner.world.obstacles import DynamicObstacleSpec

    p = with_values(
        default_params(),
        {**ALL_OFF, "rep_gain": 0.0, "replan_on_block": False, "time_limit": 30.0},
    )
    grid = _box(12.0, 2.4)
    start, goal = Pose2D(1.0, 1.2, 0.0), (11.0, 1.2)
    ahead = DynamicObstacleSpec(0.2, ((2.0, 1.2),), 0.0)  # standing in the way
    sim = Simulator(grid, start=start, goal=goal, params=p, obstacles=[ahead])
    sim.run()
    assert sim.status == "collision" and sim.collision_cause == "robot"
    behind = DynamicObstacleSpec(0.2, ((0.4, 1.2), (11.0, 1.2)), 1.0, loop=False)
    sim = Simulator(grid, start=start, goal=goal, params=p, obstacles=[behind])
    sim.run()
    assert sim.status == "collision" and sim.collision_cause == "obstacle"


# ------------------------------------------------- rollout along the path, map clearance


def corridor_walls(half_width: float) -> np.ndarray:
    """Laser points of two straight walls along x at y = +-half_width."""
    xs = np.linspace(-0.5, 3.0, 141)
    return np.concatenate(
        [
            np.stack([xs, np.full_like(xs, half_width)], 1),
            np.stack([xs, -np.full_like(xs, half_width)], 1),
        ]
    )


def follow_straight() -> PathFollow:
    path = np.array([[0.0, 0.0], [3.0, 0.0]])
    return PathFollow(path, np.array([0.0, 3.0]), 0.0, 0.4, 2.5, 0.785, 2.84)


@pytest.mark.parametrize("rollout", ["path", "twist"])
def test_a_momentary_turn_in_a_corridor_is_not_held_for_the_horizon(rollout: str) -> None:
    """In a 0.45 m corridor the controller's command turns towards a wall for a moment. Held
    for 1.5 s that turn would sweep into the wall and the robot would be stopped; the path
    rollout follows the corridor's path after the first step, as the controller will, and
    lets the command through."""
    opts = PredictionOptions(horizon=1.5, follow_path=rollout == "path")
    out = CollisionPredictor(opts).check(
        Pose2D(0.0, 0.0, 0.0),
        Twist2D(0.5, 0.0),
        Twist2D(0.5, 0.8),
        corridor_walls(0.225),
        radius=0.105,
        acc=ACC,
        follow=follow_straight(),
    )
    if rollout == "path":
        assert out.behaviour in ("free", "slowdown") and out.twist.v > 0.25
        assert np.max(np.abs(out.trail[:, 1])) < 0.225 - 0.105
        assert out.trail[-1, 0] > 0.3  # it went on along the corridor
    else:
        assert out.behaviour in ("approach", "stop") and out.twist.v < 0.25


def test_the_path_rollout_still_stops_before_a_wall_across_the_path() -> None:
    wall = np.array([[0.6, y] for y in np.linspace(-0.225, 0.225, 19)])
    pts = np.concatenate([corridor_walls(0.225), wall])
    out = CollisionPredictor(PredictionOptions(horizon=1.5, follow_path=True)).check(
        Pose2D(0.0, 0.0, 0.0),
        Twist2D(0.5, 0.0),
        Twist2D(0.5, 0.0),
        pts,
        radius=0.105,
        acc=ACC,
        follow=follow_straight(),
    )
    assert out.behaviour in ("approach", "stop") and out.scale < 1.0
    assert np.max(out.trail[:, 0]) < 0.6 - 0.105


def test_the_map_term_is_exact_near_the_walls() -> None:
    """A robot in a gap 0.40 m wide (BARN's narrowest is 0.41 m) with the map alone: the
    map term measures the distance to the walls' cell squares exactly (9.5 cm from its
    surface), not the cell-centre bound (3.5 cm, what stopped robots in narrow gaps); far
    from walls the cheap bound stays."""
    from planner.control.collision import _clearance_at
    from planner.world.edt import distance_to_features

    occ = np.zeros((41, 80), dtype=bool)  # 0.05 m cells
    occ[:16] = True
    occ[24:] = True  # free rows 16..23: y in [0.80, 1.20]
    dist = distance_to_features(occ, resolution=0.05)
    idx = np.zeros(0, dtype=np.int64)

    def clearance(x: float, y: float) -> float:
        return float(
            _clearance_at(
                x,
                y,
                0.0,
                np.zeros((0, 2)),
                idx,
                0,
                0.105,
                np.zeros((0, 2)),
                0.105,
                dist,
                0.0,
                0.0,
                0.05,
                np.zeros((0, 5)),
                0.0,
            )
        )

    assert clearance(2.0, 1.0) == pytest.approx(0.2 - 0.105)
    assert clearance(2.0, 0.93) == pytest.approx(0.13 - 0.105)
    assert dist[20, 40] - 1.2072 * 0.05 - 0.105 < 0.04  # the bound alone
    out = CollisionPredictor(PredictionOptions(horizon=1.5)).check(
        Pose2D(0.5, 1.0, 0.0),
        Twist2D(0.5, 0.0),
        Twist2D(0.5, 0.1),
        np.zeros((0, 2)),
        radius=0.105,
        acc=ACC,
        distance=dist,
        resolution=0.05,
    )
    assert out.behaviour in ("free", "slowdown") and out.twist.v >= 0.25


@pytest.mark.parametrize("predicted", [False, True])
def test_a_mover_s_predicted_rim_does_not_shorten_the_carrot(predicted: bool) -> None:
    """A disc walks at 1 m/s towards the straight path 1.2 m ahead of a robot standing at
    its start; the navigator repels from (and the predictor yields to) the disc where it
    will be at its closest approach, on the path. ``visible_lookahead``'s line of sight is
    against the laser hits only (where everything is now: the disc is still 1.5 m to the
    side), so the carrot stays at the full lookahead; with ``visible_lookahead_predicted``
    the predicted rim blocks the line of sight and the carrot shrinks."""
    from planner.navigation.local_navigator import LocalNavigator

    p = with_values(
        default_params(),
        {"lookahead": 1.5, "visible_lookahead": True, "visible_lookahead_predicted": predicted},
    )
    nav = LocalNavigator(p)
    nav.set_goal(np.array([5.0, 0.0]), None)
    nav.set_plan(np.array([[0.0, 0.0], [5.0, 0.0]]))
    pose = Pose2D(0.0, 0.0, 0.0)
    for k in range(8):
        t = 0.05 * k
        hits = disc_points(1.2, 1.7 - 1.0 * t, 0.2)
        cmd = nav.compute(pose, Twist2D(), None, hits=hits, t=t, dt=0.05)
    assert cmd.movers is not None and cmd.movers.shape[0] == 1  # tracked, coming at the path
    assert cmd.movers[0, 3] < -0.5
    carrot = nav.controller.carrot_distance
    if predicted:
        assert carrot < 1.0
    else:
        assert carrot == pytest.approx(1.5)

"""The laser obstacle layer (costmap_2d / Nav2 ObstacleLayer semantics) and the layered
costmap's incremental inflation."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from planner.config.params import Params, with_values
from planner.navigation.global_navigator import GlobalNavigator
from planner.types import LaserScan, Pose2D
from planner.world.costmap import inflate
from planner.world.grid import OccupancyGrid
from planner.world.layered_costmap import LayeredCostmap
from planner.world.obstacle_layer import (
    FREE_SPACE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    ObstacleLayerOptions,
)

RES = 0.1


def layered(data: np.ndarray | None = None, **options: Any) -> LayeredCostmap:
    grid = OccupancyGrid(data if data is not None else np.zeros((40, 60), np.int8), resolution=RES)
    opts = ObstacleLayerOptions(footprint_radius=0.0, **options)
    return LayeredCostmap(
        grid,
        inscribed_radius=0.15,
        inflation_radius=0.5,
        cost_scaling_factor=5.0,
        lethal_threshold=65,
        unknown_mode="unknown",
        layer=opts,
    )


def beam(lc: LayeredCostmap, r: float, *, at: tuple[float, float] = (0.55, 2.05)) -> int:
    """One beam along +x from ``at`` with range ``r`` (m)."""
    return lc.update_scan(
        np.array([r]),
        angle_min=0.0,
        angle_increment=0.01,
        range_min=0.05,
        range_max=4.0,
        sensor=(at[0], at[1], 0.0),
        robot=at,
    )


def cell(lc: LayeredCostmap, x: float, y: float = 2.05) -> int:
    return int(lc.layer.data[int(y / RES), int(x / RES)])


def test_a_hit_marks_and_a_longer_beam_clears_it() -> None:
    lc = layered()
    assert beam(lc, 1.0) > 0
    assert cell(lc, 1.55) == LETHAL_OBSTACLE  # the hit at x = 1.55
    assert lc.master[20, 15] == LETHAL_OBSTACLE and lc.cost[20, 15] == 254
    assert lc.cost[20, 13] >= 1  # inflated around it
    beam(lc, 2.0)  # the obstacle moved away: the beam passes through its cell
    assert cell(lc, 1.55) == FREE_SPACE and cell(lc, 2.55) == LETHAL_OBSTACLE
    assert lc.cost[20, 15] == 0


def test_ranges_limit_marking_and_clearing() -> None:
    lc = layered(obstacle_max_range=1.0, raytrace_max_range=1.5)
    beam(lc, 2.0)  # too far to mark
    assert cell(lc, 2.55) == FREE_SPACE
    lc.layer.data[20, 18] = LETHAL_OBSTACLE  # 1.3 m ahead: within raytrace range
    lc.layer.data[20, 23] = LETHAL_OBSTACLE  # 1.8 m ahead: beyond it
    beam(lc, 2.5)
    assert cell(lc, 1.85) == FREE_SPACE and cell(lc, 2.35) == LETHAL_OBSTACLE
    lc2 = layered(obstacle_min_range=0.5)
    beam(lc2, 0.3)  # nearer than obstacle_min_range
    assert cell(lc2, 0.85) == FREE_SPACE


def test_inf_readings_clear_only_with_inf_is_valid_and_unknown_is_tracked() -> None:
    lc = layered(track_unknown_space=True)
    assert (lc.layer.data == NO_INFORMATION).all()
    beam(lc, math.inf)
    assert cell(lc, 1.55) == NO_INFORMATION  # dropped (REP 117: nothing within range)
    lc = layered(track_unknown_space=True, inf_is_valid=True, raytrace_max_range=10.0)
    beam(lc, math.inf)
    assert cell(lc, 1.55) == FREE_SPACE and cell(lc, 4.45) == FREE_SPACE
    assert cell(lc, 4.75) == NO_INFORMATION  # beyond range_max (4 m from x = 0.55)
    lc = layered()
    beam(lc, float("nan"))
    beam(lc, -math.inf)
    assert (lc.layer.data == FREE_SPACE).all()


def test_combination_methods_on_a_stale_map() -> None:
    data = np.zeros((40, 60), np.int8)
    data[:, 30] = 100  # a wall on the map at x = 3.0..3.1 that the world no longer has
    data[:, 50:] = -1  # unknown beyond x = 5
    for method, wall_after, unknown_after in ((0, 0, 0), (1, 254, 0), (2, 254, 255)):
        lc = layered(data, combination_method=method, raytrace_max_range=10.0)
        beam(lc, 5.5)  # sees through where the wall was, hits at x = 6.05
        assert lc.master[20, 30] == wall_after, method
        assert lc.master[20, 52] == unknown_after, method


def test_footprint_clearing_and_rolling_window() -> None:
    lc = layered()
    lc.layer.data[20, 5] = LETHAL_OBSTACLE
    lc.layer.set_options(ObstacleLayerOptions(footprint_radius=0.2), lc.static, lc.master)
    beam(lc, 1.0)
    assert cell(lc, 0.55) == FREE_SPACE  # under the robot
    lc = layered(rolling_window=True, width=2.0, height=2.0)
    beam(lc, 0.8)
    assert cell(lc, 1.35) == LETHAL_OBSTACLE
    beam(lc, 0.8, at=(4.55, 2.05))  # 4 m on: the old hit left the window
    assert cell(lc, 1.35) == FREE_SPACE and cell(lc, 5.35) == LETHAL_OBSTACLE


@pytest.mark.parametrize("method", [0, 1, 2])
@pytest.mark.parametrize("track", [False, True])
def test_incremental_inflation_equals_a_full_inflation(method: int, track: bool) -> None:
    rng = np.random.default_rng(method * 2 + track)
    data = np.zeros((60, 80), np.int8)
    data[rng.random(data.shape) < 0.03] = 100
    data[:, :6] = -1
    lc = layered(data, combination_method=method, track_unknown_space=track, inf_is_valid=True)
    for _ in range(40):
        x, y = rng.uniform(0.5, 7.5), rng.uniform(0.5, 5.5)
        ranges = rng.uniform(0.1, 4.5, 90)
        ranges[rng.random(90) < 0.2] = np.inf
        lc.update_scan(
            ranges,
            angle_min=-math.pi,
            angle_increment=2 * math.pi / 90,
            range_min=0.05,
            range_max=4.0,
            sensor=(x, y, rng.uniform(-3, 3)),
            robot=(x, y),
        )
        full = inflate(
            lc.master_grid(),
            inscribed_radius=0.15,
            inflation_radius=0.5,
            cost_scaling_factor=5.0,
            unknown_mode="unknown",
        )
        np.testing.assert_array_equal(lc.cost, full.cost)
        near = full.distance <= 0.5
        np.testing.assert_allclose(lc.distance[near], full.distance[near])
    assert (lc.master == LETHAL_OBSTACLE).sum() > (data == 100).sum() // 2


def test_navigator_plans_on_the_layer_and_sees_the_path_blocked() -> None:
    grid = OccupancyGrid(np.zeros((30, 80), np.int8), resolution=RES)
    params = with_values(
        Params(),
        {"obstacle_layer.enabled": True, "obstacle_layer.update_frequency": 0.0},
    )
    nav = GlobalNavigator(grid, params)
    nav.set_goal(np.array([7.5, 1.5]), None)
    start = Pose2D(0.5, 1.5, 0.0)
    out = nav.update(0.0, start, None, progress=None)
    assert out is not None and out.plan is not None
    assert np.abs(out.plan.path[:, 1] - 1.5).max() < 0.15  # straight
    # a wall across at x = 2.5 with gaps at its ends: the laser sees it
    angles = np.linspace(-0.6, 0.6, 121)
    ranges = np.where(np.abs(2.0 * np.tan(angles)) < 0.9, 2.0 / np.cos(angles), np.inf)
    scan = LaserScan(
        angle_min=-0.6,
        angle_increment=0.01,
        angle_max=0.6,
        range_min=0.1,
        range_max=5.0,
        ranges=ranges,
        stamp=0.1,
    )
    v0 = nav.costmap_version
    assert nav.observe(scan, start, start) > 0 and nav.costmap_version != v0
    tracker = nav.track(start)
    assert nav._blocked(tracker, None)
    out = nav.update(3.0, start, None, progress=tracker)
    assert out is not None and out.reason == "blocked" and out.plan is not None
    assert out.plan.path[:, 1].max() > 2.3  # round the top of the wall
    nav.clear_observations()
    assert not (nav.layered is not None and (nav.layered.layer.data == LETHAL_OBSTACLE).any())


@pytest.mark.parametrize("yaw", [0.0, math.pi / 2, 0.6])
def test_footprint_clearing_empties_the_polygon_at_the_robots_pose_not_its_inscribed_disc(
    yaw: float,
) -> None:
    """Nav2 ``setConvexPolygonCost(transformed_footprint, FREE_SPACE)``: a 1.0 x 0.2 m
    rectangle clears every cell under it (turned with the robot), nothing a cell beyond it,
    and far more than its 0.1 m inscribed disc would."""
    from planner.world.footprint import points_in_polygon, transform_points

    rect = ((-0.5, -0.1), (0.5, -0.1), (0.5, 0.1), (-0.5, 0.1))
    lc = layered()
    lc.layer.data[:] = LETHAL_OBSTACLE
    lc.layer.set_options(ObstacleLayerOptions(footprint=rect), lc.static, lc.master)
    at = (3.02, 2.03)
    lc.update_scan(
        np.array([np.nan]),
        angle_min=0.0,
        angle_increment=0.01,
        range_min=0.05,
        range_max=4.0,
        sensor=(at[0], at[1], yaw),
        robot=(at[0], at[1], yaw),
    )
    iy, ix = np.mgrid[0:40, 0:60]
    centres = np.stack([(ix.ravel() + 0.5) * RES, (iy.ravel() + 0.5) * RES], axis=1)
    poly = transform_points(np.array(rect), at[0], at[1], yaw)
    inside = points_in_polygon(centres, poly).reshape(40, 60)
    cleared = lc.layer.data == FREE_SPACE
    assert cleared[inside].all()  # the whole polygon
    assert inside.sum() > 4 * math.pi * (0.1 / RES) ** 2  # the inscribed disc is far smaller
    # nothing farther than one cell (the outline's Bresenham cells) from the polygon
    grown = transform_points(
        np.array([(x * (0.5 + 1.5 * RES) / 0.5, y * (0.1 + 1.5 * RES) / 0.1) for x, y in rect]),
        at[0],
        at[1],
        yaw,
    )
    assert not (cleared & ~points_in_polygon(centres, grown).reshape(40, 60)).any()
    assert lc.master[cleared].max() == 0 and lc.cost[inside].max() == 0


def test_a_disc_footprint_clears_costmap_2ds_16_gon_and_an_off_map_footprint_is_clipped() -> None:
    opts = ObstacleLayerOptions(footprint_radius=0.3)
    poly = opts.clearing_polygon()
    assert poly.shape == (16, 2) and np.allclose(np.hypot(poly[:, 0], poly[:, 1]), 0.3)
    assert ObstacleLayerOptions(footprint_clearing_enabled=False).clearing_polygon().shape[0] == 0
    lc = layered()
    lc.layer.data[:] = LETHAL_OBSTACLE
    lc.layer.set_options(opts, lc.static, lc.master)
    beam(lc, np.nan, at=(0.05, 0.05))  # the footprint hangs over the map's corner
    assert (lc.layer.data[0:3, 0:3] == FREE_SPACE).all()
    assert lc.layer.data[5, 5] == LETHAL_OBSTACLE


def test_a_hit_seen_again_changes_nothing_and_matches_clear_then_mark() -> None:
    """costmap_2d clears each beam up to and including its end cell, then marks the hits; a
    hit cell seen again must end LETHAL without going FREE and back in the master (which
    would make the inflation redo it at every scan)."""
    lc = layered()
    assert beam(lc, 1.0) > 0
    before = lc.master.copy()
    assert beam(lc, 1.0) == 0  # nothing changed, nothing listed
    assert (lc.master == before).all() and cell(lc, 1.55) == LETHAL_OBSTACLE
    beam(lc, 0.6)  # nearer: the beam ends short of the old hit, which stays
    assert cell(lc, 1.15) == LETHAL_OBSTACLE and cell(lc, 1.55) == LETHAL_OBSTACLE
    beam(lc, 1.5)  # farther: the beam passes through both old hits
    assert cell(lc, 1.15) == FREE_SPACE and cell(lc, 1.55) == FREE_SPACE
    assert cell(lc, 2.05) == LETHAL_OBSTACLE


def test_lethal_near_a_path_matches_a_brute_force_check_after_layer_updates() -> None:
    """The blocked-path test (a lethal centre within the radius of the path ahead) skips
    samples far from everything by the costmap's distance field; after many incremental
    updates it still answers as the plain check over every lethal cell."""
    rng = np.random.default_rng(7)
    data = np.zeros((60, 80), np.int8)
    data[rng.random(data.shape) < 0.01] = 100
    lc = layered(data, inf_is_valid=True)
    answers = []
    for _ in range(60):
        x, y = rng.uniform(0.5, 7.5), rng.uniform(0.5, 5.5)
        ranges = rng.uniform(0.2, 4.5, 90)
        lc.update_scan(
            ranges,
            angle_min=-math.pi,
            angle_increment=2 * math.pi / 90,
            range_min=0.05,
            range_max=4.0,
            sensor=(x, y, 0.0),
            robot=(x, y),
        )
        path = np.cumsum(rng.normal(0.0, 0.06, (4, 2)), axis=0) + (x, y)
        radius = float(rng.uniform(0.03, 0.2))
        iy, ix = np.nonzero(lc.master == LETHAL_OBSTACLE)
        centres = np.stack([(ix + 0.5) * RES, (iy + 0.5) * RES], axis=1)
        # the samples the check takes: every half cell along each segment
        samples = []
        for a, b in zip(path[:-1], path[1:], strict=True):
            steps = max(1, math.ceil(float(np.hypot(*(b - a))) / (0.5 * RES)))
            samples.append(a + (b - a) * (np.arange(steps + 1)[:, None] / steps))
        pts = np.concatenate(samples)
        d = np.hypot(*(pts[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
        expect = bool((d <= radius).any())
        assert lc.lethal_near(path, radius) == expect
        answers.append(expect)
    assert any(answers) and not all(answers)

"""Footprints: parsing and refusing the ``footprint`` parameter, costmap_2d radii and padding,
and the compiled collision kernels against brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.config.params import default_params
from planner.config.polygon import min_max_distances, pad_points, parse_footprint
from planner.config.values import validation_errors, with_value, with_values
from planner.errors import ParameterError
from planner.navigation.clearance import StaticClearance
from planner.navigation.setup import build_costmap, robot_footprint
from planner.types import Pose2D
from planner.world.costmap import INSCRIBED_INFLATED_OBSTACLE
from planner.world.footprint import Footprint, points_in_polygon, polygon_cell_clearance
from planner.world.grid import OccupancyGrid

RECT = [[0.3, 0.15], [-0.3, 0.15], [-0.3, -0.15], [0.3, -0.15]]
JACKAL = [[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165], [0.21, -0.165]]


def test_both_ros_forms_give_one_canonical_value() -> None:
    a = with_value(default_params(), "footprint", RECT).robot.footprint
    b = with_value(default_params(), "apf_local.footprint", str(RECT)).robot.footprint
    c = with_value(
        default_params(), "footprint", "[[0.3,0.15],[-0.3,0.15],[-0.3,-0.15],[0.3,-0.15]]"
    )
    assert a == b == c.robot.footprint
    assert parse_footprint(a, key="k") == a  # canonical is a fixed point
    assert with_value(default_params(), "footprint", "[]").robot.footprint == "[]"


@pytest.mark.parametrize(
    ("value", "why"),
    [
        ([[0.0, 0.1], [0.1, 0.0]], "at least 3 points"),
        ([[1, 1], [-1, -1], [1, -1], [-1, 1]], "not a simple polygon"),  # a bow tie
        ([[0.2, 0.0], [0.0, 0.2], [-0.2, 0.0], [0.3, 0.0]], "folds back"),
        ([[0.2, 0.1], [float("nan"), 0.1], [-0.2, -0.1]], "non-finite"),
        ([[0.2, 0.1], [float("inf"), 0.1], [-0.2, -0.1]], "non-finite"),
        ([[0.2, 0.1], [0.2, 0.1], [-0.2, -0.1]], "repeats point"),
        ([[0.1, 0.0], [0.2, 0.0], [0.3, 0.0]], "simple polygon"),
        ([[1.0, 1.0], [2.0, 1.0], [2.0, 2.0]], "origin"),
        ([[0.2, 0.1, 0.0], [-0.2, 0.1], [-0.2, -0.1]], "pair"),
        ([[0.2, "a"], [-0.2, 0.1], [-0.2, -0.1]], "pair"),
        ("[[0.2, 0.1], [-0.2", "list of [x, y] points"),
        ("__import__('os')", "list of [x, y] points"),
        (0.3, "list of [x, y] points"),
        ([[1e9, 0.0], [0.0, 1.0], [-1.0, -1.0]], "m from the robot"),
    ],
)
def test_bad_footprints_get_one_line_naming_the_key(value: object, why: str) -> None:
    with pytest.raises(ParameterError) as exc:
        with_value(default_params(), "footprint", value)
    msg = str(exc.value)
    assert "apf_local.footprint" in msg and why in msg and "\n" not in msg


def test_a_bad_footprint_set_directly_fails_validation() -> None:
    import dataclasses

    p = default_params()
    bad = dataclasses.replace(p, robot=dataclasses.replace(p.robot, footprint="[[0, 1], [1, 0]]"))
    errs = validation_errors(bad)
    assert errs and "apf_local.footprint" in errs[0]


def test_radii_follow_costmap_2d() -> None:
    # inscribed: nearest edge; circumscribed: farthest vertex (calculateMinAndMaxDistances)
    assert min_max_distances([tuple(p) for p in JACKAL]) == pytest.approx(
        (0.165, math.hypot(0.21, 0.165))
    )
    tri = [(0.4, 0.0), (-0.2, 0.3), (-0.2, -0.3)]
    ins, circ = min_max_distances(tri)
    assert ins == pytest.approx(0.12 / math.hypot(0.6, 0.3))  # a slanted edge, not the back
    assert circ == pytest.approx(0.4)
    # padFootprint: away from the axes in x and y
    assert pad_points(JACKAL, 0.1)[0] == pytest.approx((-0.31, -0.265))
    assert pad_points([(0.3, 0.0)], 0.1)[0] == pytest.approx((0.4, 0.0))  # sign0(0) = 0
    fp = Footprint.from_points(JACKAL, padding=0.1)
    assert fp.inscribed_radius == pytest.approx(0.265)
    assert fp.circumscribed_radius == pytest.approx(math.hypot(0.31, 0.265))
    assert fp.body_inscribed_radius == pytest.approx(0.165)
    disc = Footprint.disc(0.105, padding=0.02)
    assert disc.inscribed_radius == disc.circumscribed_radius == pytest.approx(0.125)
    assert disc.body_circumscribed_radius == pytest.approx(0.105)


def test_the_costmap_inscribed_zone_is_the_padded_footprint_plus_the_safety_margin() -> None:
    data = np.zeros((60, 60), dtype=np.int8)
    data[:, 30] = 100
    grid = OccupancyGrid(data, resolution=0.05)
    p = with_values(default_params(), {"footprint": JACKAL, "footprint_padding": 0.05})
    cm = build_costmap(grid, p)
    fp = robot_footprint(p)
    assert cm.inscribed_radius == pytest.approx(fp.inscribed_radius + 0.05)
    assert cm.inscribed_radius == pytest.approx(0.165 + 0.05 + 0.05)
    assert cm.circumscribed_radius == pytest.approx(fp.circumscribed_radius + 0.05)
    inscribed = cm.distance[:, :30] <= cm.inscribed_radius
    assert np.all((cm.cost[:, :30] >= INSCRIBED_INFLATED_OBSTACLE) == inscribed)
    assert 0 < cm.circumscribed_cost < INSCRIBED_INFLATED_OBSTACLE


def test_the_inflation_radius_must_cover_the_footprint() -> None:
    with pytest.raises(ParameterError, match="inscribed radius of apf_local.footprint"):
        with_values(
            default_params(),
            {"footprint": [[0.6, 0.6], [-0.6, 0.6], [-0.6, -0.6], [0.6, -0.6]]},
        )


def _pseg(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    t = float(np.clip(np.dot(p - a, d) / np.dot(d, d), 0.0, 1.0))
    return float(np.hypot(*(p - a - t * d)))


def _cross(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def _brute_clearance(occ: np.ndarray, res: float, poly: np.ndarray) -> float:
    """Reference in plain numpy: per occupied square, 0 if it meets the polygon (an edge pair
    crosses, or one lies inside the other), else the least vertex-to-edge distance."""
    n = len(poly)
    best = math.inf
    for iy, ix in zip(*np.nonzero(occ), strict=True):
        x0, y0 = ix * res, iy * res
        sq = np.array([[x0, y0], [x0 + res, y0], [x0 + res, y0 + res], [x0, y0 + res]])
        meet = bool(points_in_polygon(sq.mean(axis=0)[None, :], poly)[0]) or bool(
            (poly[:, 0] >= x0).all() and (poly[:, 0] <= x0 + res).all()
        )
        d = math.inf
        for i in range(n):
            a, b = poly[i], poly[(i + 1) % n]
            for k in range(4):
                c, e = sq[k], sq[(k + 1) % 4]
                if (
                    _cross(a, b, c) * _cross(a, b, e) <= 0
                    and _cross(c, e, a) * _cross(c, e, b) <= 0
                ):
                    meet = True
                d = min(d, _pseg(a, c, e), _pseg(b, c, e), _pseg(c, a, b), _pseg(e, a, b))
        best = min(best, 0.0 if meet else d)
    return best


def test_polygon_clearance_matches_exact_geometry() -> None:
    rng = np.random.default_rng(3)
    res = 0.05
    occ = rng.random((40, 40)) < 0.02
    shapes = [RECT, [[0.2, 0.0], [0.05, 0.15], [-0.15, 0.1], [-0.15, -0.1], [0.05, -0.15]]]
    for k in range(120):
        fp = Footprint.from_points(shapes[k % 2])
        pose = Pose2D(
            float(rng.uniform(0.5, 1.5)), float(rng.uniform(0.5, 1.5)), float(rng.uniform(-3, 3))
        )
        world = fp.at(pose)
        got = float(polygon_cell_clearance(occ, 0.0, 0.0, res, world, 5.0))
        ref = _brute_clearance(occ, res, world)
        if ref == 0.0:
            assert got < 0.0
        else:
            assert got == pytest.approx(ref, abs=1e-9)


def test_polygon_clearance_against_a_wall_by_hand() -> None:
    data = np.zeros((40, 40), dtype=np.int8)
    data[:, 20:] = 100  # a wall from x = 1.0 m
    grid = OccupancyGrid(data, resolution=0.05)
    sc = StaticClearance(grid, lethal_threshold=65)
    fp = Footprint.from_points(RECT)
    # facing the wall, the front edge (x + 0.3) is 0.1 m from it; sideways only 0.25 m
    assert sc.of_footprint(fp, Pose2D(0.6, 1.0, 0.0)) == pytest.approx(0.1)
    assert sc.of_footprint(fp, Pose2D(0.6, 1.0, math.pi / 2)) == pytest.approx(0.25)
    # rotated 45 degrees the corner reaches hypot(0.3, 0.15) ~ 0.335 m ahead: an overlap
    assert sc.of_footprint(fp, Pose2D(0.7, 1.0, math.pi / 4)) < 0.0
    # far from everything: a lower bound at least the window
    data2 = np.zeros((200, 200), dtype=np.int8)
    data2[:, 199] = 100
    sc2 = StaticClearance(OccupancyGrid(data2, resolution=0.05), lethal_threshold=65)
    c = sc2.of_footprint(fp, Pose2D(1.0, 5.0, 0.0), window=0.5)
    assert 0.5 <= c <= 9.95 - 1.0 - 0.3 + 1e-9


def test_discs_and_points() -> None:
    fp = Footprint.from_points(RECT)
    pose = Pose2D(0.0, 0.0, 0.0)
    assert fp.clearance_to_discs(pose, np.array([[0.6, 0.0]]), np.array([0.1])) == pytest.approx(
        0.2
    )
    assert fp.clearance_to_discs(pose, np.array([[0.0, 0.0]]), np.array([0.05])) < 0.0
    assert fp.clearance_to_points(pose, np.array([[0.0, 0.5], [0.5, 0.0]])) == pytest.approx(0.2)
    assert fp.clearance_to_points(pose, np.zeros((0, 2))) == math.inf
    inside = points_in_polygon(np.array([[0.29, 0.14], [0.31, 0.0], [0.0, -0.16]]), fp.at(pose))
    assert inside.tolist() == [True, False, False]


def test_clockwise_input_is_stored_counter_clockwise() -> None:
    fp = Footprint.from_points(list(reversed(RECT)))
    x, y = fp.polygon[:, 0], fp.polygon[:, 1]
    assert 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) > 0


def test_the_simulator_collides_with_the_polygon_not_the_disc() -> None:
    from planner.sim.simulator import Simulator

    data = np.zeros((40, 60), dtype=np.int8)
    data[:, 40:] = 100  # wall at x = 2.0
    grid = OccupancyGrid(data, resolution=0.05)
    p = with_values(default_params(), {"footprint": RECT, "inflation_radius": 0.6})
    sim = Simulator(grid, start=Pose2D(1.65, 1.0, 0.0), goal=(0.5, 1.0), params=p)
    # the front edge is 0.05 m from the wall (a disc of the circumscribed radius, 0.335 m,
    # would overlap it); turned 45 degrees nearer, a corner goes in
    assert sim.snapshot.clearance == pytest.approx(0.05)
    assert sim.clearance_at(np.array([1.7, 1.0]), 0.0) == pytest.approx(0.0, abs=1e-9)
    assert sim.clearance_at(np.array([1.7, 1.0]), math.pi / 4) < 0.0
    assert sim.clearance_at(np.array([1.7, 1.0]), math.pi / 2) == pytest.approx(0.15)


def _l_corridor() -> OccupancyGrid:
    """A 0.6 m corridor along +x (y in [0.4, 1.0)) turning up along +y (x in [3.4, 4.0))."""
    data = np.full((100, 100), 100, dtype=np.int8)
    data[8:20, 4:80] = 0  # the x leg
    data[8:90, 68:80] = 0  # the y leg
    return OccupancyGrid(data, resolution=0.05)


def test_the_planner_checks_the_polygon_heading_along_the_plan() -> None:
    from planner.navigation.global_navigator import GlobalNavigator

    events: list[tuple[str, str]] = []
    grid = _l_corridor()
    long_thin = [[0.5, 0.1], [-0.5, 0.1], [-0.5, -0.1], [0.5, -0.1]]  # 1.0 m x 0.2 m
    p = with_values(default_params(), {"footprint": long_thin, "inflation_radius": 0.6})
    nav = GlobalNavigator(grid, p, on_event=lambda k, r, m: events.append((k, m)))
    nav.set_goal(np.array([3.7, 4.0]), None)
    out = nav.plan_initial(0.0, Pose2D(1.0, 0.7, 0.0))
    assert out.plan is not None  # the point planner finds the way (0.15 m inscribed zone)
    # ... but a 1 m robot heading along it does not fit round the corner
    assert nav.footprint_conflict is not None
    x, y = nav.footprint_conflict
    assert 2.6 < x < 4.0 and 0.4 < y < 1.8  # near the corner
    assert any(k == "footprint" for k, _ in events)
    # the check agrees with the kernel: the padded polygon there overlaps a wall
    from planner.navigation.footprint_check import path_headings, plan_footprint_conflict

    k = plan_footprint_conflict(nav.costmap, robot_footprint(p), out.plan.path)
    assert k is not None and tuple(out.plan.path[k]) == (x, y)
    sc = StaticClearance(grid, lethal_threshold=65)
    th = float(path_headings(out.plan.path)[k])
    assert sc.of_footprint(robot_footprint(p), Pose2D(x, y, th)) < 0.0
    # a short robot (or a disc) fits: no conflict, no event
    for fp in ("[[0.15, 0.1], [-0.15, 0.1], [-0.15, -0.1], [0.15, -0.1]]", "[]"):
        events.clear()
        nav.set_params(with_values(p, {"footprint": fp}))
        nav.set_goal(np.array([3.7, 4.0]), None)
        assert nav.plan_initial(0.0, Pose2D(1.0, 0.7, 0.0)).plan is not None
        assert nav.footprint_conflict is None
        assert not any(k == "footprint" for k, _ in events)

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from planner.sim.cell_walk import (
    _NO_FIELD,
    _cast_one,
    cast_rays,
    ray_disc_intersections,
    skip_field,
)
from planner.sim.lidar import LaserConfig, simulate_scan
from planner.sim.ray_caster import RayCaster
from planner.types import LaserScan, Pose2D
from planner.world.grid import GridGeometry

RES = 0.1
GEOM = GridGeometry(20, 20, RES)
#: robot at the centre of cell (5, 10)
CENTRE = Pose2D(0.55, 1.05, 0.0)
EXACT = LaserConfig(noise_std=0.0)
FORWARD = 180  # index of the 0-rad beam in the default 360-beam full circle
LEFT = 270  # +pi/2


def _wall_x(ix: int, shape: tuple[int, int] = (20, 20)) -> NDArray[np.bool_]:
    occ = np.zeros(shape, dtype=bool)
    occ[:, ix] = True
    return occ


def _room(n: int = 40) -> NDArray[np.bool_]:
    occ = np.zeros((n, n), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return occ


# --- LaserConfig / LaserScan -----------------------------------------------------------------


def test_default_config_is_full_circle() -> None:
    cfg = LaserConfig()
    assert cfg.full_circle
    assert cfg.angle_increment == pytest.approx(2 * math.pi / 360)
    a = cfg.angles()
    assert a.shape == (360,)
    assert a[0] == -math.pi
    assert a[FORWARD] == pytest.approx(0.0, abs=1e-12)
    assert a[LEFT] == pytest.approx(math.pi / 2)
    assert a[-1] < math.pi  # exclusive end


def test_partial_span_includes_both_ends() -> None:
    cfg = LaserConfig(num_beams=181, angle_min=-math.pi / 2, angle_max=math.pi / 2)
    assert not cfg.full_circle
    assert cfg.angle_increment == pytest.approx(math.pi / 180)
    assert cfg.angles()[-1] == pytest.approx(math.pi / 2)
    single = LaserConfig(num_beams=1, angle_min=0.0, angle_max=1.0)
    assert single.angle_increment == 0.0
    np.testing.assert_array_equal(single.angles(), [0.0])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"num_beams": 0}, "num_beams"),
        ({"num_beams": 2.5}, "num_beams"),
        ({"angle_min": 1.0, "angle_max": 1.0}, "angle_max"),
        ({"angle_min": -4.0, "angle_max": 4.0}, "angle_min must be within \\[-pi, pi\\]"),
        ({"angle_min": 0.0, "angle_max": 3.5}, "angle_max must be within \\[-pi, pi\\]"),
        ({"dropout": 1.0}, "dropout"),
        ({"dropout": -0.1}, "dropout"),
        ({"offset_yaw": math.inf}, "offset_yaw"),
        ({"range_min": -0.1}, "range_min"),
        ({"range_min": 1.0, "range_max": 0.5}, "range_max"),
        ({"noise_std": -0.01}, "noise_std"),
        ({"offset_x": math.nan}, "offset_x"),
    ],
)
def test_config_validation(kwargs: dict[str, float], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        LaserConfig(**kwargs)  # type: ignore[arg-type]


def test_scan_fields() -> None:
    scan = simulate_scan(_wall_x(12), GEOM, CENTRE, EXACT, stamp=1.5)
    assert isinstance(scan, LaserScan)
    assert len(scan) == 360
    assert scan.ranges.shape == (360,)
    assert not scan.ranges.flags.writeable
    assert scan.stamp == 1.5
    assert scan.frame_id == "base_scan"
    assert scan.angle_min == -math.pi
    assert scan.angle_max == pytest.approx(math.pi - 2 * math.pi / 360)
    assert (scan.range_min, scan.range_max) == (0.12, 3.5)
    np.testing.assert_allclose(scan.angles(), EXACT.angles())


# --- static grid ------------------------------------------------------------------------------


def test_wall_straight_ahead_exact_distance() -> None:
    scan = simulate_scan(_wall_x(12), GEOM, CENTRE, EXACT)
    # wall cells start at x = 12 * 0.1; the robot is at the centre of cell 5 (x = 0.55)
    assert scan.ranges[FORWARD] == pytest.approx(1.2 - 0.55, abs=1e-12)
    # backwards the beam leaves the map at x = 0 without hitting anything
    assert scan.ranges[0] == math.inf


def test_wall_behind_and_sideways() -> None:
    occ = np.zeros((20, 20), dtype=bool)
    occ[:, 2] = True  # left part
    occ[15, :] = True  # row above
    r = cast_rays(occ, GEOM, (0.55, 1.05), np.array([math.pi, math.pi / 2, -math.pi / 2]), 10.0)
    assert r[0] == pytest.approx(0.55 - 0.3, abs=1e-12)
    assert r[1] == pytest.approx(1.5 - 1.05, abs=1e-12)
    assert r[2] == math.inf


def test_empty_map_all_inf() -> None:
    scan = simulate_scan(np.zeros((20, 20), bool), GEOM, CENTRE, EXACT)
    assert np.all(scan.ranges == math.inf)
    assert scan.points_world(CENTRE).shape == (0, 2)
    assert not scan.points_mask().any()


def test_non_zero_origin_geometry() -> None:
    geom = GridGeometry(60, 40, 0.05, origin_x=-3.2, origin_y=1.7)
    occ = np.zeros((40, 60), dtype=bool)
    occ[:, 50] = True
    occ[5, :] = True
    pose = Pose2D(-3.2 + 10.5 * 0.05, 1.7 + 20.5 * 0.05, 0.0)  # centre of cell (10, 20)
    scan = simulate_scan(occ, geom, pose, EXACT)
    assert scan.ranges[FORWARD] == pytest.approx((50 - 10.5) * 0.05, abs=1e-12)
    assert scan.ranges[90] == pytest.approx((20.5 - 6) * 0.05, abs=1e-12)  # -pi/2: row 5


def test_range_max_cuts_off() -> None:
    occ = _wall_x(12)
    cfg = LaserConfig(noise_std=0.0, range_max=0.6)
    assert simulate_scan(occ, GEOM, CENTRE, cfg).ranges[FORWARD] == math.inf
    r = cast_rays(occ, GEOM, (0.55, 1.05), np.array([0.0]), 0.65 + 1e-9)
    assert r[0] == pytest.approx(0.65)
    r = cast_rays(occ, GEOM, (0.55, 1.05), np.array([0.0]), 0.65 - 1e-9)
    assert r[0] == math.inf


def test_leaving_the_map_is_inf_even_with_infinite_range() -> None:
    r = cast_rays(_wall_x(12), GEOM, (0.55, 1.05), np.array([math.pi, 3.0]), math.inf)
    assert np.all(r == math.inf)


def test_origin_outside_map_enters_it() -> None:
    origin = (-1.0, 1.05)
    assert cast_rays(_wall_x(12), GEOM, origin, np.array([0.0]), 10.0)[0] == pytest.approx(2.2)
    assert cast_rays(_wall_x(0), GEOM, origin, np.array([0.0]), 10.0)[0] == pytest.approx(1.0)
    assert cast_rays(_wall_x(0), GEOM, origin, np.array([math.pi]), 10.0)[0] == math.inf
    assert cast_rays(_wall_x(0), GEOM, origin, np.array([0.0]), 0.9)[0] == math.inf


def test_origin_inside_occupied_is_zero() -> None:
    occ = _wall_x(5)
    r = cast_rays(occ, GEOM, (0.55, 1.05), np.linspace(-3, 3, 7), 3.5)
    np.testing.assert_array_equal(r, 0.0)
    # reported as -inf: closer than range_min (REP 117)
    scan = simulate_scan(occ, GEOM, CENTRE, EXACT)
    assert np.all(scan.ranges == -math.inf)


def test_range_min_reads_minus_inf() -> None:
    occ = _wall_x(6)  # 0.05 m ahead of the robot
    scan = simulate_scan(occ, GEOM, CENTRE, EXACT)
    assert scan.ranges[FORWARD] == -math.inf
    assert not scan.points_mask()[FORWARD]
    cfg = LaserConfig(noise_std=0.0, range_min=0.0)
    assert simulate_scan(occ, GEOM, CENTRE, cfg).ranges[FORWARD] == pytest.approx(0.05)


def test_sensor_offset() -> None:
    pose = Pose2D(0.45, 1.05, 0.0)
    cfg = LaserConfig(noise_std=0.0, offset_x=0.1)
    scan = simulate_scan(_wall_x(12), GEOM, pose, cfg)
    assert scan.ranges[FORWARD] == pytest.approx(0.65, abs=1e-12)
    pts = scan.points_world(pose, offset_x=0.1)
    np.testing.assert_allclose(pts[:, 0], 1.2, atol=1e-9)


def test_heading_rotates_the_scan() -> None:
    pose = Pose2D(0.55, 1.05, math.pi / 2)
    occ = np.zeros((20, 20), dtype=bool)
    occ[15, :] = True
    scan = simulate_scan(occ, GEOM, pose, EXACT)
    assert scan.ranges[FORWARD] == pytest.approx(1.5 - 1.05, abs=1e-12)


def test_points_world_lie_on_the_wall() -> None:
    scan = simulate_scan(_wall_x(12), GEOM, CENTRE, EXACT)
    pts = scan.points_world(CENTRE)
    assert pts.shape == (int(scan.points_mask().sum()), 2)
    assert pts.shape[0] > 10
    np.testing.assert_allclose(pts[:, 0], 1.2, atol=1e-9)


def test_diagonal_staircase_does_not_leak() -> None:
    occ = np.zeros((6, 6), dtype=bool)
    for i in range(4):
        occ[3 - i, i] = True  # cells with ix + iy == 3, touching only at corners
    geom = GridGeometry(6, 6, RES)
    r = cast_rays(occ, geom, (0.05, 0.05), np.array([math.pi / 4]), 10.0)
    assert r[0] == pytest.approx(1.5 * math.sqrt(2) * RES, abs=1e-12)


def test_exact_corner_tie_counts_touching_cells() -> None:
    d = math.sqrt(0.5)
    for cell in [(1, 0), (0, 1)]:
        occ = np.zeros((4, 4), dtype=bool)
        occ[cell[1], cell[0]] = True
        assert _cast_one(occ, _NO_FIELD, 0.5, 0.5, d, d, 100.0) == pytest.approx(math.sqrt(0.5))
    occ = np.zeros((4, 4), dtype=bool)
    assert _cast_one(occ, _NO_FIELD, 0.5, 0.5, d, d, 100.0) == math.inf


def test_cast_rays_input_validation() -> None:
    with pytest.raises(ValueError, match="shape"):
        cast_rays(np.zeros((5, 5), bool), GEOM, (0.5, 0.5), np.array([0.0]), 1.0)
    with pytest.raises(ValueError, match="range_max"):
        cast_rays(np.zeros((20, 20), bool), GEOM, (0.5, 0.5), np.array([0.0]), 0.0)
    with pytest.raises(ValueError, match="origin"):
        cast_rays(np.zeros((20, 20), bool), GEOM, (math.nan, 0.5), np.array([0.0]), 1.0)
    r = cast_rays(_wall_x(12), GEOM, (0.55, 1.05), np.array([math.nan, 0.0]), 1.0)
    assert math.isnan(r[0])
    assert r[1] == pytest.approx(0.65)


# --- discs ------------------------------------------------------------------------------------


def _disc_distance(o: tuple[float, float], a: float, c: tuple[float, float], r: float) -> float:
    ux, uy = math.cos(a), math.sin(a)
    along = (c[0] - o[0]) * ux + (c[1] - o[1]) * uy
    perp2 = (c[0] - o[0]) ** 2 + (c[1] - o[1]) ** 2 - along**2
    if along <= 0 or perp2 > r * r:
        return math.inf
    return along - math.sqrt(r * r - perp2)


def test_ray_disc_analytic() -> None:
    o = (0.5, -0.2)
    centres = np.array([[3.0, 0.0], [-2.0, 1.0]])
    radii = np.array([1.0, 0.5])
    angles = np.linspace(-math.pi, math.pi, 721)
    got = ray_disc_intersections(o, angles, centres, radii)
    want = [
        min(_disc_distance(o, a, (3.0, 0.0), 1.0), _disc_distance(o, a, (-2.0, 1.0), 0.5))
        for a in angles
    ]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    assert np.isfinite(got).any()
    assert np.isinf(got).any()


def test_ray_disc_special_cases() -> None:
    # tangent ray
    assert ray_disc_intersections((0.0, 0.0), [0.0], [[2.0, 1.0]], [1.0])[0] == pytest.approx(2.0)
    # disc behind
    assert ray_disc_intersections((0.0, 0.0), [0.0], [[-2.0, 0.0]], [1.0])[0] == math.inf
    # origin inside / on a disc -> 0 for every ray
    np.testing.assert_array_equal(
        ray_disc_intersections((0.0, 0.0), [0.0, 1.0], [[0.2, 0.0], [5.0, 5.0]], [0.5, 1.0]), 0.0
    )
    np.testing.assert_array_equal(ray_disc_intersections((1.0, 0.0), [2.0], [[0.0, 0.0]], [1.0]), 0)
    # no discs
    out = ray_disc_intersections((0.0, 0.0), [0.0, 1.0], np.zeros((0, 2)), np.zeros(0))
    np.testing.assert_array_equal(out, math.inf)
    with pytest.raises(ValueError, match="radii"):
        ray_disc_intersections((0.0, 0.0), [0.0], [[1.0, 1.0]], [1.0, 2.0])


def test_disc_obstacle_in_scan() -> None:
    occ = np.zeros((20, 20), dtype=bool)
    scan = simulate_scan(
        occ, GEOM, CENTRE, EXACT, obstacles_xy=np.array([[1.5, 1.05]]), obstacles_r=np.array([0.2])
    )
    assert scan.ranges[FORWARD] == pytest.approx(1.5 - 0.2 - 0.55, abs=1e-12)
    a = EXACT.angles()[FORWARD + 5]
    assert scan.ranges[FORWARD + 5] == pytest.approx(
        _disc_distance((0.55, 1.05), a, (1.5, 1.05), 0.2), abs=1e-12
    )
    assert scan.ranges[0] == math.inf


@pytest.mark.parametrize(("disc_x", "expected"), [(1.0, 1.0 - 0.2 - 0.55), (2.0, 1.2 - 0.55)])
def test_min_of_grid_and_discs(disc_x: float, expected: float) -> None:
    scan = simulate_scan(
        _wall_x(12),
        GEOM,
        CENTRE,
        EXACT,
        obstacles_xy=np.array([[disc_x, 1.05]]),
        obstacles_r=np.array([0.2]),
    )
    assert scan.ranges[FORWARD] == pytest.approx(expected, abs=1e-12)


def test_disc_beyond_range_max_is_inf() -> None:
    cfg = LaserConfig(noise_std=0.0, range_max=1.0)
    scan = simulate_scan(
        np.zeros((20, 20), bool),
        GEOM,
        CENTRE,
        cfg,
        obstacles_xy=np.array([[3.0, 1.05]]),
        obstacles_r=np.array([0.2]),
    )
    assert scan.ranges[FORWARD] == math.inf


def test_obstacle_arguments_come_in_pairs() -> None:
    occ = np.zeros((20, 20), dtype=bool)
    with pytest.raises(ValueError, match="obstacles_r"):
        simulate_scan(occ, GEOM, CENTRE, EXACT, obstacles_xy=np.array([[1.0, 1.0]]))
    with pytest.raises(ValueError, match="obstacles_xy"):
        simulate_scan(occ, GEOM, CENTRE, EXACT, obstacles_r=np.array([1.0]))


# --- noise ------------------------------------------------------------------------------------

ROOM_GEOM = GridGeometry(40, 40, 0.05)
ROOM_POSE = Pose2D(1.0, 1.0, 0.3)


def test_noise_is_reproducible_and_seed_dependent() -> None:
    occ = _room()
    cfg = LaserConfig()
    a = simulate_scan(occ, ROOM_GEOM, ROOM_POSE, cfg, rng=np.random.default_rng(42))
    b = simulate_scan(occ, ROOM_GEOM, ROOM_POSE, cfg, rng=np.random.default_rng(42))
    c = simulate_scan(occ, ROOM_GEOM, ROOM_POSE, cfg, rng=np.random.default_rng(43))
    np.testing.assert_array_equal(a.ranges, b.ranges)
    assert not np.array_equal(a.ranges, c.ranges)
    clean = simulate_scan(occ, ROOM_GEOM, ROOM_POSE, cfg)
    assert np.all(np.isfinite(clean.ranges))
    assert not np.array_equal(a.ranges, clean.ranges)


def test_noise_std_matches_config() -> None:
    occ = _room()
    cfg = LaserConfig(noise_std=0.02)
    clean = simulate_scan(occ, ROOM_GEOM, ROOM_POSE, cfg).ranges
    rng = np.random.default_rng(0)
    residuals = np.concatenate(
        [simulate_scan(occ, ROOM_GEOM, ROOM_POSE, cfg, rng=rng).ranges - clean for _ in range(50)]
    )
    assert residuals.shape == (50 * 360,)
    assert np.std(residuals) == pytest.approx(0.02, rel=0.05)
    assert abs(np.mean(residuals)) < 0.001


@pytest.mark.parametrize("occ", [np.zeros((40, 40), bool), _room()], ids=["empty", "room"])
@pytest.mark.parametrize("noise_std", [0.0, 0.01])
def test_draws_exactly_one_normal_per_beam(occ: NDArray[np.bool_], noise_std: float) -> None:
    cfg = LaserConfig(noise_std=noise_std, num_beams=90)
    rng = np.random.default_rng(5)
    simulate_scan(occ, ROOM_GEOM, ROOM_POSE, cfg, rng=rng)
    ref = np.random.default_rng(5)
    ref.standard_normal(90)
    assert rng.random() == ref.random()


def test_noise_only_on_finite_hits() -> None:
    cfg = LaserConfig(noise_std=0.05)
    scan = simulate_scan(_wall_x(12), GEOM, CENTRE, cfg, rng=np.random.default_rng(1))
    z = np.random.default_rng(1).standard_normal(360)
    assert scan.ranges[0] == math.inf
    assert scan.ranges[FORWARD] == pytest.approx(0.65 + 0.05 * z[FORWARD], abs=1e-12)


# --- comparison with a brute-force ray march --------------------------------------------------

STEP = 0.02  # march step, cells
MARGIN = 1e-7  # cells; absorbs rounding of world <-> grid conversions


def _march_bounds(
    occ: NDArray[np.bool_], g: tuple[float, float], angle: float, rmax: float
) -> tuple[float, float]:
    """Bounds (cells) on the first hit from a fine-step ray march in grid units.

    lower: the first sample within STEP/2 of an occupied cell comes at most STEP/2 after the
    first touch, so the hit cannot be earlier than that sample minus STEP/2.
    upper: the first sample that is strictly inside an occupied cell (within ``rmax``).
    """
    ys, xs = np.nonzero(occ)
    if xs.size == 0:
        return math.inf, math.inf
    h, w = occ.shape
    # beyond the farthest map corner every sample is outside the map
    far = max(math.hypot(cx - g[0], cy - g[1]) for cx in (0, w) for cy in (0, h))
    t = np.arange(0.0, min(rmax, far) + 2 * STEP, STEP)
    px = g[0] + t * math.cos(angle)
    py = g[1] + t * math.sin(angle)
    ddx = np.maximum(np.maximum(xs[None, :] - px[:, None], px[:, None] - xs[None, :] - 1), 0)
    ddy = np.maximum(np.maximum(ys[None, :] - py[:, None], py[:, None] - ys[None, :] - 1), 0)
    near = (np.hypot(ddx, ddy) <= STEP / 2 + MARGIN).any(axis=1)
    lower = t[near][0] - STEP / 2 - MARGIN if near.any() else math.inf
    cx0, cx1 = np.floor(px - MARGIN).astype(int), np.floor(px + MARGIN).astype(int)
    cy0, cy1 = np.floor(py - MARGIN).astype(int), np.floor(py + MARGIN).astype(int)
    ok = (cx0 == cx1) & (cy0 == cy1) & (cx0 >= 0) & (cx0 < w) & (cy0 >= 0) & (cy0 < h)
    ok &= t <= rmax - MARGIN
    inside = np.zeros(t.shape, dtype=bool)
    inside[ok] = occ[cy0[ok], cx0[ok]]
    upper = t[inside][0] + MARGIN if inside.any() else math.inf
    return lower, upper


@st.composite
def _random_grids(draw: st.DrawFn) -> NDArray[np.bool_]:
    h = draw(st.integers(1, 12))
    w = draw(st.integers(1, 12))
    density = draw(st.floats(0.05, 0.6))
    seed = draw(st.integers(0, 2**32 - 1))
    return np.random.default_rng(seed).random((h, w)) < density


@settings(max_examples=200, deadline=None)
@given(
    occ=_random_grids(),
    fx=st.floats(-0.3, 1.3),
    fy=st.floats(-0.3, 1.3),
    angles=st.lists(st.floats(-math.pi, math.pi), min_size=1, max_size=8),
    rmax_cells=st.one_of(st.floats(0.1, 20.0), st.just(50.0)),
    res=st.sampled_from([1.0, 0.05, 0.3]),
    ox=st.floats(-5.0, 5.0),
    oy=st.floats(-5.0, 5.0),
)
@pytest.mark.slow
def test_cast_rays_matches_ray_march(
    occ: NDArray[np.bool_],
    fx: float,
    fy: float,
    angles: list[float],
    rmax_cells: float,
    res: float,
    ox: float,
    oy: float,
) -> None:
    h, w = occ.shape
    gx, gy = fx * w, fy * h  # origin in cells, inside the map or up to 30 % outside it
    geom = GridGeometry(w, h, res, ox, oy)
    origin = (ox + gx * res, oy + gy * res)
    got = cast_rays(occ, geom, origin, np.array(angles), rmax_cells * res) / res
    for a, d in zip(angles, got, strict=True):
        lower, upper = _march_bounds(occ, (gx, gy), a, rmax_cells)
        assert lower <= d <= upper, (a, d, lower, upper)
        if math.isfinite(d):
            assert d <= rmax_cells * (1 + 1e-12)


def test_cast_rays_matches_ray_march_on_random_grids() -> None:
    rng = np.random.default_rng(1234)
    finite = 0
    for _ in range(150):
        h, w = rng.integers(2, 13, size=2)
        occ = rng.random((h, w)) < rng.uniform(0.05, 0.5)
        res = float(rng.choice([1.0, 0.05, 0.3]))
        ox, oy = rng.uniform(-5, 5, size=2)
        gx, gy = rng.uniform(-0.3, 1.3) * w, rng.uniform(-0.3, 1.3) * h
        rmax_cells = float(rng.choice([rng.uniform(0.5, 10.0), 50.0]))
        angles = rng.uniform(-math.pi, math.pi, size=12)
        geom = GridGeometry(int(w), int(h), res, ox, oy)
        origin = (ox + gx * res, oy + gy * res)
        got = cast_rays(occ, geom, origin, angles, rmax_cells * res) / res
        for a, d in zip(angles, got, strict=True):
            lower, upper = _march_bounds(occ, (gx, gy), float(a), rmax_cells)
            assert lower <= d <= upper, (a, d, lower, upper)
            finite += math.isfinite(d) and d > 0
    assert finite > 300  # the comparison is not vacuous


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    density=st.sampled_from([0.0, 0.002, 0.02, 0.1, 0.3]),
    h=st.integers(3, 90),
    w=st.integers(3, 90),
)
def test_skip_field_gives_identical_ranges(seed: int, density: float, h: int, w: int) -> None:
    """Sphere tracing over the distance field must never change a range."""
    rng = np.random.default_rng(seed)
    occ = rng.random((h, w)) < density
    geo = GridGeometry(w, h, 0.05, -0.3, 0.7)
    origin = (
        geo.origin_x + rng.uniform(-0.2, w * 0.05 + 0.2),
        geo.origin_y + rng.uniform(-0.2, h * 0.05 + 0.2),
    )
    ang = rng.uniform(-np.pi, np.pi, 64)
    plain = cast_rays(occ, geo, origin, ang, 3.5)
    fast = cast_rays(occ, geo, origin, ang, 3.5, distance_cells=skip_field(occ))
    assert np.array_equal(np.isinf(plain), np.isinf(fast))
    assert np.allclose(plain, fast, rtol=0.0, atol=1e-9)  # inf == inf for allclose


def test_skip_field_shape_is_checked() -> None:
    occ = np.zeros((10, 12), dtype=bool)
    geo = GridGeometry(12, 10, 0.05)
    with pytest.raises(ValueError, match="distance_cells"):
        cast_rays(
            occ, geo, (0.2, 0.2), np.zeros(3), 3.5, distance_cells=np.zeros((3, 3), np.float32)
        )


# --- RayCaster (wall segments): the same ranges as the cell walk ------------------------------


def _random_laser(rng: np.random.Generator) -> LaserConfig:
    n = int(rng.choice([2, 7, 90, 360, 1081]))
    rmax = float(rng.uniform(0.3, 30.0))
    if rng.random() < 0.5:
        return LaserConfig(num_beams=n, noise_std=0.0, range_min=0.0, range_max=rmax)
    a0 = float(rng.uniform(-math.pi, 0.0))
    a1 = float(rng.uniform(a0 + 0.01, math.pi))
    return LaserConfig(
        num_beams=n, noise_std=0.0, range_min=0.0, range_max=rmax, angle_min=a0, angle_max=a1
    )


@settings(max_examples=200, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    density=st.sampled_from([0.0, 0.002, 0.02, 0.1, 0.3, 0.7]),
    h=st.integers(1, 90),
    w=st.integers(1, 90),
    walls=st.booleans(),
)
def test_ray_caster_matches_the_cell_walk(
    seed: int, density: float, h: int, w: int, walls: bool
) -> None:
    """Random maps (noise, or rooms with walls), poses in and around the map (also inside
    walls), full and partial fields of view: the hits equal :func:`cast_rays`'s plain walk."""
    rng = np.random.default_rng(seed)
    occ = rng.random((h, w)) < density
    if walls:
        occ[:, rng.integers(0, w)] = True
        occ[rng.integers(0, h), :] = True
    res = float(rng.choice([0.05, 0.1, 1.0]))
    geo = GridGeometry(w, h, res, *rng.uniform(-3.0, 3.0, 2))
    caster = RayCaster(occ)
    cfg = _random_laser(rng)
    for _ in range(4):
        pose = Pose2D(
            geo.origin_x + rng.uniform(-0.2, 1.2) * w * res,
            geo.origin_y + rng.uniform(-0.2, 1.2) * h * res,
            rng.uniform(-10.0, 10.0),
        )
        ref = cast_rays(occ, geo, (pose.x, pose.y), pose.theta + cfg.angles(), cfg.range_max)
        got = simulate_scan(occ, geo, pose, cfg, caster=caster).ranges
        assert np.array_equal(np.isinf(ref), np.isinf(got))
        np.testing.assert_allclose(got, ref, rtol=0.0, atol=1e-9)


def test_ray_caster_on_the_house_with_discs_and_noise() -> None:
    """The whole scan (discs, noise, REP 117) equals the cell walk's on the bundled house,
    and the comparison is not vacuous."""
    from planner.world.maps import load_map_yaml

    grid = load_map_yaml("maps/house.yaml").grid
    occ = grid.data >= 65
    caster = RayCaster(occ)
    rng = np.random.default_rng(3)
    g = grid.geometry
    finite = 0
    for _ in range(200):
        pose = Pose2D(
            g.origin_x + rng.uniform(0, g.width * g.resolution),
            g.origin_y + rng.uniform(0, g.height * g.resolution),
            rng.uniform(-math.pi, math.pi),
        )
        xy = pose.x + rng.uniform(-2, 2, (3, 1)), pose.y + rng.uniform(-2, 2, (3, 1))
        discs = np.hstack(xy)
        radii = rng.uniform(0.05, 0.4, 3)
        kw = {"obstacles_xy": discs, "obstacles_r": radii}
        a = simulate_scan(occ, g, pose, LaserConfig(), rng=np.random.default_rng(9), **kw)
        b = simulate_scan(
            occ, g, pose, LaserConfig(), rng=np.random.default_rng(9), caster=caster, **kw
        )
        assert np.array_equal(np.isinf(a.ranges), np.isinf(b.ranges))
        np.testing.assert_allclose(b.ranges, a.ranges, rtol=0.0, atol=1e-9)
        finite += int(np.isfinite(a.ranges).sum())
    assert finite > 20_000


def test_ray_caster_corners_origin_inside_and_outside() -> None:
    occ = np.zeros((6, 6), dtype=bool)
    for i in range(4):
        occ[3 - i, i] = True  # a diagonal staircase touching only at corners
    geom = GridGeometry(6, 6, RES)
    caster = RayCaster(occ)
    one = LaserConfig(num_beams=2, angle_min=0.0, angle_max=0.1, noise_std=0.0, range_min=0.0)
    scan = simulate_scan(occ, geom, Pose2D(0.05, 0.05, math.pi / 4), one, caster=caster)
    assert scan.ranges[0] == pytest.approx(1.5 * math.sqrt(2) * RES, abs=1e-12)  # no leak
    inside = simulate_scan(occ, geom, Pose2D(0.35, 0.05, 0.0), EXACT, caster=caster)
    assert np.all(inside.ranges == -np.inf)  # 0 m, below range_min
    # outside the map, looking back at it: the first wall crossed on the map border
    occ2 = _wall_x(0)
    out = simulate_scan(occ2, GEOM, Pose2D(-0.5, 1.05, 0.0), EXACT, caster=RayCaster(occ2)).ranges
    assert out[FORWARD] == pytest.approx(0.5) and out[0] == math.inf
    assert RayCaster(np.zeros((4, 4), bool)).segments.shape == (0, 5)


def test_a_scan_made_around_new_ranges_equals_the_constructed_one() -> None:
    """LaserScan._of_new_ranges (the simulator's no-copy path) sets every field as the
    constructor does (a field added to LaserScan must be added there too)."""
    import dataclasses

    from planner.types import LaserScan

    r = np.array([1.0, np.inf, 2.0])
    a = LaserScan._of_new_ranges(-1.0, 1.0, 1.0, 0.1, 3.5, r.copy(), 2.5)
    b = LaserScan(-1.0, 1.0, 1.0, 0.1, 3.5, r, 2.5)
    for f in dataclasses.fields(LaserScan):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(vb, np.ndarray):
            assert np.array_equal(va, vb) and not va.flags.writeable
        else:
            assert va == vb, f.name
    # anything but a 1-D float64 array takes the copying constructor
    c = LaserScan._of_new_ranges(-1.0, 1.0, 1.0, 0.1, 3.5, np.array([1, 2]), 0.0)  # type: ignore[arg-type]
    assert c.ranges.dtype == np.float64

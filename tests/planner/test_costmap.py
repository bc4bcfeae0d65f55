"""Tests for planner.world.costmap (costmap_2d inflation) and planner.world.edt (exact EDT)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.ndimage as ndi
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from planner.world.costmap import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    cost_from_distance,
    inflate,
)
from planner.world.edt import distance_to_features
from planner.world.grid import OccupancyGrid

RES = 0.05
R_IN = 0.105
R_INF = 0.55
K = 10.0
PROPS = settings(max_examples=60, deadline=None)


def curve(d: float, r_in: float = R_IN, r_inf: float = R_INF, k: float = K) -> int:
    """InflationLayer::computeCost, written out once more for the tests."""
    if d == 0.0:
        return LETHAL_OBSTACLE
    if d <= r_in:
        return INSCRIBED_INFLATED_OBSTACLE
    if d <= r_inf:
        return int(252 * math.exp(-k * (d - r_in)))
    return FREE_SPACE


def expected_costs(lethal: list[tuple[int, int]], shape: tuple[int, int]) -> np.ndarray:
    """Brute force: cost of every cell from the nearest of the lethal cells ``(ix, iy)``."""
    h, w = shape
    out = np.zeros(shape, dtype=np.int64)
    for iy in range(h):
        for ix in range(w):
            d = min(math.sqrt((ix - x) ** 2 + (iy - y) ** 2) for x, y in lethal) * RES
            out[iy, ix] = curve(d)
    return out


def grid_of(data: np.ndarray) -> OccupancyGrid:
    return OccupancyGrid(np.asarray(data, dtype=np.int8), resolution=RES)


def inflate_default(grid: OccupancyGrid, **kw: object) -> np.ndarray:
    return inflate(
        grid, inscribed_radius=R_IN, inflation_radius=R_INF, cost_scaling_factor=K, **kw
    ).cost


# ---------------------------------------------------------------------------------------------
# exact values on literal grids


def test_single_lethal_cell_exact_curve() -> None:
    data = np.zeros((25, 30), dtype=np.int8)
    data[12, 7] = 100  # (ix, iy) = (7, 12)
    cost = inflate_default(grid_of(data))
    assert cost.dtype == np.uint8
    assert cost[12, 7] == LETHAL_OBSTACLE
    # inscribed: d = 0.05, 0.0707, 0.1 <= 0.105
    for dx, dy in ((1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, -1), (2, 0), (0, -2)):
        assert cost[12 + dy, 7 + dx] == INSCRIBED_INFLATED_OBSTACLE
    # a few values of int(252 * exp(-10 * (d - 0.105))), worked out by hand
    assert cost[13, 9] == 235  # d = sqrt(5) * 0.05 = 0.1118
    assert cost[12, 10] == 160  # d = 0.15
    assert cost[14, 9] == 175  # d = 0.1414
    assert cost[12, 12] == 59  # d = 0.25
    assert cost[12, 17] == 4  # d = 0.50
    assert cost[12, 18] == 2  # d = 0.55 == inflation_radius, still inflated
    assert cost[12, 19] == FREE_SPACE  # d = 0.60
    assert cost[20, 14] == 3  # d = sqrt(113) * 0.05 = 0.5315
    # every cell
    np.testing.assert_array_equal(cost, expected_costs([(7, 12)], data.shape))


def test_two_lethal_cells_take_the_nearest() -> None:
    data = np.zeros((12, 20), dtype=np.int8)
    data[3, 2] = 100
    data[8, 15] = 100
    cost = inflate_default(grid_of(data))
    np.testing.assert_array_equal(cost, expected_costs([(2, 3), (15, 8)], data.shape))


def test_no_obstacle_is_all_free_with_infinite_distance() -> None:
    cm = inflate(
        grid_of(np.zeros((5, 7))),
        inscribed_radius=R_IN,
        inflation_radius=R_INF,
        cost_scaling_factor=K,
    )
    assert np.all(cm.cost == FREE_SPACE)
    assert np.all(np.isinf(cm.distance))


def test_distance_is_metres_to_the_nearest_lethal_cell() -> None:
    data = np.zeros((6, 9), dtype=np.int8)
    data[1, 1] = 100
    cm = inflate(
        grid_of(data), inscribed_radius=R_IN, inflation_radius=R_INF, cost_scaling_factor=K
    )
    assert cm.distance[1, 1] == 0.0
    assert cm.distance[5, 4] == pytest.approx(5 * RES)  # 3-4-5 triangle
    assert cm.resolution == RES
    assert cm.shape == (6, 9)


@pytest.mark.parametrize(
    ("mode", "expect_near", "expect_mid", "expect_far"),
    [
        # "unknown": 255 unless the inflated cost is inscribed or lethal
        ("unknown", INSCRIBED_INFLATED_OBSTACLE, NO_INFORMATION, NO_INFORMATION),
        # "lethal": unknown cells are obstacles themselves
        ("lethal", LETHAL_OBSTACLE, LETHAL_OBSTACLE, LETHAL_OBSTACLE),
        # "free": unknown cells are free space, inflated from the lethal cell only
        ("free", INSCRIBED_INFLATED_OBSTACLE, 160, FREE_SPACE),
    ],
)
def test_unknown_modes(mode: str, expect_near: int, expect_mid: int, expect_far: int) -> None:
    data = np.zeros((15, 40), dtype=np.int8)
    data[7, 5] = 100
    data[7, 6] = -1  # d = 0.05 from the lethal cell (inscribed)
    data[7, 8] = -1  # d = 0.15 (on the curve)
    data[7, 35] = -1  # d = 1.5 (beyond the inflation radius)
    cost = inflate_default(grid_of(data), unknown_mode=mode)
    assert cost[7, 5] == LETHAL_OBSTACLE
    assert cost[7, 6] == expect_near
    assert cost[7, 8] == expect_mid
    assert cost[7, 35] == expect_far
    if mode == "lethal":
        # inflation around the unknown cells too
        assert cost[7, 36] == INSCRIBED_INFLATED_OBSTACLE
        assert cost[7, 38] == 160
        np.testing.assert_array_equal(
            cost, expected_costs([(5, 7), (6, 7), (8, 7), (35, 7)], data.shape)
        )
    else:
        # the known cells are inflated from the lethal cell only
        ref = expected_costs([(5, 7)], data.shape)
        known = data >= 0
        np.testing.assert_array_equal(cost[known], ref[known])
        assert cost[7, 36] == FREE_SPACE


def test_unknown_mode_unknown_keeps_255_on_the_curve_but_not_inside() -> None:
    data = np.full((9, 9), -1, dtype=np.int8)
    data[4, 4] = 100
    cost = inflate_default(grid_of(data))
    ref = expected_costs([(4, 4)], data.shape)
    want = np.where(ref >= INSCRIBED_INFLATED_OBSTACLE, ref, NO_INFORMATION)
    np.testing.assert_array_equal(cost, want)


def test_lethal_threshold() -> None:
    data = np.zeros((9, 9), dtype=np.int8)
    data[4, 4] = 70
    data[0, 0] = 99
    default = inflate_default(grid_of(data))
    assert np.all(default == FREE_SPACE)  # below 100: not lethal, and not inflated
    low = inflate_default(grid_of(data), lethal_threshold=65)
    assert low[4, 4] == LETHAL_OBSTACLE
    assert low[0, 0] == LETHAL_OBSTACLE
    np.testing.assert_array_equal(low, expected_costs([(4, 4), (0, 0)], data.shape))
    exact = inflate_default(grid_of(data), lethal_threshold=70)
    assert exact[4, 4] == LETHAL_OBSTACLE and exact[0, 0] == LETHAL_OBSTACLE
    above = inflate_default(grid_of(data), lethal_threshold=71)  # only the 99 cell is lethal
    np.testing.assert_array_equal(above, expected_costs([(0, 0)], data.shape))
    assert above[4, 4] == 42  # inflated from (0, 0): d = sqrt(32) * 0.05


def test_cost_arrays_are_read_only() -> None:
    data = np.zeros((4, 4), dtype=np.int8)
    data[0, 0] = 100
    cm = inflate(
        grid_of(data), inscribed_radius=R_IN, inflation_radius=R_INF, cost_scaling_factor=K
    )
    with pytest.raises(ValueError):
        cm.cost[0, 0] = 0
    with pytest.raises(ValueError):
        cm.distance[0, 0] = 1.0


def test_cost_at_reads_lethal_outside_the_map() -> None:
    data = np.zeros((4, 6), dtype=np.int8)
    data[1, 2] = 100
    cm = inflate(
        grid_of(data), inscribed_radius=R_IN, inflation_radius=R_INF, cost_scaling_factor=K
    )
    pts = np.array([[2.5 * RES, 1.5 * RES], [-0.01, 0.0], [0.0, 10.0], [5.5 * RES, 3.5 * RES]])
    got = cm.cost_at(pts)
    assert got.tolist() == [LETHAL_OBSTACLE, LETHAL_OBSTACLE, LETHAL_OBSTACLE, int(cm.cost[3, 5])]


# ---------------------------------------------------------------------------------------------
# cost_from_distance


def test_cost_from_distance_literal_values() -> None:
    d = np.array([0.0, 0.05, 0.105, 0.15, 0.25, 0.55, 0.56, np.inf])
    got = cost_from_distance(
        d, inscribed_radius=R_IN, inflation_radius=R_INF, cost_scaling_factor=K
    )
    assert got.dtype == np.uint8
    assert got.tolist() == [254, 253, 253, 160, 59, 2, 0, 0]
    assert [curve(float(v)) for v in d] == got.tolist()


@PROPS
@given(
    occ=arrays(np.bool_, st.tuples(st.integers(1, 30), st.integers(1, 30))),
    res=st.sampled_from([0.025, 0.05, 0.1, 1.0]),
    r_in=st.floats(0.0, 0.3),
    extra=st.floats(0.0, 1.0),
    k=st.floats(0.1, 25.0),
)
def test_cost_from_distance_matches_the_kernel(
    occ: np.ndarray, res: float, r_in: float, extra: float, k: float
) -> None:
    grid = OccupancyGrid.from_bool(occ, resolution=res)
    cm = inflate(grid, inscribed_radius=r_in, inflation_radius=r_in + extra, cost_scaling_factor=k)
    want = cost_from_distance(
        cm.distance, inscribed_radius=r_in, inflation_radius=r_in + extra, cost_scaling_factor=k
    )
    np.testing.assert_array_equal(cm.cost, want)


# ---------------------------------------------------------------------------------------------
# exact Euclidean distance transform


@PROPS
@given(
    feature=arrays(
        np.bool_,
        st.tuples(st.integers(1, 40), st.integers(1, 40)),
        elements=st.booleans(),
    ),
    res=st.sampled_from([1.0, 0.05, 0.3]),
)
@example(feature=np.array([[False, True, False, False, False]]), res=1.0)  # 1 x N
@example(feature=np.array([[False], [False], [True], [False]]), res=0.05)  # N x 1
@example(feature=np.ones((6, 4), dtype=bool), res=1.0)  # all features
@example(feature=np.ones((1, 1), dtype=bool), res=1.0)
@example(feature=np.eye(7, dtype=bool)[::-1], res=0.05)
def test_edt_matches_scipy(feature: np.ndarray, res: float) -> None:
    got = distance_to_features(feature, resolution=res)
    assert got.shape == feature.shape
    if not feature.any():
        assert np.all(np.isinf(got))
        return
    want = ndi.distance_transform_edt(~feature) * res
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0.0)
    assert np.all(got[feature] == 0.0)


@pytest.mark.parametrize("shape", [(1, 1), (1, 17), (13, 1), (8, 8)])
def test_edt_all_free_is_inf(shape: tuple[int, int]) -> None:
    assert np.all(np.isinf(distance_to_features(np.zeros(shape, dtype=bool))))


def test_edt_sparse_large_distances() -> None:
    feat = np.zeros((300, 200), dtype=bool)
    feat[0, 0] = True
    feat[299, 150] = True
    got = distance_to_features(feat, resolution=0.05)
    np.testing.assert_allclose(got, ndi.distance_transform_edt(~feat) * 0.05, rtol=1e-12)


def test_edt_rejects_non_2d() -> None:
    with pytest.raises(ValueError, match="2-D"):
        distance_to_features(np.zeros((2, 2, 2), dtype=bool))


# ---------------------------------------------------------------------------------------------
# argument validation


@pytest.mark.parametrize(
    "kwargs",
    [
        {"inscribed_radius": math.nan},
        {"inflation_radius": math.nan},
        {"cost_scaling_factor": math.nan},
        {"inscribed_radius": -0.1},
        {"inflation_radius": -1.0},
        {"cost_scaling_factor": -2.0},
        {"inflation_radius": math.inf},
        {"unknown_mode": "maybe"},
    ],
)
def test_inflate_rejects_bad_arguments(kwargs: dict[str, object]) -> None:
    args: dict[str, object] = {
        "inscribed_radius": R_IN,
        "inflation_radius": R_INF,
        "cost_scaling_factor": K,
    }
    args.update(kwargs)
    with pytest.raises(ValueError):
        inflate(grid_of(np.zeros((3, 3))), **args)  # type: ignore[arg-type]

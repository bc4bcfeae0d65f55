"""Tests for planner.planning.astar (A* kernel, create_plan) and planner.planning.jps (JPS)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.ndimage as ndi
import scipy.sparse as sp
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.sparse.csgraph import dijkstra

from planner.bench.astar import length_matches, printed_precisions
from planner.errors import (
    GoalOccupied,
    GoalOutsideMapBounds,
    NoValidPathCouldBeFound,
    PlannerCancelled,
    PlannerError,
    PlannerTimedOut,
    StartOccupied,
    StartOutsideMapBounds,
)
from planner.planning.astar import (
    GlobalPlanner,
    GridSearch,
    Plan,
    PlannerOptions,
    create_plan,
    move_mask,
    traversal_factor,
)
from planner.planning.jps import MOVE_DX, MOVE_DY, jump_tables
from planner.planning.shortcut import _line_max_cost
from planner.world.costmap import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, Costmap, inflate
from planner.world.grid import GridGeometry, OccupancyGrid
from planner.world.maps import load_map_yaml, load_movingai_map, load_movingai_scen

SQRT2 = math.sqrt(2.0)
BENCH = Path(__file__).resolve().parents[3] / "shared" / "bench-data"
MOVINGAI = BENCH / "movingai"
ROSMAPS = BENCH / "rosmaps"
PROPS = settings(max_examples=120, deadline=None)

# 8-neighbour moves (dx, dy, step)
MOVES = [(1, 0, 1.0), (0, 1, 1.0), (-1, 0, 1.0), (0, -1, 1.0)] + [
    (dx, dy, SQRT2) for dx in (-1, 1) for dy in (-1, 1)
]


# ---------------------------------------------------------------------------------------------
# helpers


def parse(rows: list[str]) -> NDArray[np.uint8]:
    """Literal map, top text row = highest iy: '.' free (0), '#' lethal (254), digits = cost/10."""
    h = len(rows)
    cost = np.zeros((h, len(rows[0])), dtype=np.uint8)
    for r, line in enumerate(rows):
        for x, ch in enumerate(line):
            iy = h - 1 - r
            cost[iy, x] = LETHAL_OBSTACLE if ch == "#" else (0 if ch == "." else 10 * int(ch))
    return cost


def searcher(cost: NDArray[np.uint8], m: float = 0.0, allow_unknown: bool = False) -> GridSearch:
    h, w = cost.shape
    fac = traversal_factor(
        cost,
        cost_travel_multiplier=m,
        lethal_cost_threshold=INSCRIBED_INFLATED_OBSTACLE,
        allow_unknown=allow_unknown,
    )
    return GridSearch(fac, width=w, height=h)


def run(
    cost: NDArray[np.uint8],
    start: tuple[int, int],
    goal: tuple[int, int],
    *,
    m: float = 0.0,
    **kw: object,
) -> tuple[NDArray[np.int64] | None, float, int]:
    w = cost.shape[1]
    kw.setdefault("weight", 1.0)
    cells, c, n, _ = searcher(cost, m).search(
        start[1] * w + start[0],
        goal[1] * w + goal[0],
        **kw,  # type: ignore[arg-type]
    )
    return cells, c, n


def blocked_of(cost: NDArray[np.uint8], allow_unknown: bool = False) -> NDArray[np.bool_]:
    b = cost >= INSCRIBED_INFLATED_OBSTACLE
    if allow_unknown:
        b &= cost != 255
    return b


def dijkstra_cost(
    cost: NDArray[np.uint8],
    start: tuple[int, int],
    goal: tuple[int, int],
    *,
    m: float,
    eight: bool,
    corner_cutting: bool,
    allow_unknown: bool = False,
) -> float:
    """Reference: Dijkstra (scipy) on an explicitly built graph with the Smac 2D edge costs."""
    h, w = cost.shape
    blocked = blocked_of(cost, allow_unknown)
    rows: list[int] = []
    cols: list[int] = []
    vals: list[float] = []
    moves = MOVES if eight else MOVES[:4]
    for y in range(h):
        for x in range(w):
            if blocked[y, x]:
                continue
            for dx, dy, step in moves:
                nx, ny = x + dx, y + dy
                if not (0 <= nx < w and 0 <= ny < h) or blocked[ny, nx]:
                    continue
                if dx and dy and not corner_cutting and (blocked[y, nx] or blocked[ny, x]):
                    continue
                c = min(int(cost[ny, nx]), 252)
                rows.append(y * w + x)
                cols.append(ny * w + nx)
                vals.append(step * (1.0 + m * c / 252.0))
    graph = sp.csr_matrix((vals, (rows, cols)), shape=(h * w, h * w))
    d = dijkstra(graph, directed=True, indices=start[1] * w + start[0])
    return float(d[goal[1] * w + goal[0]])


def path_cost(
    cells: NDArray[np.int64], cost: NDArray[np.uint8], m: float, allow_unknown: bool = False
) -> float:
    w = cost.shape[1]
    xs, ys = cells % w, cells // w
    total = 0.0
    for i in range(1, len(cells)):
        step = SQRT2 if xs[i] != xs[i - 1] and ys[i] != ys[i - 1] else 1.0
        c = min(int(cost[ys[i], xs[i]]), 252)
        total += step * (1.0 + m * c / 252.0)
    return total


def assert_valid_path(
    cells: NDArray[np.int64],
    blocked: NDArray[np.bool_],
    start: tuple[int, int],
    goal: tuple[int, int],
    *,
    eight: bool = True,
    corner_cutting: bool = False,
) -> None:
    """Contiguous cell path from start to goal through free cells, obeying the move rules."""
    h, w = blocked.shape
    xs, ys = cells % w, cells // w
    assert (int(xs[0]), int(ys[0])) == start
    assert (int(xs[-1]), int(ys[-1])) == goal
    assert not blocked[ys, xs].any(), "path enters a blocked cell"
    dx, dy = np.diff(xs), np.diff(ys)
    assert np.all(np.maximum(np.abs(dx), np.abs(dy)) == 1), "path is not contiguous"
    diag = (dx != 0) & (dy != 0)
    if not eight:
        assert not diag.any()
    if not corner_cutting and diag.any():
        x0, y0 = xs[:-1][diag], ys[:-1][diag]
        assert not blocked[y0, x0 + dx[diag]].any(), "diagonal cuts a blocked corner"
        assert not blocked[y0 + dy[diag], x0].any(), "diagonal cuts a blocked corner"


def make_costmap(cost: NDArray[np.uint8], res: float = 1.0) -> Costmap:
    h, w = cost.shape
    return Costmap(
        cost=cost,
        distance=np.zeros(cost.shape),
        geometry=GridGeometry(w, h, res),
        inscribed_radius=0.0,
        inflation_radius=0.0,
        cost_scaling_factor=0.0,
    )


def centre(ix: int, iy: int, res: float = 1.0, origin: tuple[float, float] = (0.0, 0.0)):
    return (origin[0] + (ix + 0.5) * res, origin[1] + (iy + 0.5) * res)


def inflated(occ: NDArray[np.bool_], res: float = 0.05, **kw: float) -> Costmap:
    args = {"inscribed_radius": 0.105, "inflation_radius": 0.55, "cost_scaling_factor": 10.0}
    args.update(kw)
    return inflate(OccupancyGrid.from_bool(occ, resolution=res), **args)


# ---------------------------------------------------------------------------------------------
# literal grids


def test_straight_line() -> None:
    cost = parse([".........."])
    cells, c, _ = run(cost, (0, 0), (9, 0))
    assert cells is not None
    assert cells.tolist() == list(range(10))
    assert c == pytest.approx(9.0)


def test_start_equals_goal() -> None:
    cells, c, n = run(parse(["...", "..."]), (1, 1), (1, 1))
    assert cells is not None and cells.tolist() == [4]
    assert c == 0.0 and n == 1


WALL_GAP = [
    ".....",  # iy = 4
    "..#..",  # iy = 3
    "..#..",
    "..#..",
    "..#..",  # iy = 0
]


@pytest.mark.parametrize(
    ("connectivity", "corner_cutting", "expected"),
    [
        (8, False, 8 + 2 * SQRT2),  # (0,0)-(1,4) 3+sqrt2, (1,4)-(3,4) 2, (3,4)-(4,0) 3+sqrt2
        (8, True, 4 + 4 * SQRT2),  # diagonals past the wall's top corners are allowed
        (4, False, 12.0),
        (4, True, 12.0),  # corner cutting means nothing with 4 neighbours
    ],
)
def test_around_a_wall(connectivity: int, corner_cutting: bool, expected: float) -> None:
    cost = parse(WALL_GAP)
    for use_jps in (True, False):
        cells, c, _ = run(
            cost,
            (0, 0),
            (4, 0),
            connectivity=connectivity,
            allow_corner_cutting=corner_cutting,
            use_jps=use_jps,
        )
        assert cells is not None
        assert c == pytest.approx(expected, rel=1e-12)
        assert_valid_path(
            cells,
            blocked_of(cost),
            (0, 0),
            (4, 0),
            eight=connectivity == 8,
            corner_cutting=corner_cutting,
        )
        assert path_cost(cells, cost, 0.0) == pytest.approx(c)


def test_four_vs_eight_connectivity_open_grid() -> None:
    cost = parse(["." * 6] * 5)
    _, c8, _ = run(cost, (0, 0), (5, 3), connectivity=8)
    _, c4, _ = run(cost, (0, 0), (5, 3), connectivity=4, heuristic="manhattan")
    assert c8 == pytest.approx(3 * SQRT2 + 2)
    assert c4 == pytest.approx(8.0)


def test_corner_cutting_single_blocked_corner() -> None:
    cost = parse(
        [
            "..",  # iy = 1
            ".#",  # iy = 0: (1, 0) blocked
        ]
    )
    cells, c, _ = run(cost, (0, 0), (1, 1))
    assert cells is not None and c == pytest.approx(2.0)
    assert cells.tolist() == [0, 2, 3]  # (0,0) -> (0,1) -> (1,1)
    cells, c, _ = run(cost, (0, 0), (1, 1), allow_corner_cutting=True)
    assert cells is not None and c == pytest.approx(SQRT2)
    assert cells.tolist() == [0, 3]


def test_corner_cutting_between_two_diagonal_obstacles() -> None:
    cost = parse(
        [
            "#.",
            ".#",
        ]
    )
    for use_jps in (True, False):
        cells, c, _ = run(cost, (0, 0), (1, 1), use_jps=use_jps)
        assert cells is None and c == math.inf
    cells, c, _ = run(cost, (0, 0), (1, 1), allow_corner_cutting=True)
    assert cells is not None and c == pytest.approx(SQRT2)


@pytest.mark.parametrize(
    ("heuristic", "connectivity"),
    [("octile", 8), ("euclidean", 8), ("octile", 4), ("euclidean", 4), ("manhattan", 4)],
)
def test_admissible_heuristics_are_optimal(heuristic: str, connectivity: int) -> None:
    cost = parse(
        [
            "..........",
            ".######...",
            "......#...",
            ".####.#.##",
            "....#.#...",
            "..#...#...",
        ]
    )
    want = dijkstra_cost(cost, (0, 0), (9, 5), m=0.0, eight=connectivity == 8, corner_cutting=False)
    for use_jps in (True, False):
        cells, c, _ = run(
            cost, (0, 0), (9, 5), heuristic=heuristic, connectivity=connectivity, use_jps=use_jps
        )
        assert cells is not None
        assert c == pytest.approx(want, rel=1e-12)


def test_manhattan_with_eight_neighbours_is_bounded_but_may_not_be_optimal() -> None:
    # manhattan overestimates diagonal moves (2 vs sqrt 2), at most by a factor sqrt(2)
    cost = parse(["." * 12] * 12)
    _, c, _ = run(cost, (0, 0), (11, 7), heuristic="manhattan")
    assert 7 * SQRT2 + 4 - 1e-9 <= c <= SQRT2 * (7 * SQRT2 + 4)


def test_weighted_search_is_bounded_by_weight_times_optimal() -> None:
    rng = np.random.default_rng(5)
    cost = np.where(rng.random((40, 40)) < 0.25, 254, 0).astype(np.uint8)
    cost[0, 0] = cost[39, 39] = 0
    opt = dijkstra_cost(cost, (0, 0), (39, 39), m=0.0, eight=True, corner_cutting=False)
    assert math.isfinite(opt)
    for w in (1.0, 1.2, 2.0, 5.0):
        _, c, _ = run(cost, (0, 0), (39, 39), weight=w, use_jps=False)
        assert opt - 1e-9 <= c <= w * opt + 1e-9
        _, cj, _ = run(cost, (0, 0), (39, 39), weight=w)
        assert opt - 1e-9 <= cj <= w * opt + 1e-9
    _, c1, _ = run(cost, (0, 0), (39, 39), weight=1.0)
    assert c1 == pytest.approx(opt, rel=1e-12)


def test_cost_travel_multiplier_prefers_low_cost_cells() -> None:
    cost = parse(
        [
            ".....",  # iy = 2
            ".9999",  # iy = 1: cost 90 except a free cell at the left end
            ".....",  # iy = 0
        ]
    )
    # geometric: straight up through the costly row
    cells, c0, _ = run(cost, (4, 0), (4, 2), m=0.0)
    assert c0 == pytest.approx(2.0)
    # m = 3: crossing the row costs 1 + 3 * 90 / 252 = 2.07; still cheaper than the detour
    _, c3, _ = run(cost, (4, 0), (4, 2), m=3.0)
    assert c3 == pytest.approx(1.0 + (1.0 + 3.0 * 90 / 252), rel=1e-12)
    # m = 30: crossing costs 11.7, the detour through (0, 1) costs 6 + 2 sqrt(2)
    cells, c30, _ = run(cost, (4, 0), (4, 2), m=30.0)
    assert cells is not None
    assert c30 == pytest.approx(6 + 2 * SQRT2, rel=1e-12)
    assert 1 * 5 + 0 in cells.tolist()  # flat index of (0, 1)
    for m in (3.0, 30.0):
        want = dijkstra_cost(cost, (4, 0), (4, 2), m=m, eight=True, corner_cutting=False)
        assert run(cost, (4, 0), (4, 2), m=m)[1] == pytest.approx(want, rel=1e-12)


def test_unknown_cells_blocked_or_costed() -> None:
    cost = parse(["...", "...", "..."])
    cost[1, :] = 255
    assert run(cost, (0, 0), (0, 2))[0] is None
    fac = traversal_factor(
        cost, cost_travel_multiplier=2.0, lethal_cost_threshold=253, allow_unknown=True
    )
    cells, c, _, _ = GridSearch(fac, width=3, height=3).search(0, 6, weight=1.0)
    assert cells is not None
    assert c == pytest.approx((1 + 2.0) + 1.0)  # unknown priced like a 252 cell


def test_grid_search_rejects_bad_factor_shape() -> None:
    with pytest.raises(ValueError, match="shape"):
        GridSearch(np.ones(5), width=2, height=3)


def test_grid_search_rejects_factors_below_one() -> None:
    # the heuristics assume every step costs at least its length
    with pytest.raises(ValueError, match=">= 1"):
        GridSearch(np.array([1.0, 0.5, -1.0, 1.0]), width=2, height=2)


def test_open_list_choice() -> None:
    g = GridSearch(np.ones(100), width=10, height=10)
    for kwargs in (
        {"weight": 1.5},
        {"heuristic": "manhattan", "connectivity": 8},
    ):
        with pytest.raises(ValueError, match="radix heap"):
            g.search(0, 99, open_list="radix", **kwargs)  # type: ignore[arg-type]
        # auto falls back to the binary heap
        cells, _, _, _ = g.search(0, 99, **kwargs)  # type: ignore[arg-type]
        assert cells is not None
    with pytest.raises(ValueError, match="open_list"):
        g.search(0, 99, open_list="fibonacci")  # type: ignore[arg-type]
    # bad input to the low-level search: a clear error, never an out-of-bounds kernel
    for start, goal in ((0, 100), (-1, 5), (100, 0)):
        with pytest.raises(ValueError, match="cell indices in 0..99"):
            g.search(start, goal)
    with pytest.raises(ValueError, match="heuristic"):
        g.search(0, 99, heuristic="chebyshev")  # type: ignore[arg-type]
    for w in (math.nan, math.inf, 0.0, -1.0):
        with pytest.raises(ValueError, match="weight"):
            g.search(0, 99, weight=w)
    _, c4, _, _ = g.search(0, 99, open_list="radix", heuristic="manhattan", connectivity=4)
    assert c4 == 18.0


def test_radix_ties_expand_along_the_path() -> None:
    # On an open grid every cell between start and goal inside the octile "parallelogram" has
    # the optimal f; popping equal f last in, first out follows one optimal path instead.
    w = h = 80
    g = GridSearch(np.ones(w * h), width=w, height=h)
    cells, c, n, _ = g.search(0, (h - 1) * w + w // 2, use_jps=False, open_list="radix")
    assert cells is not None and c == pytest.approx(40 * SQRT2 + 39)
    assert n <= 2 * len(cells)


@settings(max_examples=60, deadline=None)
@given(
    h=st.integers(1, 12),
    w=st.integers(1, 12),
    seed=st.integers(0, 2**32 - 1),
    connectivity=st.sampled_from([4, 8]),
    corner_cutting=st.booleans(),
)
def test_move_mask_matches_definition(
    h: int, w: int, seed: int, connectivity: int, corner_cutting: bool
) -> None:
    free = np.random.default_rng(seed).random((h, w)) < 0.7
    mask = move_mask(free, connectivity=connectivity, corner_cutting=corner_cutting)
    moves = [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)]

    def ok(x: int, y: int) -> bool:
        return 0 <= x < w and 0 <= y < h and bool(free[y, x])

    for y in range(h):
        for x in range(w):
            want = 0
            for k, (dx, dy) in enumerate(moves[:connectivity]):
                allowed = ok(x, y) and ok(x + dx, y + dy)
                if k >= 4 and not corner_cutting:
                    allowed = allowed and ok(x + dx, y) and ok(x, y + dy)
                want |= int(allowed) << k
            assert mask[y * w + x] == want, (x, y)


def test_uniform_factor_detection() -> None:
    assert searcher(parse(["..#", "..."])).uniform_factor == 1.0
    assert searcher(parse(["..5", "..."]), m=2.0).uniform_factor is None
    assert searcher(parse(["..5", "..."]), m=0.0).uniform_factor == 1.0
    g = GridSearch(np.array([1.5, -1.0, 1.5, 1.5]), width=2, height=2)
    assert g.uniform_factor == 1.5


# ---------------------------------------------------------------------------------------------
# properties: A* == Dijkstra, JPS == A*


@st.composite
def cost_grids(draw: st.DrawFn) -> NDArray[np.uint8]:
    h = draw(st.integers(1, 30))
    w = draw(st.integers(1, 30))
    seed = draw(st.integers(0, 2**32 - 1))
    kind = draw(st.sampled_from(["uint8", "inflated", "binary"]))
    density = draw(st.floats(0.0, 0.45))
    rng = np.random.default_rng(seed)
    if kind == "uint8":
        cost = rng.integers(0, 256, size=(h, w)).astype(np.uint8)
        # lethal / unknown cells at the drawn density, the rest 0..252
        cost = np.where(rng.random((h, w)) < density, cost, cost % 253).astype(np.uint8)
    else:
        occ = rng.random((h, w)) < density
        if kind == "binary":
            cost = np.where(occ, LETHAL_OBSTACLE, 0).astype(np.uint8)
        else:
            r_in = draw(st.floats(0.0, 1.5))
            cost = inflate(
                OccupancyGrid.from_bool(occ, resolution=1.0),
                inscribed_radius=r_in,
                inflation_radius=r_in + draw(st.floats(0.0, 6.0)),
                cost_scaling_factor=draw(st.floats(0.1, 3.0)),
            ).cost.copy()
    return cost


def pick_free(cost: NDArray[np.uint8], seed: int, allow_unknown: bool) -> tuple[int, int]:
    free = np.argwhere(~blocked_of(cost, allow_unknown))
    assume(len(free) > 0)
    iy, ix = free[np.random.default_rng(seed).integers(len(free))]
    return int(ix), int(iy)


@PROPS
@given(
    cost=cost_grids(),
    seeds=st.tuples(st.integers(0, 2**16), st.integers(0, 2**16)),
    m=st.sampled_from([0.0, 0.0, 1.0, 2.0, 7.5]),
    connectivity=st.sampled_from([4, 8]),
    corner_cutting=st.booleans(),
    allow_unknown=st.booleans(),
    use_jps=st.booleans(),
    open_list=st.sampled_from(["auto", "binary"]),
    data=st.data(),
)
@pytest.mark.slow
def test_astar_equals_dijkstra(
    cost: NDArray[np.uint8],
    seeds: tuple[int, int],
    m: float,
    connectivity: int,
    corner_cutting: bool,
    allow_unknown: bool,
    use_jps: bool,
    open_list: str,
    data: st.DataObject,
) -> None:
    start = pick_free(cost, seeds[0], allow_unknown)
    goal = pick_free(cost, seeds[1], allow_unknown)
    heuristic = data.draw(
        st.sampled_from(["octile", "euclidean"] + (["manhattan"] if connectivity == 4 else []))
    )
    eight = connectivity == 8
    want = dijkstra_cost(
        cost,
        start,
        goal,
        m=m,
        eight=eight,
        corner_cutting=corner_cutting,
        allow_unknown=allow_unknown,
    )
    h, w = cost.shape
    fac = traversal_factor(
        cost, cost_travel_multiplier=m, lethal_cost_threshold=253, allow_unknown=allow_unknown
    )
    cells, c, n, _ = GridSearch(fac, width=w, height=h).search(
        start[1] * w + start[0],
        goal[1] * w + goal[0],
        connectivity=connectivity,
        allow_corner_cutting=corner_cutting,
        heuristic=heuristic,
        weight=1.0,
        use_jps=use_jps,
        open_list=open_list,  # type: ignore[arg-type]
    )
    assert n >= 1
    if math.isinf(want):
        assert cells is None and c == math.inf
    else:
        assert cells is not None
        assert c == pytest.approx(want, rel=1e-9, abs=1e-12)
        assert_valid_path(
            cells,
            blocked_of(cost, allow_unknown),
            start,
            goal,
            eight=eight,
            corner_cutting=corner_cutting,
        )
        assert path_cost(cells, cost, m) == pytest.approx(c, rel=1e-9, abs=1e-12)

    # the same problem through create_plan (1 m cells, cell-centre start and goal)
    opts = PlannerOptions(
        connectivity=connectivity,
        weight=1.0,
        heuristic=heuristic,  # type: ignore[arg-type]
        allow_corner_cutting=corner_cutting,
        cost_travel_multiplier=m,
        allow_unknown=allow_unknown,
        goal_tolerance=0.0,
        start_tolerance=0.0,
    )
    cm = make_costmap(cost)
    if math.isinf(want):
        with pytest.raises(NoValidPathCouldBeFound):
            create_plan(cm, centre(*start), centre(*goal), options=opts)
    else:
        plan = create_plan(cm, centre(*start), centre(*goal), options=opts)
        assert plan.cost == pytest.approx(want, rel=1e-9, abs=1e-12)
        assert plan.cells[0].tolist() == list(start) and plan.cells[-1].tolist() == list(goal)


@PROPS
@given(
    cost=cost_grids(),
    seeds=st.tuples(st.integers(0, 2**16), st.integers(0, 2**16)),
    weight=st.floats(1.0, 4.0),
    m=st.sampled_from([0.0, 2.0]),
)
@pytest.mark.slow
def test_weighted_astar_bounded(
    cost: NDArray[np.uint8], seeds: tuple[int, int], weight: float, m: float
) -> None:
    start = pick_free(cost, seeds[0], False)
    goal = pick_free(cost, seeds[1], False)
    opt = dijkstra_cost(cost, start, goal, m=m, eight=True, corner_cutting=False)
    for use_jps in (True, False):
        cells, c, _ = run(cost, start, goal, m=m, weight=weight, use_jps=use_jps)
        if math.isinf(opt):
            assert cells is None
        else:
            assert opt * (1 - 1e-12) <= c <= weight * opt * (1 + 1e-9) + 1e-12


@PROPS
@given(
    h=st.integers(1, 30),
    w=st.integers(1, 30),
    seed=st.integers(0, 2**32 - 1),
    density=st.floats(0.0, 0.5),
    unit=st.sampled_from([1.0, 1.0, 1.75]),
)
def test_jps_equals_astar_on_uniform_grids(
    h: int, w: int, seed: int, density: float, unit: float
) -> None:
    rng = np.random.default_rng(seed)
    free = rng.random((h, w)) >= density
    idx = np.flatnonzero(free)
    assume(idx.size > 0)
    start, goal = (int(v) for v in rng.choice(idx, size=2))
    fac = np.where(free.ravel(), unit, -1.0)
    search = GridSearch(fac, width=w, height=h)
    assert search.uniform_factor == unit
    jc, jcost, jn, jorder = search.search(start, goal, weight=1.0, record_expansions=True)
    ac, acost, an, _ = search.search(start, goal, weight=1.0, use_jps=False)
    _, bcost, _, _ = search.search(start, goal, weight=1.0, open_list="binary")
    assert bcost == pytest.approx(acost, rel=1e-9, abs=1e-12)
    assert (jc is None) == (ac is None)
    assert jorder is not None and len(jorder) == jn and jorder[0] == start
    if ac is None:
        assert jcost == acost == math.inf
        return
    assert jc is not None
    assert jcost == pytest.approx(acost, rel=1e-9, abs=1e-12)
    assert_valid_path(jc, ~free, (start % w, start // w), (goal % w, goal // w))
    length = sum(
        SQRT2 if (a % w != b % w and a // w != b // w) else 1.0
        for a, b in zip(jc[:-1].tolist(), jc[1:].tolist(), strict=True)
    )
    assert length * unit == pytest.approx(jcost, rel=1e-9, abs=1e-12)
    assert len(set(jc.tolist())) == len(jc)  # no cell twice


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_open_lists_on_a_large_costmap_equal_dijkstra(seed: int) -> None:
    # A bigger grid than the hypothesis cases: f values spread over many radix buckets and
    # decaying inflation costs make decrease-keys frequent.
    rng = np.random.default_rng(seed)
    occ = rng.random((140, 160)) < 0.08
    cost = inflated(occ, res=0.05, inflation_radius=0.4, cost_scaling_factor=3.0).cost
    h, w = cost.shape
    labels, _ = ndi.label(cost < 253)  # 4-connected: reachable without corner cutting
    biggest = np.bincount(labels.ravel())[1:].argmax() + 1
    free = np.argwhere(labels == biggest)
    (sy, sx), (gy, gx) = free[free.sum(axis=1).argmin()], free[free.sum(axis=1).argmax()]
    start, goal = (int(sx), int(sy)), (int(gx), int(gy))
    want = dijkstra_cost(cost, start, goal, m=2.0, eight=True, corner_cutting=False)
    fac = traversal_factor(
        cost, cost_travel_multiplier=2.0, lethal_cost_threshold=253, allow_unknown=False
    )
    search = GridSearch(fac, width=w, height=h)
    assert math.isfinite(want)
    for open_list in ("radix", "binary"):
        cells, c, n, _ = search.search(
            start[1] * w + start[0], goal[1] * w + goal[0], weight=1.0, open_list=open_list
        )
        assert cells is not None and n > 100
        assert c == pytest.approx(want, rel=1e-9)
        assert path_cost(cells, cost, 2.0) == pytest.approx(c, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# Moving AI benchmark data


def movingai_pairs() -> list[str]:
    if not MOVINGAI.is_dir():
        return []
    return sorted(p.stem for p in MOVINGAI.glob("*.map") if (MOVINGAI / f"{p.name}.scen").exists())


@pytest.mark.slow
@pytest.mark.parametrize("name", movingai_pairs() or ["<missing>"])
def test_movingai_optimal_lengths(name: str) -> None:
    if name == "<missing>":
        pytest.skip(f"no Moving AI data in {MOVINGAI}")
    grid = load_movingai_map(MOVINGAI / f"{name}.map")
    scen_path = MOVINGAI / f"{name}.map.scen"
    queries = load_movingai_scen(scen_path)
    # Tolerance: relative 1e-6 (the accuracy of the published lengths), plus the rounding of
    # the printed value: half a unit of its last digit. arena2/random512 print 8 fixed
    # decimals (+5e-9); lak304d prints 6 significant digits %g-style (3.41421, 111.64, 2), so
    # +half a unit of the 6th significant digit (5e-6 at 3.41421). printed_precisions tells
    # the two styles apart; see planner.bench.astar.
    raw = [
        line.split("\t")[-1].strip()
        for line in scen_path.read_text().splitlines()[1:]
        if line.strip()
    ]
    precisions = printed_precisions(raw)
    assert len(precisions) == len(queries)
    h, w = grid.data.shape
    free = grid.data == 0
    search = GridSearch(np.where(free.ravel(), 1.0, -1.0), width=w, height=h)
    assert search.uniform_factor == 1.0
    for use_jps in (True, False):
        for open_list in ("radix", "binary"):
            bad = []
            for k, (q, prec) in enumerate(zip(queries, precisions, strict=True)):
                (sx, sy), (gx, gy) = q.to_grid(h)
                cells, c, _, _ = search.search(
                    sy * w + sx,
                    gy * w + gx,
                    weight=1.0,
                    heuristic="octile",
                    use_jps=use_jps,
                    open_list=open_list,  # type: ignore[arg-type]
                )
                if cells is None or not length_matches(c, q.optimal_length, prec):
                    bad.append((k, q.start, q.goal, q.optimal_length, c))
                elif k % 25 == 0:
                    assert_valid_path(cells, ~free, (sx, sy), (gx, gy))
            assert not bad, (
                f"{name} use_jps={use_jps} {open_list}: {len(bad)} mismatches, first {bad[:3]}"
            )


def test_movingai_tolerance_rule() -> None:
    # %g-style file (varying decimals, 6 significant digits): half a unit of the 6th digit
    assert printed_precisions(["3.41421", "111.64", "2", "0"]) == pytest.approx(
        [5e-6, 5e-4, 5e-6, 0.0]
    )
    # fixed-point file: half a unit of the last decimal
    assert printed_precisions(["3.82842712", "0.00000000"]) == pytest.approx([5e-9, 0.0])
    # 2 + sqrt(2) = 3.4142136 printed as 3.41421: off by 3.6e-6, more than 1e-6 relative ...
    assert not length_matches(2 + SQRT2, 3.41421)
    # ... but within it once the rounding of the printed value is allowed for
    assert length_matches(2 + SQRT2, 3.41421, 5e-6)
    assert not length_matches(2 + SQRT2 + 1e-4, 3.41421, 5e-6)
    assert length_matches(0.0, 0.0) and not length_matches(2e-6, 0.0)
    assert length_matches(None, None) and not length_matches(None, 1.0)


# ---------------------------------------------------------------------------------------------
# ROS maps


ROS_MAPS = ["turtlebot3_world/map.yaml", "depot/depot.yaml", "lse_arena/lse_arena.yaml"]


def far_free_pair(cost: NDArray[np.uint8], rng: np.random.Generator) -> tuple[int, int, int, int]:
    """Two cost-0 cells of the largest component (4-connected; with no corner cutting that is
    exactly 8-connected reachability) farthest apart among a seeded sample of 300."""
    traversable = cost < INSCRIBED_INFLATED_OBSTACLE
    labels, _ = ndi.label(traversable)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    big = int(np.argmax(sizes))
    ys, xs = np.nonzero((labels == big) & (cost == 0))
    pick = rng.choice(len(xs), size=min(300, len(xs)), replace=False)
    px, py = xs[pick].astype(float), ys[pick].astype(float)
    d = np.hypot(px[:, None] - px[None, :], py[:, None] - py[None, :])
    i, j = np.unravel_index(int(np.argmax(d)), d.shape)
    return int(xs[pick[i]]), int(ys[pick[i]]), int(xs[pick[j]]), int(ys[pick[j]])


@pytest.mark.parametrize("rel", ROS_MAPS)
def test_ros_maps_plan_across(rel: str) -> None:
    path = ROSMAPS / rel
    if not path.exists():
        pytest.skip(f"{path} missing")
    grid = load_map_yaml(path).grid
    cm = inflate(grid, inscribed_radius=0.105, inflation_radius=0.55, cost_scaling_factor=10.0)
    x0, y0, x1, y1 = far_free_pair(cm.cost, np.random.default_rng(0))
    geo = cm.geometry
    start = tuple(geo.grid_to_world(x0, y0).tolist())
    goal = tuple(geo.grid_to_world(x1, y1).tolist())
    for opts in (PlannerOptions(), PlannerOptions(cost_travel_multiplier=0.0, weight=1.0)):
        plan = create_plan(cm, start, goal, options=opts)
        assert plan.path[0].tolist() == list(start)
        assert plan.path[-1].tolist() == list(goal)
        assert plan.cells[0].tolist() == [x0, y0] and plan.cells[-1].tolist() == [x1, y1]
        assert np.all(cm.cost[plan.cells[:, 1], plan.cells[:, 0]] < INSCRIBED_INFLATED_OBSTACLE)
        straight = math.dist(start, goal)
        assert plan.length >= straight - 1e-9
        assert plan.cost >= plan.length - 1e-9  # factors are >= 1
        flat = plan.cells[:, 1] * geo.width + plan.cells[:, 0]
        assert_valid_path(flat, cm.cost >= 253, (x0, y0), (x1, y1))
    # JPS (uniform factors) and plain A* agree on the real map
    fac = traversal_factor(
        cm.cost, cost_travel_multiplier=0.0, lethal_cost_threshold=253, allow_unknown=False
    )
    search = GridSearch(fac, width=geo.width, height=geo.height)
    s, g = y0 * geo.width + x0, y1 * geo.width + x1
    _, cj, _, _ = search.search(s, g, weight=1.0)
    _, ca, _, _ = search.search(s, g, weight=1.0, use_jps=False)
    assert cj == pytest.approx(ca, rel=1e-9)


# ---------------------------------------------------------------------------------------------
# create_plan API


RES = 0.1
START = (0.35, 0.95)  # cell (3, 9), 0.3 m from the left wall


def room(w: int = 40, h: int = 30) -> NDArray[np.bool_]:
    occ = np.zeros((h, w), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return occ


def room_costmap() -> Costmap:
    occ = room()
    occ[10:20, 15:25] = True  # a 1 m x 1 m block in the middle
    occ[5, 5] = True  # a single lethal cell
    return inflated(occ, res=RES)


def test_outside_bounds_and_non_finite() -> None:
    cm = room_costmap()
    ok = START
    with pytest.raises(StartOutsideMapBounds):
        create_plan(cm, (-0.2, 1.0), ok)
    with pytest.raises(StartOutsideMapBounds):
        create_plan(cm, (1.0, 3.0), ok)  # y == height exactly is outside
    with pytest.raises(GoalOutsideMapBounds):
        create_plan(cm, ok, (4.0, 1.0))
    with pytest.raises(GoalOutsideMapBounds):
        create_plan(cm, ok, (1.0, -1e-9))
    with pytest.raises(StartOutsideMapBounds):
        create_plan(cm, (math.nan, 1.0), ok)
    with pytest.raises(StartOutsideMapBounds):
        create_plan(cm, (1.0, math.inf), ok)
    with pytest.raises(GoalOutsideMapBounds):
        create_plan(cm, ok, (math.nan, math.nan))
    # all are PlannerErrors, so callers can catch one root
    with pytest.raises(PlannerError):
        create_plan(cm, (-5.0, 0.0), ok)


def test_start_occupied_and_start_tolerance() -> None:
    cm = room_costmap()
    lethal = centre(5, 5, RES)
    assert cm.cost[5, 5] == LETHAL_OBSTACLE
    with pytest.raises(StartOccupied, match="lethal"):
        create_plan(cm, lethal, (3.0, 2.5), options=PlannerOptions(start_tolerance=1.0))
    inscribed = centre(6, 5, RES)  # next to the lethal cell: 253
    assert cm.cost[5, 6] == INSCRIBED_INFLATED_OBSTACLE
    with pytest.raises(StartOccupied):
        create_plan(cm, inscribed, (3.0, 2.5), options=PlannerOptions(start_tolerance=0.0))
    plan = create_plan(cm, inscribed, (3.0, 2.5), options=PlannerOptions(start_tolerance=0.3))
    sx, sy = plan.cells[0]
    assert cm.cost[sy, sx] < INSCRIBED_INFLATED_OBSTACLE
    # the nearest traversable cells are (6, 4), (6, 6) and (7, 5), 0.1 m away (0.141 m or
    # 0.2 m from the lethal cell, beyond the inscribed radius)
    assert (int(sx), int(sy)) in {(6, 4), (6, 6), (7, 5)}
    assert math.dist(centre(int(sx), int(sy), RES), inscribed) == pytest.approx(0.1)
    assert plan.path[0].tolist() == list(inscribed)  # the path still starts at the robot


def test_goal_occupied_and_goal_tolerance() -> None:
    cm = room_costmap()
    start = START
    inside_block = centre(20, 15, RES)  # 0.5 m deep in the block
    with pytest.raises(GoalOccupied):
        create_plan(cm, start, inside_block, options=PlannerOptions(goal_tolerance=0.25))
    with pytest.raises(GoalOccupied):
        create_plan(cm, start, centre(5, 5, RES), options=PlannerOptions(goal_tolerance=0.0))
    goal = centre(5, 5, RES)  # the single lethal cell; free cells 0.141 m away
    plan = create_plan(cm, start, goal, options=PlannerOptions(goal_tolerance=0.25))
    assert plan.goal_adjusted
    gx, gy = (int(v) for v in plan.cells[-1])
    assert cm.cost[gy, gx] < INSCRIBED_INFLATED_OBSTACLE
    assert math.dist(centre(gx, gy, RES), goal) == pytest.approx(0.1 * SQRT2)
    np.testing.assert_allclose(plan.path[-1], centre(gx, gy, RES))
    plain = create_plan(cm, start, (3.0, 2.5))
    assert not plain.goal_adjusted
    assert plain.path[-1].tolist() == [3.0, 2.5]


def test_unreachable_goal_raises_no_valid_path() -> None:
    occ = room()
    occ[:, 20] = True  # splits the room in two
    cm = inflated(occ, res=RES)
    with pytest.raises(NoValidPathCouldBeFound, match="no valid path"):
        create_plan(cm, START, (3.5, 2.5))
    w = cm.geometry.width
    fac = traversal_factor(
        cm.cost, cost_travel_multiplier=2.0, lethal_cost_threshold=253, allow_unknown=False
    )
    cells, c, n, _ = GridSearch(fac, width=w, height=cm.geometry.height).search(
        9 * w + 3, 25 * w + 35, weight=1.0
    )
    assert cells is None and c == math.inf and n > 0


def test_goal_and_start_accept_pose_objects() -> None:
    class P:
        def __init__(self, x: float, y: float) -> None:
            self.x, self.y, self.theta = x, y, 0.3

    cm = room_costmap()
    a = create_plan(cm, P(*START), P(3.0, 2.5))
    b = create_plan(cm, np.array([*START, 0.3]), (3.0, 2.5))
    np.testing.assert_array_equal(a.path, b.path)


def big_wall_costmap(n: int = 600) -> Costmap:
    occ = np.zeros((n, n), dtype=bool)
    occ[: n - 10, n // 2] = True  # a wall with a gap at the top
    return inflated(occ, res=0.05)


@pytest.fixture(scope="module")
def big_wall() -> Costmap:
    return big_wall_costmap()


def test_max_expansions_times_out() -> None:
    occ = room(120, 120)
    occ[60, 30:90] = True
    cm = inflated(occ, res=0.05)
    start, goal = (3.0, 0.5), (3.0, 5.5)
    opts = PlannerOptions(max_expansions=10)  # plain A* (inflation: non-uniform factors)
    with pytest.raises(PlannerTimedOut, match="max_expansions=10"):
        create_plan(cm, start, goal, options=opts)
    for m in (2.0, 0.0):  # plain A* and JPS: the exact budget is enough, one less is not
        need = create_plan(cm, start, goal, options=PlannerOptions(cost_travel_multiplier=m))
        assert need.expansions > 3
        exact = PlannerOptions(cost_travel_multiplier=m, max_expansions=need.expansions)
        assert create_plan(cm, start, goal, options=exact).expansions == need.expansions
        short = PlannerOptions(cost_travel_multiplier=m, max_expansions=need.expansions - 1)
        with pytest.raises(PlannerTimedOut):
            create_plan(cm, start, goal, options=short)


def test_cancel_and_timeout(big_wall: Costmap) -> None:
    start, goal = (5.0, 1.0), (25.0, 1.0)
    opts = PlannerOptions(weight=1.0, cost_travel_multiplier=2.0)
    planner = GlobalPlanner(big_wall, opts)
    assert planner._search.uniform_factor is None  # plain A*, not JPS
    calls = []

    def cancel() -> bool:
        calls.append(1)
        return True

    with pytest.raises(PlannerCancelled):
        planner.create_plan(start, goal, cancel=cancel)
    assert len(calls) == 1  # checked once per 65536 expansions
    with pytest.raises(PlannerTimedOut, match="timeout"):
        planner.with_options(PlannerOptions(weight=1.0, timeout=1e-9)).create_plan(start, goal)
    # not cancelled: the search is long enough to need several chunks
    calls.clear()
    plan = planner.create_plan(start, goal, cancel=lambda: bool(calls.append(1)))
    assert plan.expansions > 65536 and len(calls) >= 1
    # resuming chunk after chunk gives exactly the one-run search (both open lists)
    whole = planner.create_plan(start, goal)
    assert whole.cost == plan.cost and whole.expansions == plan.expansions
    np.testing.assert_array_equal(whole.cells, plan.cells)
    weighted = planner.with_options(PlannerOptions(weight=1.2, cost_travel_multiplier=2.0))
    a = weighted.create_plan(start, goal)
    b = weighted.create_plan(start, goal, cancel=lambda: False)
    assert a.cost == b.cost and a.expansions == b.expansions
    assert plan.length > 2 * math.dist((5.0, 1.0), (15.0, 29.5)) - 1.0


def test_determinism(big_wall: Costmap) -> None:
    cm = room_costmap()
    for opts in (PlannerOptions(), PlannerOptions(cost_travel_multiplier=0.0, weight=1.0)):
        p1 = GlobalPlanner(cm, opts)
        a = p1.create_plan(START, (3.5, 2.5))
        b = p1.create_plan(START, (3.5, 2.5))
        c = GlobalPlanner(cm, opts).create_plan(START, (3.5, 2.5))
        for other in (b, c):
            np.testing.assert_array_equal(a.path, other.path)
            np.testing.assert_array_equal(a.cells, other.cells)
            assert a.cost == other.cost and a.expansions == other.expansions
    planner = GlobalPlanner(big_wall, PlannerOptions(weight=1.0))
    x = planner.create_plan((5.0, 1.0), (25.0, 3.0))
    y = GlobalPlanner(big_wall, PlannerOptions(weight=1.0)).create_plan((5.0, 1.0), (25.0, 3.0))
    np.testing.assert_array_equal(x.cells, y.cells)


@pytest.mark.parametrize("m", [2.0, 0.0])
def test_record_expansions(m: float) -> None:
    cm = room_costmap()
    opts = PlannerOptions(record_expansions=True, cost_travel_multiplier=m)
    plan = create_plan(cm, START, (3.5, 2.5), options=opts)
    assert plan.expanded is not None
    assert plan.expanded.shape == (plan.expansions, 2)
    assert plan.expanded[0].tolist() == plan.cells[0].tolist()
    assert plan.expanded[-1].tolist() == plan.cells[-1].tolist()  # the goal is expanded last
    assert create_plan(cm, START, (3.5, 2.5)).expanded is None


def kept_indices(plan: Plan, geo: GridGeometry) -> list[int]:
    """Indices into plan.cells of the simplified path's points (first and last included)."""
    ix, iy = geo.world_to_grid(plan.path[1:-1])
    idx = [0]
    cells = plan.cells.tolist()
    for x, y in zip(ix.tolist(), iy.tolist(), strict=True):
        idx.append(cells.index([x, y], idx[-1] + 1))
    idx.append(len(cells) - 1)
    return idx


def check_simplified(
    cm: Costmap, simple: Plan, full: Plan, lethal_cost_threshold: int = 253
) -> None:
    assert simple.length <= full.length + 1e-9
    np.testing.assert_array_equal(simple.cells, full.cells)  # the search path is unchanged
    assert simple.path[0].tolist() == full.path[0].tolist()
    assert simple.path[-1].tolist() == full.path[-1].tolist()
    w = cm.geometry.width
    flat = np.ascontiguousarray(cm.cost).ravel()
    idx = kept_indices(simple, cm.geometry)
    cells = simple.cells
    for a, b in zip(idx[:-1], idx[1:], strict=True):
        (x0, y0), (x1, y1) = cells[a], cells[b]
        peak = _line_max_cost(
            flat, w, int(x0), int(y0), int(x1), int(y1), lethal_cost_threshold, False
        )
        assert peak < INSCRIBED_INFLATED_OBSTACLE, "a simplified segment touches a blocked cell"
        if b == a + 1:
            continue  # an original step of the search path, not a shortcut
        stretch = cm.cost[cells[a : b + 1, 1], cells[a : b + 1, 0]]
        assert peak <= int(stretch.max()), "simplification raised the peak cost"


def test_simplify_room() -> None:
    cm = room_costmap()
    for m in (2.0, 0.0):
        full = create_plan(cm, START, (3.5, 2.5), options=PlannerOptions(cost_travel_multiplier=m))
        simple = create_plan(
            cm,
            START,
            (3.5, 2.5),
            options=PlannerOptions(cost_travel_multiplier=m, simplify=True),
        )
        assert len(simple.path) < len(full.path)
        check_simplified(cm, simple, full)


def test_simplify_does_not_cut_through_inflation_diagonally() -> None:
    # A block; the cost-aware path swings wide around its corner through cost-0 cells. The
    # straight line between the path's ends clips the corner's inflated (but traversable)
    # cells, so a shortcut that only avoided blocked cells would raise the cost.
    occ = np.zeros((80, 80), dtype=bool)
    occ[30:80, 30:50] = True
    cm = inflated(occ, res=0.05, inflation_radius=0.6, cost_scaling_factor=3.0)
    start, goal = centre(5, 70, 0.05), centre(75, 70, 0.05)
    opts = PlannerOptions(cost_travel_multiplier=20.0, weight=1.0)
    full = create_plan(cm, start, goal, options=opts)
    simple = create_plan(
        cm,
        start,
        goal,
        options=PlannerOptions(cost_travel_multiplier=20.0, weight=1.0, simplify=True),
    )
    check_simplified(cm, simple, full)
    path_peak = int(cm.cost[full.cells[:, 1], full.cells[:, 0]].max())
    assert path_peak < 30  # the search kept well away from the block
    # a shortcut around the corner would have cost more: the meaningfulness of this test
    flat = np.ascontiguousarray(cm.cost).ravel()
    idx = kept_indices(simple, cm.geometry)
    assert len(idx) >= 3
    corner_cut = max(
        _line_max_cost(flat, 80, *map(int, full.cells[a]), *map(int, full.cells[b]), 253, False)
        for a, b in zip(idx[:-2], idx[2:], strict=True)
    )
    assert corner_cut > path_peak


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), density=st.floats(0.0, 0.05), m=st.sampled_from([0.0, 2.0]))
def test_simplify_random_maps(seed: int, density: float, m: float) -> None:
    rng = np.random.default_rng(seed)
    occ = rng.random((40, 50)) < density
    cm = inflated(occ, res=0.05)
    free = np.argwhere(cm.cost < INSCRIBED_INFLATED_OBSTACLE)
    assume(len(free) >= 2)
    (ay, ax), (by, bx) = free[rng.choice(len(free), size=2, replace=False)]
    start, goal = centre(int(ax), int(ay), 0.05), centre(int(bx), int(by), 0.05)
    opts = PlannerOptions(cost_travel_multiplier=m, goal_tolerance=0.0, start_tolerance=0.0)
    try:
        full = create_plan(cm, start, goal, options=opts)
    except NoValidPathCouldBeFound:
        return
    simple = create_plan(
        cm,
        start,
        goal,
        options=PlannerOptions(
            cost_travel_multiplier=m, goal_tolerance=0.0, start_tolerance=0.0, simplify=True
        ),
    )
    check_simplified(cm, simple, full)


def test_line_max_cost_supercover() -> None:
    cost = np.zeros((3, 3), dtype=np.uint8)
    cost[0, 1] = 100  # beside the diagonal from (0,0) to (2,2)... touched at the corner
    flat = cost.ravel()
    assert _line_max_cost(flat, 3, 0, 0, 2, 2, 253, False) == 100
    assert _line_max_cost(flat, 3, 0, 2, 2, 2, 253, False) == 0
    cost[1, 1] = 254
    assert _line_max_cost(cost.ravel(), 3, 0, 0, 2, 2, 253, False) == 256
    cost[1, 1] = 255
    assert _line_max_cost(cost.ravel(), 3, 0, 0, 2, 2, 253, False) == 256
    assert _line_max_cost(cost.ravel(), 3, 0, 0, 2, 2, 253, True) == 100


def test_plan_to_csv_and_dict() -> None:
    cm = room_costmap()
    plan = create_plan(cm, START, (3.5, 2.5))
    csv = plan.to_csv()
    lines = csv.splitlines()
    assert lines[0] == "x,y" and len(lines) == len(plan.path) + 1 and csv.endswith("\n")
    assert lines[1] == "0.350000,0.950000" and lines[-1] == "3.500000,2.500000"
    d = plan.to_dict()
    back = json.loads(json.dumps(d))
    assert set(back) == {"length", "cost", "expansions", "planning_time", "goal_adjusted", "path"}
    assert back["path"] == plan.path.tolist()
    assert back["length"] == pytest.approx(plan.length)
    assert plan.length == pytest.approx(float(np.sum(np.hypot(*np.diff(plan.path, axis=0).T))))
    assert plan.planning_time > 0


# ---------------------------------------------------------------------------------------------
# options validation


@pytest.mark.parametrize(
    "kwargs",
    [
        {"connectivity": 6},
        {"weight": 0.5},
        {"weight": math.nan},
        {"weight": math.inf},
        {"heuristic": "chebyshev"},
        {"cost_travel_multiplier": -1.0},
        {"cost_travel_multiplier": math.nan},
        {"lethal_cost_threshold": 0},
        {"lethal_cost_threshold": 256},
        {"goal_tolerance": -0.1},
        {"start_tolerance": math.nan},
        {"timeout": -1.0},
        {"max_expansions": -5},
    ],
)
def test_options_validation(kwargs: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        PlannerOptions(**kwargs)  # type: ignore[arg-type]


def test_options_defaults() -> None:
    o = PlannerOptions()
    assert (o.connectivity, o.weight, o.heuristic, o.allow_corner_cutting) == (
        8,
        1.1,
        "octile",
        False,
    )
    assert o.lethal_cost_threshold == 253 and o.cost_travel_multiplier == 2.0


# ---------------------------------------------------------------------------------------------
# JPS jump tables against a step-by-step scan


def scan_jump(free: NDArray[np.bool_], x: int, y: int, k: int) -> int:
    """The jump-table entry by definition: walk move k from (x, y) one cell at a time."""
    h, w = free.shape
    dx, dy = int(MOVE_DX[k]), int(MOVE_DY[k])

    def ok(cx: int, cy: int) -> bool:
        return 0 <= cx < w and 0 <= cy < h and bool(free[cy, cx])

    t = 0
    while True:
        px, py = x + t * dx, y + t * dy
        nx, ny = px + dx, py + dy
        if not ok(nx, ny) or (k >= 4 and not (ok(nx, py) and ok(px, ny))):
            return -t
        t += 1
        if k < 4:
            sx, sy = abs(dy), abs(dx)  # the two sides of a straight move
            if any(
                ok(nx + s * sx, ny + s * sy) and not ok(nx + s * sx - dx, ny + s * sy - dy)
                for s in (1, -1)
            ):
                return t
        elif (
            scan_jump(free, nx, ny, 0 if dx > 0 else 2) > 0
            or scan_jump(free, nx, ny, 1 if dy > 0 else 3) > 0
        ):
            return t


@settings(max_examples=80, deadline=None)
@given(
    h=st.integers(1, 14),
    w=st.integers(1, 14),
    seed=st.integers(0, 2**32 - 1),
    density=st.floats(0.0, 0.5),
)
def test_jump_tables_match_a_scan(h: int, w: int, seed: int, density: float) -> None:
    free = np.random.default_rng(seed).random((h, w)) >= density
    table = jump_tables(np.where(free.ravel(), 1.0, -1.0), w, h)
    assert table.shape == (h * w, 8)
    for y, x in np.argwhere(free):
        for k in range(8):
            assert table[y * w + x, k] == scan_jump(free, int(x), int(y), k), (x, y, k)

"""The A* benchmark: our grid search against other path finders on the same queries.

Used by ``hybrid-planner bench astar --map FILE [--scen FILE] [--limit N] [--peers ...]``.
Every peer solves the same problem: an (H, W) boolean free mask, 8-connected moves costing 1
and sqrt(2), no corner cutting (a diagonal step needs both orthogonal neighbours free), the
Moving AI benchmark semantics. Queries are grid cells ``(ix, iy)``; ``free[iy, ix]``.

Problems (:func:`load_bench_problem`)
    * a Moving AI ``.map`` with its ``.scen``: the scenario lines, with their optimal lengths;
    * a Moving AI ``.map`` without a ``.scen``, or a ROS map_server YAML: ``n_random`` random
      start/goal pairs drawn in the same connected component (seeded), no optimal length.
      ROS maps are planned on the raw occupancy: occupied and unknown cells are blocked
      (optionally also every cell within ``inscribed_radius`` of them).

Peers (:data:`PEERS`; each ``(free, queries) -> [(length or None, seconds), ...]``)
    ``hybrid-planner``               :class:`planner.planning.astar.GridSearch`, weight 1.0, octile,
                                     Jump Point Search (chosen automatically on uniform grids)
    ``hybrid-planner (A*, no JPS)``  the same with ``use_jps=False``
    ``heapq``                        :func:`astar_heapq`, a plain-Python textbook A*; the
                                     readable reference implementation
    ``pyastar2d``                    C++ A* (``pip install pyastar2d``); it cuts corners and
                                     prices diagonal steps like orthogonal ones, so its path is
                                     measured with the octile metric and usually differs from
                                     the optimum (its ``exact`` says how often it does not)
    ``pathfinding``                  pure-Python ``AStarFinder`` with
                                     ``DiagonalMovement.only_when_no_obstacle``
    ``networkx``                     ``nx.astar_path`` on a grid graph built once

Each peer builds its data structures once, solves one untimed warm-up query (JIT compilation,
caches) and then times only the search call of every query. The slow pure-Python peers
(:data:`SLOW_PEERS`) run on an evenly spaced subset of at most ``peer_limit`` queries, and
every ratio is the peer's median over the queries it ran divided by our median over exactly
those queries.

Correctness: a length is *exact* when :func:`length_matches` accepts it against the
reference, which is the scenario's optimal length, or, with no optimal length known (random
queries), our own A* result (then our planner is exact by definition and the column checks the
peers against it).

Example::

    problem = load_bench_problem("arena2.map", "arena2.map.scen", limit=200)
    result = run_bench(problem, peers=["heapq", "pyastar2d"])
    text = format_table(result)
"""

from __future__ import annotations

import heapq
import importlib.util
import math
import os
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import scipy.ndimage as ndi
from numpy.typing import NDArray

from planner.errors import MapLoadError
from planner.planning.astar import GridSearch, OpenList
from planner.world.costmap import INSCRIBED_INFLATED_OBSTACLE, inflate
from planner.world.grid import OccupancyGrid
from planner.world.maps import load_map_yaml, load_movingai_map, load_movingai_scen

SQRT2 = math.sqrt(2.0)

#: Relative tolerance on lengths: the Moving AI optimal lengths are accurate to about 1e-6.
REL_TOL = 1e-6

OURS = "hybrid-planner"
OURS_NO_JPS = "hybrid-planner (A*, no JPS)"
#: Every peer, in table order (ours first).
PEERS: tuple[str, ...] = (OURS, OURS_NO_JPS, "heapq", "pyastar2d", "pathfinding", "networkx")
#: Pure-Python peers, limited to ``peer_limit`` queries.
SLOW_PEERS: frozenset[str] = frozenset({"heapq", "pathfinding", "networkx"})
#: The import a peer needs (None: nothing beyond this package).
_PEER_MODULE: dict[str, str | None] = {
    OURS: None,
    OURS_NO_JPS: None,
    "heapq": None,
    "pyastar2d": "pyastar2d",
    "pathfinding": "pathfinding",
    "networkx": "networkx",
}

PeerResult = tuple[float | None, float]


@dataclass
class AstarQuery:
    """One benchmark query.

    Attributes:
        start, goal: grid cells ``(ix, iy)`` (``free[iy, ix]``; row 0 at the map origin).
        optimal: the known optimal length in cells, or None (random queries).
        precision: half a unit of the last digit the optimal length was printed with (0 when
            exact or unknown); :func:`length_matches` adds it to the tolerance.
    """

    start: tuple[int, int]
    goal: tuple[int, int]
    optimal: float | None
    precision: float = 0.0


class BenchProblem(NamedTuple):
    """What :func:`load_bench_problem` returns (a tuple, so it also unpacks)."""

    free: NDArray[np.bool_]
    """(H, W) True where a cell is traversable."""
    width: int
    height: int
    queries: list[AstarQuery]
    description: str


# --------------------------------------------------------------------------------------------
# tolerances and query selection


def length_matches(length: float | None, reference: float | None, precision: float = 0.0) -> bool:
    """True when ``length`` equals ``reference`` up to the benchmark tolerance.

    ``|length - reference| <= 1e-6 * max(1, reference) + precision``: relative 1e-6 (absolute
    for lengths below 1, so a zero-length query needs an exact zero up to 1e-6), widened by the
    rounding of the printed reference. Two Nones (both unreachable) match; one None does not.
    """
    if length is None or reference is None:
        return length is None and reference is None
    return abs(length - reference) <= REL_TOL * max(1.0, abs(reference)) + precision


def printed_precisions(texts: Sequence[str]) -> list[float]:
    """Half a unit of the last printed digit of each number in one file's column.

    Two printing styles occur in ``.scen`` files: fixed point (every value has the same
    number of decimals ``d``, e.g. ``%.8f``), where the rounding error is at most
    ``0.5 * 10**-d``; and ``%g``-style significant digits (lak304d: 6 digits, trailing zeros
    dropped, so ``2`` stands for ``2.00000``), recognised by a varying number of decimals,
    where the rounding error is half a unit of the ``p``-th significant digit, ``p`` being the
    most significant digits any value of the file shows. Zero is exact in both styles.
    """

    def decimals(t: str) -> int:
        mant = t.strip().lower().split("e")[0]
        return len(mant.split(".")[1]) if "." in mant else 0

    def significant(t: str) -> int:
        digits = t.strip().lower().split("e")[0].replace(".", "").lstrip("+-").lstrip("0")
        return len(digits)

    if not texts:
        return []
    decs = [decimals(t) for t in texts]
    fixed = len(set(decs)) == 1
    sig = max(significant(t) for t in texts)
    out: list[float] = []
    for t, d in zip(texts, decs, strict=True):
        v = abs(float(t))
        if v == 0.0:
            out.append(0.0)
        elif fixed:
            out.append(0.5 * 10.0 ** (-d))
        else:
            out.append(0.5 * 10.0 ** (math.floor(math.log10(v)) - sig + 1))
    return out


def select_evenly(n: int, limit: int | None) -> list[int]:
    """Indices of at most ``limit`` of ``n`` items spread evenly (``floor(i * n / limit)``).

    A Moving AI ``.scen`` is sorted by bucket (path length / 4), so taking the first N queries
    would keep only the short ones; every (n / limit)-th query keeps every bucket.
    ``limit`` None or >= n keeps everything.
    """
    if limit is None or limit >= n:
        return list(range(n))
    if limit <= 0:
        return []
    return [(i * n) // limit for i in range(limit)]


def _scen_optimal_texts(path: Path) -> list[str]:
    """The raw last column of a ``.scen`` file, aligned with :func:`load_movingai_scen`."""
    out: list[str] = []
    first = True
    for line in path.read_text(encoding="utf-8").splitlines():
        stripped = line.strip()
        if not stripped:
            continue
        if first and stripped.lower().startswith("version"):
            first = False
            continue
        first = False
        fields = stripped.split("\t") if "\t" in stripped else stripped.split()
        out.append(fields[-1].strip())
    return out


# --------------------------------------------------------------------------------------------
# loading


def random_queries(free: NDArray[np.bool_], n: int, seed: int = 0) -> list[AstarQuery]:
    """``n`` random start/goal pairs, each in one connected component of ``free``.

    Components are 4-connected on purpose: without corner cutting a diagonal step needs both
    orthogonal neighbours free, so 8-connected reachability is exactly 4-connected
    reachability (an 8-connected labelling would join cells that touch only at a corner, and
    no path links them). The start is uniform over the free cells of components with at least
    two cells, the goal uniform over the other cells of its component (``default_rng(seed)``).
    """
    if n <= 0:
        return []
    labels, count = ndi.label(free)
    flat = labels.ravel()
    sizes = np.bincount(flat, minlength=count + 1)  # sizes[0]: blocked cells
    candidates = np.flatnonzero((flat > 0) & (sizes[flat] >= 2))
    if candidates.size == 0:
        raise ValueError("the map has no two connected free cells to plan between")
    order = np.argsort(flat, kind="stable")  # cells grouped by label, flat order within
    starts = np.concatenate([[0], np.cumsum(sizes)])
    width = free.shape[1]
    rng = np.random.default_rng(seed)
    out: list[AstarQuery] = []
    for _ in range(n):
        s = int(candidates[rng.integers(candidates.size)])
        lab = int(flat[s])
        members = order[starts[lab] : starts[lab + 1]]  # sorted flat indices of the component
        k = int(rng.integers(members.size - 1))
        if k >= int(np.searchsorted(members, s)):
            k += 1
        g = int(members[k])
        out.append(AstarQuery((s % width, s // width), (g % width, g // width), None))
    return out


def _ros_free(grid: OccupancyGrid, inscribed_radius: float) -> NDArray[np.bool_]:
    data = grid.data
    if inscribed_radius <= 0:
        return np.asarray(data == 0)
    # occupied (>= 1, i.e. anything not plainly free) and unknown are obstacles
    lethal = OccupancyGrid(np.where(data == 0, 0, 100).astype(np.int8), resolution=grid.resolution)
    cost = inflate(
        lethal,
        inscribed_radius=inscribed_radius,
        inflation_radius=inscribed_radius,
        cost_scaling_factor=1.0,
        lethal_threshold=100,
    ).cost
    return np.asarray(cost < INSCRIBED_INFLATED_OBSTACLE)


def load_bench_problem(
    map_path: str | os.PathLike[str],
    scen_path: str | os.PathLike[str] | None = None,
    *,
    limit: int | None = None,
    n_random: int = 100,
    seed: int = 0,
    inscribed_radius: float = 0.0,
) -> BenchProblem:
    """Load a benchmark problem.

    Args:
        map_path: a Moving AI ``.map`` or a ROS map_server ``.yaml``/``.yml``.
        scen_path: the Moving AI ``.scen`` of the map (optimal lengths known); without it the
            queries are :func:`random_queries`.
        limit: keep at most this many queries, spread evenly over the list
            (:func:`select_evenly`).
        n_random: number of random queries when there is no scenario file.
        seed: seed of the random queries.
        inscribed_radius: ROS maps only; metres around occupied/unknown cells that are blocked
            too (the robot centre's configuration space). 0 plans on the raw occupancy, where a
            cell is free exactly when its occupancy is 0.

    Raises:
        MapLoadError: unreadable files, a scenario that does not fit the map, or a scenario
            start/goal on a blocked cell.
    """
    mpath = Path(map_path)
    ros = mpath.suffix.lower() in (".yaml", ".yml")
    if ros:
        if scen_path is not None:
            raise MapLoadError(f"{scen_path}: a .scen file goes with a Moving AI .map, not a YAML")
        if not math.isfinite(inscribed_radius) or inscribed_radius < 0:
            raise ValueError(f"inscribed_radius must be >= 0, got {inscribed_radius!r}")
        grid = load_map_yaml(mpath).grid
        free = _ros_free(grid, inscribed_radius)
    else:
        grid = load_movingai_map(mpath)
        free = np.asarray(grid.data == 0)
    height, width = free.shape
    if scen_path is None:
        queries = random_queries(free, n_random, seed)
        what = f"{len(queries)} random queries, seed {seed}"
    else:
        spath = Path(scen_path)
        scen = load_movingai_scen(spath)
        precisions = printed_precisions(_scen_optimal_texts(spath))
        queries = []
        for lineno, (q, prec) in enumerate(zip(scen, precisions, strict=True), start=1):
            if (q.width, q.height) != (width, height):
                raise MapLoadError(
                    f"{spath}: query {lineno} is for a {q.width}x{q.height} map, "
                    f"but {mpath.name} is {width}x{height}"
                )
            (sx, sy), (gx, gy) = q.to_grid(height)
            for label, (x, y) in (("start", (sx, sy)), ("goal", (gx, gy))):
                if not free[y, x]:
                    raise MapLoadError(
                        f"{spath}: query {lineno} has its {label} on a blocked cell "
                        f"(column {x}, row {height - 1 - y} from the top)"
                    )
            queries.append(AstarQuery((sx, sy), (gx, gy), q.optimal_length, prec))
        what = f"{len(queries)} queries from {spath.name}"
    if limit is not None:
        queries = [queries[i] for i in select_evenly(len(queries), limit)]
        what += f", {len(queries)} kept evenly"
    desc = f"{mpath.name} ({width}x{height}, {what})"
    return BenchProblem(free, width, height, queries, desc)


# --------------------------------------------------------------------------------------------
# peers


def octile_length(xs: Sequence[int] | NDArray[Any], ys: Sequence[int] | NDArray[Any]) -> float:
    """Length of a cell path whose steps are unit or diagonal (1 and sqrt(2))."""
    dx = np.abs(np.diff(np.asarray(xs, dtype=np.int64)))
    dy = np.abs(np.diff(np.asarray(ys, dtype=np.int64)))
    lo = np.minimum(dx, dy)
    hi = np.maximum(dx, dy)
    return float(np.sum((SQRT2 - 1.0) * lo + hi))


def _timed(
    queries: Sequence[AstarQuery], solve: Callable[[AstarQuery], float | None]
) -> list[PeerResult]:
    """Warm up on the first query (untimed), then time ``solve`` on each query."""
    if not queries:
        return []
    solve(queries[0])
    out: list[PeerResult] = []
    for q in queries:
        t0 = time.perf_counter()
        length = solve(q)
        out.append((length, time.perf_counter() - t0))
    return out


def run_ours(
    free: NDArray[np.bool_],
    queries: Sequence[AstarQuery],
    *,
    use_jps: bool = True,
    open_list: OpenList = "auto",
    expansions: list[int] | None = None,
    setup: dict[str, float] | None = None,
) -> list[PeerResult]:
    """Our :class:`GridSearch` (weight 1.0, octile, 8-connected, no corner cutting).

    ``open_list`` as in :meth:`GridSearch.search` (``"auto"``: the radix heap here).
    ``setup``, if given, receives the milliseconds of the per-map work outside the query
    timings: ``grid_search_ms`` (the workspace) and ``tables_ms`` (:meth:`GridSearch.prepare`:
    move masks and, with JPS, the jump tables), measured after the compiled code is loaded.

    ``expansions``, if given, receives the expansion count of every timed query (with JPS
    these are jump points, not cells).
    """
    height, width = free.shape
    factor = np.where(free.ravel(), 1.0, -1.0)
    # load the compiled kernels on a tiny grid first, so the setup times below are the work
    GridSearch(np.ones(4), width=2, height=2).search(0, 3, use_jps=use_jps, open_list=open_list)
    t0 = time.perf_counter()
    search = GridSearch(factor, width=width, height=height)
    t1 = time.perf_counter()
    search.prepare(use_jps=use_jps)
    t2 = time.perf_counter()
    if setup is not None:
        setup["grid_search_ms"] = 1e3 * (t1 - t0)
        setup["tables_ms"] = 1e3 * (t2 - t1)
    counts: list[int] = []

    def solve(q: AstarQuery) -> float | None:
        cells, cost, n, _ = search.search(
            q.start[1] * width + q.start[0],
            q.goal[1] * width + q.goal[0],
            connectivity=8,
            allow_corner_cutting=False,
            heuristic="octile",
            weight=1.0,
            use_jps=use_jps,
            open_list=open_list,
        )
        counts.append(n)
        return None if cells is None else cost

    out = _timed(queries, solve)
    if expansions is not None:
        expansions.extend(counts[1:])  # drop the warm-up query
    return out


# The eight moves (dx, dy, cost) of the reference A*.
_MOVES: tuple[tuple[int, int, float], ...] = (
    (1, 0, 1.0),
    (-1, 0, 1.0),
    (0, 1, 1.0),
    (0, -1, 1.0),
    (1, 1, SQRT2),
    (-1, 1, SQRT2),
    (-1, -1, SQRT2),
    (1, -1, SQRT2),
)


def astar_heapq(
    free: NDArray[np.bool_], start: tuple[int, int], goal: tuple[int, int]
) -> float | None:
    """Textbook A* in plain Python: the reference the compiled planners are checked against.

    8-connected, steps cost 1 and sqrt(2), a diagonal step needs both orthogonal neighbours
    free, octile heuristic (admissible and consistent, so the first time the goal leaves the
    open list its cost is optimal). The open list is a :mod:`heapq` of ``(f, h, cell)``
    entries; a cell whose cost drops is pushed again and the stale entry skipped when popped.

    Args:
        free: (H, W) True where traversable; cells are ``(ix, iy)`` with ``free[iy, ix]``.

    Returns:
        The optimal path length in cells, or None if the goal is unreachable.
    """
    height, width = free.shape
    passable = free.ravel().tolist()
    sx, sy = start
    gx, gy = goal
    source = sy * width + sx
    target = gy * width + gx
    if not (passable[source] and passable[target]):
        return None

    def octile(x: int, y: int) -> float:
        dx = abs(x - gx)
        dy = abs(y - gy)
        return (SQRT2 - 1.0) * min(dx, dy) + max(dx, dy)

    best: dict[int, float] = {source: 0.0}
    closed: set[int] = set()
    h0 = octile(sx, sy)
    open_list: list[tuple[float, float, int]] = [(h0, h0, source)]
    while open_list:
        _, _, cur = heapq.heappop(open_list)
        if cur in closed:
            continue  # stale entry of a cell already expanded with a lower cost
        if cur == target:
            return best[cur]
        closed.add(cur)
        cx, cy = cur % width, cur // width
        g_cur = best[cur]
        for dx, dy, step in _MOVES:
            nx, ny = cx + dx, cy + dy
            if not (0 <= nx < width and 0 <= ny < height):
                continue
            nxt = ny * width + nx
            if not passable[nxt] or nxt in closed:
                continue
            if (
                dx != 0
                and dy != 0
                and not (passable[cy * width + nx] and passable[ny * width + cx])
            ):
                continue  # no corner cutting
            g_new = g_cur + step
            if g_new < best.get(nxt, math.inf):
                best[nxt] = g_new
                h = octile(nx, ny)
                heapq.heappush(open_list, (g_new + h, h, nxt))
    return None


def run_heapq(free: NDArray[np.bool_], queries: Sequence[AstarQuery]) -> list[PeerResult]:
    """:func:`astar_heapq` on each query."""
    return _timed(queries, lambda q: astar_heapq(free, q.start, q.goal))


def run_pyastar2d(free: NDArray[np.bool_], queries: Sequence[AstarQuery]) -> list[PeerResult]:
    """``pyastar2d.astar_path`` (corner cutting, unit diagonal cost); octile length of its path."""
    import pyastar2d

    weights = np.where(free, 1.0, np.inf).astype(np.float32)
    paths: list[Any] = []

    def solve(q: AstarQuery) -> float | None:
        path = pyastar2d.astar_path(
            weights, (q.start[1], q.start[0]), (q.goal[1], q.goal[0]), allow_diagonal=True
        )
        paths.append(path)
        return None  # measured below, outside the timed call

    timed = _timed(queries, solve)
    out: list[PeerResult] = []
    for (_, seconds), path in zip(timed, paths[1:], strict=True):
        length = None if path is None else octile_length(path[:, 1], path[:, 0])
        out.append((length, seconds))
    return out


def run_pathfinding(free: NDArray[np.bool_], queries: Sequence[AstarQuery]) -> list[PeerResult]:
    """The ``pathfinding`` package's A* (octile heuristic, no corner cutting).

    The grid is built once; its per-search node state is reset with ``grid.cleanup()`` before
    each query, outside the timed call (``find_path`` would otherwise reset it itself).
    """
    from pathfinding.core.diagonal_movement import DiagonalMovement
    from pathfinding.core.grid import Grid
    from pathfinding.finder.a_star import AStarFinder

    grid = Grid(matrix=free.astype(np.int8))  # matrix[y][x] > 0 walkable; node(x, y)
    finder = AStarFinder(diagonal_movement=DiagonalMovement.only_when_no_obstacle)
    nodes: list[Any] = []

    def reset() -> None:
        grid.cleanup()
        grid.dirty = False

    def solve(q: AstarQuery) -> float | None:
        path, _runs = finder.find_path(
            grid.node(q.start[0], q.start[1]), grid.node(q.goal[0], q.goal[1]), grid
        )
        nodes.append(path)
        return None

    out: list[PeerResult] = []
    if not queries:
        return out
    reset()
    solve(queries[0])  # warm-up
    nodes.clear()
    for q in queries:
        reset()
        t0 = time.perf_counter()
        solve(q)
        out.append((None, time.perf_counter() - t0))
    for i, path in enumerate(nodes):
        if path:
            out[i] = (octile_length([n.x for n in path], [n.y for n in path]), out[i][1])
    return out


def _grid_edges(free: NDArray[np.bool_]) -> list[tuple[int, int, float]]:
    """Weighted edges of the 8-connected no-corner-cutting grid graph (flat cell ids)."""
    height, width = free.shape
    ids = np.arange(height * width, dtype=np.int64).reshape(height, width)
    edges: list[tuple[int, int, float]] = []
    # east and north neighbours: both cells free
    for a, b, fa, fb in (
        (ids[:, :-1], ids[:, 1:], free[:, :-1], free[:, 1:]),
        (ids[:-1, :], ids[1:, :], free[:-1, :], free[1:, :]),
    ):
        m = fa & fb
        edges.extend((u, v, 1.0) for u, v in zip(a[m].tolist(), b[m].tolist(), strict=True))
    # diagonals (y, x) -> (y+1, x+1) and (y, x+1) -> (y+1, x): both orthogonal cells free too
    block = free[:-1, :-1] & free[:-1, 1:] & free[1:, :-1] & free[1:, 1:]
    for a, b in ((ids[:-1, :-1], ids[1:, 1:]), (ids[:-1, 1:], ids[1:, :-1])):
        edges.extend(
            (u, v, SQRT2) for u, v in zip(a[block].tolist(), b[block].tolist(), strict=True)
        )
    return edges


def run_networkx(free: NDArray[np.bool_], queries: Sequence[AstarQuery]) -> list[PeerResult]:
    """``networkx.astar_path`` with the octile heuristic on a graph built once."""
    import networkx as nx

    height, width = free.shape
    graph = nx.Graph()
    graph.add_nodes_from(np.flatnonzero(free.ravel()).tolist())
    graph.add_weighted_edges_from(_grid_edges(free))

    def octile(u: int, v: int) -> float:
        dx = abs(u % width - v % width)
        dy = abs(u // width - v // width)
        return (SQRT2 - 1.0) * min(dx, dy) + max(dx, dy)

    paths: list[list[int] | None] = []

    def solve(q: AstarQuery) -> float | None:
        try:
            path = nx.astar_path(
                graph,
                q.start[1] * width + q.start[0],
                q.goal[1] * width + q.goal[0],
                heuristic=octile,
                weight="weight",
            )
        except (nx.NetworkXNoPath, nx.NodeNotFound):  # unreachable, or a blocked end cell
            path = None
        paths.append(path)
        return None

    timed = _timed(queries, solve)
    out: list[PeerResult] = []
    for (_, seconds), path in zip(timed, paths[1:], strict=True):
        if path is None:
            out.append((None, seconds))
        else:
            cells = np.asarray(path, dtype=np.int64)
            out.append((octile_length(cells % width, cells // width), seconds))
    return out


_RUNNERS: dict[str, Callable[[NDArray[np.bool_], Sequence[AstarQuery]], list[PeerResult]]] = {
    OURS: run_ours,
    OURS_NO_JPS: lambda free, queries: run_ours(free, queries, use_jps=False),
    "heapq": run_heapq,
    "pyastar2d": run_pyastar2d,
    "pathfinding": run_pathfinding,
    "networkx": run_networkx,
}


def peer_unavailable(name: str) -> str | None:
    """Why peer ``name`` cannot run here (its package is missing), or None if it can."""
    module = _PEER_MODULE[name]
    if module is not None and importlib.util.find_spec(module) is None:
        return f"{module} is not installed (pip install {module})"
    return None


# --------------------------------------------------------------------------------------------
# running and reporting


def _summary(
    results: Sequence[PeerResult],
    queries: Sequence[AstarQuery],
    references: Sequence[float | None],
    precisions: Sequence[float],
) -> dict[str, Any]:
    times = [s for _, s in results]
    exact = 0
    no_path = 0
    max_rel: float | None = None
    for (length, _), ref, prec in zip(results, references, precisions, strict=True):
        if length_matches(length, ref, prec):
            exact += 1
        if length is None or ref is None:
            no_path += int(length is None and ref is not None)
            continue
        rel = abs(length - ref) / ref if ref > 0 else abs(length - ref)
        max_rel = rel if max_rel is None else max(max_rel, rel)
    return {
        "queries": len(queries),
        "median_ms": 1e3 * statistics.median(times) if times else None,
        "mean_ms": 1e3 * statistics.fmean(times) if times else None,
        "exact": exact,
        "max_rel_error": max_rel,
        "no_path": no_path,
    }


def run_bench(
    problem: BenchProblem,
    *,
    peers: Sequence[str] | None = None,
    peer_limit: int | None = 50,
    open_list: OpenList = "auto",
) -> dict[str, Any]:
    """Run our planner and the peers on ``problem``'s queries.

    Args:
        problem: from :func:`load_bench_problem`.
        peers: names from :data:`PEERS` (None: all). Ours (``hybrid-planner``) always runs.
        peer_limit: at most this many queries (evenly spaced) for the slow pure-Python peers
            (:data:`SLOW_PEERS`); None runs them on every query.
        open_list: the open list of our planner (and of the no-JPS entry), as in
            :meth:`planner.planning.astar.GridSearch.search`.

    Returns:
        A JSON-ready dict::

            {"queries": N, "map": description,
             "results": {name: {"queries", "median_ms", "mean_ms", "exact", "max_rel_error",
                                "no_path", "ratio_vs_ours"}},
             "skipped": {name: reason}}   # not installed, or raised an exception

        ``exact`` counts lengths accepted by :func:`length_matches` against the optimal length
        (our own length when none is known); ``max_rel_error`` is the largest
        ``|length - reference| / reference`` (absolute for a zero reference; None if no path was
        found); ``no_path`` counts
        queries the peer found no path for although one exists; ``ratio_vs_ours`` is the
        peer's median time over our median time on the same queries. Our entry (and the
        no-JPS one) also has ``mean_expansions`` and ``expansions_per_second``; ours has
        ``setup_ms`` (see :func:`run_ours`).

    Raises:
        ValueError: an unknown peer name.
    """
    names = list(PEERS[1:]) if peers is None else [p for p in peers if p != OURS]
    unknown = [p for p in names if p not in _RUNNERS]
    if unknown:
        raise ValueError(f"unknown peer(s) {unknown}; choose from {list(PEERS)}")
    names = list(dict.fromkeys(names))
    free = problem.free
    queries = list(problem.queries)
    n = len(queries)

    ours_exp: list[int] = []
    setup: dict[str, float] = {}
    ours = run_ours(free, queries, open_list=open_list, expansions=ours_exp, setup=setup)
    references = [
        q.optimal if q.optimal is not None else r[0] for q, r in zip(queries, ours, strict=True)
    ]
    precisions = [q.precision for q in queries]
    our_times = [s for _, s in ours]

    def ratio(times: Sequence[float], idx: Sequence[int]) -> float | None:
        if not idx:
            return None
        base = statistics.median([our_times[i] for i in idx])
        return statistics.median(times) / base if base > 0 else None

    def expansion_stats(counts: Sequence[int], times: Sequence[float]) -> dict[str, float]:
        total = sum(times)
        return {
            "mean_expansions": statistics.fmean(counts) if counts else 0.0,
            "expansions_per_second": sum(counts) / total if total > 0 else 0.0,
        }

    results: dict[str, dict[str, Any]] = {}
    entry = _summary(ours, queries, references, precisions)
    entry["ratio_vs_ours"] = 1.0
    entry.update(expansion_stats(ours_exp, our_times))
    entry["setup_ms"] = setup
    results[OURS] = entry

    skipped: dict[str, str] = {}
    for name in names:
        reason = peer_unavailable(name)
        if reason is not None:
            skipped[name] = reason
            continue
        idx = select_evenly(n, peer_limit) if name in SLOW_PEERS else list(range(n))
        sub = [queries[i] for i in idx]
        counts: list[int] = []
        if name == OURS_NO_JPS:
            res = run_ours(free, sub, use_jps=False, open_list=open_list, expansions=counts)
        else:
            try:
                res = _RUNNERS[name](free, sub)
            except Exception as exc:  # a third-party peer broke: report it, keep the others
                skipped[name] = f"failed: {type(exc).__name__}: {exc}"
                continue
        entry = _summary(res, sub, [references[i] for i in idx], [precisions[i] for i in idx])
        entry["ratio_vs_ours"] = ratio([s for _, s in res], idx)
        if name == OURS_NO_JPS:
            entry.update(expansion_stats(counts, [s for _, s in res]))
        results[name] = entry
    return {
        "queries": n,
        "map": problem.description,
        "open_list": open_list,
        "results": results,
        "skipped": skipped,
    }


def format_table(result: dict[str, Any]) -> str:
    """A plain-text table of a :func:`run_bench` result (one row per peer, skipped below)."""

    def num(v: Any, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    header = ("peer", "queries", "exact", "max rel err", "median ms", "mean ms", "ratio")
    rows: list[tuple[str, ...]] = []
    for name, r in result["results"].items():
        rows.append(
            (
                name,
                str(r["queries"]),
                f"{r['exact']}/{r['queries']}",
                num(r["max_rel_error"], ".1e"),
                num(r["median_ms"], ".3f"),
                num(r["mean_ms"], ".3f"),
                num(r["ratio_vs_ours"], ".2f"),
            )
        )
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(header)]

    def line(cells: Sequence[str]) -> str:
        first = cells[0].ljust(widths[0])
        rest = [c.rjust(w) for c, w in zip(cells[1:], widths[1:], strict=True)]
        return "  ".join([first, *rest]).rstrip()

    title = f"A* benchmark: {result['map']}"
    if result.get("open_list", "auto") != "auto":
        title += f"; our open list: {result['open_list']} heap"
    out = [title, line(header), line(["-" * w for w in widths])]
    out.extend(line(row) for row in rows)
    ours = result["results"].get(OURS)
    if ours is not None and "mean_expansions" in ours:
        out.append(
            f"{OURS}: {ours['mean_expansions']:.1f} expansions/query (JPS counts jump points), "
            f"{ours['expansions_per_second']:.3g} expansions/s"
        )
    setup = (ours or {}).get("setup_ms")
    if setup:
        out.append(
            f"{OURS}: once per map, outside the query times: workspace "
            f"{setup['grid_search_ms']:.1f} ms, move masks and jump tables "
            f"{setup['tables_ms']:.1f} ms"
        )
    out.append("ratio = peer median / our median on the same queries")
    for name, reason in result.get("skipped", {}).items():
        out.append(f"skipped {name}: {reason}")
    return "\n".join(out) + "\n"

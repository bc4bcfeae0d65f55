"""The path finders the A* benchmark (:mod:`planner.bench.astar`) compares, and whether each
can run here.

Every peer solves the same problem: an (H, W) boolean free mask, 8-connected moves costing 1
and sqrt(2), no corner cutting (a diagonal step needs both orthogonal neighbours free), the
Moving AI benchmark semantics. Queries (:class:`AstarQuery`) are grid cells ``(ix, iy)``;
``free[iy, ix]``.

Peers (:data:`PEERS`; each ``(free, queries) -> [(length or None, seconds), ...]``, see
:data:`RUNNERS`)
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

The third-party packages are optional (the ``bench`` extra) and imported only when their peer
runs; :func:`peer_unavailable` says why one cannot. Each peer builds its data structures once,
solves one untimed warm-up query (JIT compilation, caches) and then times only the search call
of every query.
"""

from __future__ import annotations

import heapq
import importlib.util
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.planning.astar import GridSearch, OpenList

SQRT2 = math.sqrt(2.0)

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
            exact or unknown); :func:`planner.bench.astar.length_matches` adds it to the
            tolerance.
    """

    start: tuple[int, int]
    goal: tuple[int, int]
    optimal: float | None
    precision: float = 0.0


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


#: Peer name -> its runner.
RUNNERS: dict[str, Callable[[NDArray[np.bool_], Sequence[AstarQuery]], list[PeerResult]]] = {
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


__all__ = [
    "OURS",
    "OURS_NO_JPS",
    "PEERS",
    "RUNNERS",
    "SLOW_PEERS",
    "AstarQuery",
    "PeerResult",
    "astar_heapq",
    "octile_length",
    "peer_unavailable",
    "run_heapq",
    "run_networkx",
    "run_ours",
    "run_pathfinding",
    "run_pyastar2d",
]

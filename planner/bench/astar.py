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

Peers: the path finders of :mod:`planner.bench.peers` (:data:`PEERS`: ours with and
without Jump Point Search, a plain-Python ``heapq`` A*, and the optional ``pyastar2d``,
``pathfinding`` and ``networkx``). Peers whose package is missing are skipped with the reason,
and so is a peer that raises. The slow pure-Python peers
(:data:`~planner.bench.peers.SLOW_PEERS`) run on an evenly spaced subset of at most
``peer_limit`` queries, and every ratio is the peer's median over the queries it ran divided
by our median over exactly those queries.

Correctness: a length is *exact* when :func:`length_matches` accepts it against the
reference, which is the scenario's optimal length, or, with no optimal length known (random
queries), our own A* result (then our planner is exact by definition and the column checks the
peers against it).

Example (not run)::

    # the Moving AI files are in ../shared/bench-data/movingai/
    problem = load_bench_problem("arena2.map", "arena2.map.scen", limit=200)
    result = run_bench(problem, peers=["heapq", "pyastar2d"])
    text = format_table(result)
"""

from __future__ import annotations

import math
import os
import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import scipy.ndimage as ndi
from numpy.typing import NDArray

from planner.bench.peers import (
    OURS,
    OURS_NO_JPS,
    PEERS,
    RUNNERS,
    SLOW_PEERS,
    AstarQuery,
    PeerResult,
    peer_unavailable,
    run_ours,
)
from planner.errors import MapLoadError
from planner.planning.astar import OpenList
from planner.world.costmap import INSCRIBED_INFLATED_OBSTACLE, inflate
from planner.world.grid import OccupancyGrid
from planner.world.maps import load_map_yaml, load_movingai_map, load_movingai_scen

#: Relative tolerance on lengths: the Moving AI optimal lengths are accurate to about 1e-6.
REL_TOL = 1e-6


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
    unknown = [p for p in names if p not in RUNNERS]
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
                res = RUNNERS[name](free, sub)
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

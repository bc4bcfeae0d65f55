"""Tests for planner.bench.astar (the A* benchmark) and planner.bench.peers (the path finders it
compares, with the plain-Python reference A*)."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.ndimage as ndi
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.bench import peers
from planner.bench.astar import (
    BenchProblem,
    format_table,
    length_matches,
    load_bench_problem,
    printed_precisions,
    random_queries,
    run_bench,
    select_evenly,
)
from planner.bench.peers import (
    OURS,
    OURS_NO_JPS,
    PEERS,
    AstarQuery,
    astar_heapq,
    octile_length,
    peer_unavailable,
)
from planner.errors import MapLoadError
from planner.planning.astar import GridSearch
from planner.world.grid import OccupancyGrid
from planner.world.maps import save_map

SQRT2 = math.sqrt(2.0)
#: The third-party peers (the ``bench`` extra), and those of them installed here.
THIRD_PARTY = ("pyastar2d", "pathfinding", "networkx")
OPTIONAL = [p for p in THIRD_PARTY if peer_unavailable(p) is None]
#: Peers that must find the optimal length of every query (pyastar2d cuts corners).
EXACT_PEERS = (OURS, OURS_NO_JPS, "heapq", "pathfinding", "networkx")
RESULT_KEYS = {"median_ms", "mean_ms", "exact", "max_rel_error", "queries", "ratio_vs_ours"}

TINY_MAP = """type octile
height 4
width 5
map
.....
.@@@.
.....
.....
"""
# (x, y from the top) -> optimal length, worked out by hand
TINY_QUERIES = [
    ((0, 0), (4, 0), 4.0),
    ((0, 0), (4, 3), 2 + 3 + SQRT2),  # down the left column (no corner cutting), then octile
    ((2, 0), (2, 2), 6.0),  # round either end of the wall
    ((1, 3), (1, 3), 0.0),
    ((0, 3), (3, 2), 2 + SQRT2),
    ((4, 3), (0, 0), 2 + 3 + SQRT2),
]


def write_tiny(
    tmp_path: Path, queries=TINY_QUERIES, header: str = "version 1\n"
) -> tuple[Path, Path]:
    m = tmp_path / "tiny.map"
    m.write_text(TINY_MAP)
    lines = [
        f"{k}\ttiny.map\t5\t4\t{sx}\t{sy}\t{gx}\t{gy}\t{opt:.8f}"
        for k, ((sx, sy), (gx, gy), opt) in enumerate(queries)
    ]
    s = tmp_path / "tiny.map.scen"
    s.write_text(header + "\n".join(lines) + "\n")
    return m, s


# ---------------------------------------------------------------------------------------------
# helpers


def test_length_matches() -> None:
    assert length_matches(1.0, 1.0 + 9e-7)
    assert not length_matches(1.0, 1.0 + 2e-6)
    assert length_matches(1000.0, 1000.0005)  # relative
    assert length_matches(3.414213, 3.41421, 5e-6)
    assert length_matches(0.0, 0.0) and not length_matches(1e-5, 0.0)
    assert length_matches(None, None)
    assert not length_matches(None, 2.0) and not length_matches(2.0, None)


def test_printed_precisions() -> None:
    assert printed_precisions([]) == []
    assert printed_precisions(["4.00000000", "0.00000000", "12.41421356"]) == pytest.approx(
        [5e-9, 0.0, 5e-9]
    )
    # %g style: the number of decimals varies, precision follows the significant digits
    assert printed_precisions(["3.41421", "111.64", "17", "0", "1234.56"]) == pytest.approx(
        [5e-6, 5e-4, 5e-5, 0.0, 5e-3]
    )


def test_select_evenly() -> None:
    assert select_evenly(10, None) == list(range(10))
    assert select_evenly(10, 20) == list(range(10))
    assert select_evenly(10, 0) == []
    assert select_evenly(10, 5) == [0, 2, 4, 6, 8]
    idx = select_evenly(1780, 50)
    assert len(idx) == len(set(idx)) == 50 and idx[0] == 0 and idx[-1] >= 1780 - 36


def test_octile_length() -> None:
    assert octile_length([0], [0]) == 0.0
    assert octile_length([0, 1, 2, 2], [0, 1, 1, 3]) == pytest.approx(SQRT2 + 1 + 2)


# ---------------------------------------------------------------------------------------------
# the reference A*


def test_heapq_reference_literal() -> None:
    free = np.ones((4, 5), dtype=bool)
    free[2, 1:4] = False  # the tiny map's wall, in grid rows (row 0 at the bottom)
    assert astar_heapq(free, (0, 3), (4, 0)) == pytest.approx(5 + SQRT2)
    assert astar_heapq(free, (2, 3), (2, 1)) == pytest.approx(6.0)
    assert astar_heapq(free, (1, 0), (1, 0)) == 0.0
    # corner cutting is refused
    two = np.array([[True, False], [False, True]])
    assert astar_heapq(two, (0, 0), (1, 1)) is None
    # blocked start or goal
    assert astar_heapq(free, (1, 2), (0, 0)) is None
    assert astar_heapq(free, (0, 0), (3, 2)) is None


@settings(max_examples=40, deadline=None)
@given(
    h=st.integers(1, 25),
    w=st.integers(1, 25),
    seed=st.integers(0, 2**32 - 1),
    density=st.floats(0.0, 0.5),
)
def test_heapq_reference_agrees_with_ours(h: int, w: int, seed: int, density: float) -> None:
    rng = np.random.default_rng(seed)
    free = rng.random((h, w)) >= density
    cells = np.flatnonzero(free)
    if cells.size == 0:
        return
    search = GridSearch(np.where(free.ravel(), 1.0, -1.0), width=w, height=h)
    for _ in range(4):
        s, g = (int(v) for v in rng.choice(cells, size=2))
        ref = astar_heapq(free, (s % w, s // w), (g % w, g // w))
        for use_jps in (True, False):
            path, cost, _, _ = search.search(s, g, weight=1.0, use_jps=use_jps)
            if ref is None:
                assert path is None
            else:
                assert cost == pytest.approx(ref, rel=1e-12, abs=1e-12)


# ---------------------------------------------------------------------------------------------
# Moving AI problems


def test_load_movingai_problem(tmp_path: Path) -> None:
    m, s = write_tiny(tmp_path)
    prob = load_bench_problem(m, s)
    assert isinstance(prob, BenchProblem)
    free, width, height, queries, desc = prob  # also a plain tuple
    assert (width, height) == (5, 4) and free.shape == (4, 5)
    assert not free[2, 1] and free[3, 1]  # text row 1 is grid row 2
    assert len(queries) == len(TINY_QUERIES)
    q = queries[1]
    assert q.start == (0, 3) and q.goal == (4, 0)  # y flipped
    assert q.optimal == pytest.approx(5 + SQRT2)
    assert q.precision == pytest.approx(5e-9)
    assert "tiny.map" in desc and "5x4" in desc
    limited = load_bench_problem(m, s, limit=3)
    assert [x.start for x in limited.queries] == [queries[i].start for i in (0, 2, 4)]


def test_run_bench_movingai(tmp_path: Path) -> None:
    # every peer importable here runs; the missing ones are covered by the next tests
    m, s = write_tiny(tmp_path)
    prob = load_bench_problem(m, s)
    result = run_bench(prob, peers=["heapq", OURS_NO_JPS, *OPTIONAL])
    assert result["queries"] == len(TINY_QUERIES)
    assert result["map"] == prob.description
    assert set(result) == {"queries", "map", "open_list", "results", "skipped"}
    res = result["results"]
    assert list(res) == [OURS, "heapq", OURS_NO_JPS, *OPTIONAL]
    assert result["skipped"] == {}
    n = len(TINY_QUERIES)
    for name in res:
        r = res[name]
        assert RESULT_KEYS <= set(r)
        assert r["queries"] == n
        assert r["median_ms"] >= 0 and r["mean_ms"] >= 0
        assert r["ratio_vs_ours"] is not None and r["ratio_vs_ours"] > 0
        if name in EXACT_PEERS:
            assert r["exact"] == n, name
            assert r["max_rel_error"] is not None and r["max_rel_error"] < 1e-6
            assert r["no_path"] == 0
    assert res[OURS]["ratio_vs_ours"] == 1.0
    assert res[OURS]["mean_expansions"] >= 1 and res[OURS]["expansions_per_second"] > 0
    setup = res[OURS]["setup_ms"]
    assert set(setup) == {"grid_search_ms", "tables_ms"} and min(setup.values()) >= 0
    if "pyastar2d" in res:
        # pyastar2d cuts corners with unit diagonals, so it may miss the optimum; it must
        # still find a path for every query, measured with the octile metric
        assert res["pyastar2d"]["queries"] == n and res["pyastar2d"]["no_path"] == 0
    json.dumps(result, allow_nan=False)  # JSON-ready
    table = format_table(result)
    for name in res:
        assert name in table
    assert "median ms" in table and "ratio" in table and f"{n}/{n}" in table
    assert "skipped" not in table


@pytest.mark.parametrize("name", THIRD_PARTY)
def test_missing_peer_is_skipped_with_the_reason(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, name: str
) -> None:
    # the package cannot be imported (as if not installed), whether or not it is here
    monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(ImportError):
        __import__(name)
    reason = f"{name} is not installed (pip install {name})"
    assert peer_unavailable(name) == reason
    m, s = write_tiny(tmp_path)
    result = run_bench(load_bench_problem(m, s), peers=["heapq", name])
    assert result["skipped"] == {name: reason}
    assert list(result["results"]) == [OURS, "heapq"]  # the others still run
    assert result["results"]["heapq"]["exact"] == len(TINY_QUERIES)
    json.dumps(result, allow_nan=False)
    assert f"skipped {name}: {reason}" in format_table(result).splitlines()


def test_peer_that_raises_is_skipped_with_the_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken(free: object, queries: object) -> list[tuple[float | None, float]]:
        raise RuntimeError("segfault averted")

    monkeypatch.setitem(peers.RUNNERS, "heapq", broken)
    m, s = write_tiny(tmp_path)
    result = run_bench(load_bench_problem(m, s), peers=["heapq", OURS_NO_JPS])
    assert result["skipped"] == {"heapq": "failed: RuntimeError: segfault averted"}
    assert list(result["results"]) == [OURS, OURS_NO_JPS]
    assert "skipped heapq: failed: RuntimeError: segfault averted" in format_table(result)


def test_run_bench_binary_open_list(tmp_path: Path) -> None:
    m, s = write_tiny(tmp_path)
    result = run_bench(load_bench_problem(m, s), peers=[OURS_NO_JPS], open_list="binary")
    n = len(TINY_QUERIES)
    assert result["open_list"] == "binary"
    assert result["results"][OURS]["exact"] == result["results"][OURS_NO_JPS]["exact"] == n
    assert "open list: binary heap" in format_table(result)


def test_peer_limit_and_ratios(tmp_path: Path) -> None:
    queries = TINY_QUERIES * 4
    m, s = write_tiny(tmp_path, queries)
    result = run_bench(load_bench_problem(m, s), peers=["heapq"], peer_limit=5)
    r = result["results"]
    assert r[OURS]["queries"] == len(queries)
    assert r["heapq"]["queries"] == 5 and r["heapq"]["exact"] == 5
    assert r["heapq"]["ratio_vs_ours"] > 0
    full = run_bench(load_bench_problem(m, s), peers=["heapq"], peer_limit=None)
    assert full["results"]["heapq"]["queries"] == len(queries)


def test_run_bench_default_runs_every_peer(tmp_path: Path) -> None:
    m, s = write_tiny(tmp_path)
    result = run_bench(load_bench_problem(m, s))
    assert set(result["results"]) | set(result["skipped"]) == set(PEERS)
    assert set(result["results"]) == {OURS, OURS_NO_JPS, "heapq", *OPTIONAL}
    assert set(result["skipped"]) == set(THIRD_PARTY) - set(OPTIONAL)
    for name, reason in result["skipped"].items():
        assert reason == f"{name} is not installed (pip install {name})"


def test_run_bench_rejects_unknown_peer(tmp_path: Path) -> None:
    m, s = write_tiny(tmp_path)
    with pytest.raises(ValueError, match="unknown peer"):
        run_bench(load_bench_problem(m, s), peers=["dijkstra9000"])


def test_scenario_must_fit_the_map(tmp_path: Path) -> None:
    m, _ = write_tiny(tmp_path)
    bad = tmp_path / "bad.scen"
    bad.write_text("version 1\n0\ttiny.map\t6\t4\t0\t0\t1\t0\t1.0\n")
    with pytest.raises(MapLoadError, match="6x4"):
        load_bench_problem(m, bad)
    blocked = tmp_path / "blocked.scen"
    blocked.write_text("version 1\n0\ttiny.map\t5\t4\t1\t1\t0\t0\t1.0\n")
    with pytest.raises(MapLoadError, match="blocked"):
        load_bench_problem(m, blocked)


def test_old_scen_format_with_six_digits(tmp_path: Path) -> None:
    m = tmp_path / "tiny.map"
    m.write_text(TINY_MAP)
    s = tmp_path / "tiny.map.scen"
    s.write_text(
        "0\ttiny.map\t5\t4\t0\t3\t3\t2\t3.41421\n"
        "0\ttiny.map\t5\t4\t0\t0\t4\t3\t6.41421\n"
        "0\ttiny.map\t5\t4\t0\t0\t4\t0\t4\n"
    )
    prob = load_bench_problem(m, s)
    assert [q.precision for q in prob.queries] == pytest.approx([5e-6, 5e-6, 5e-6])
    result = run_bench(prob, peers=["heapq"])
    assert result["results"][OURS]["exact"] == 3
    assert result["results"]["heapq"]["exact"] == 3


# ---------------------------------------------------------------------------------------------
# ROS map problems (random queries)


def ros_map(tmp_path: Path) -> Path:
    data = np.zeros((30, 40), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    data[5:25, 20] = 100  # a wall
    data[10:14, 30:34] = -1  # unknown patch
    data[2:6, 2:6] = 100  # a closed box: its inside is its own component
    data[3:5, 3:5] = 0
    yaml_path, _ = save_map(OccupancyGrid(data, resolution=0.05), tmp_path / "room.yaml")
    return yaml_path


def test_random_queries_same_component(tmp_path: Path) -> None:
    prob = load_bench_problem(ros_map(tmp_path), n_random=5, seed=0)
    assert len(prob.queries) == 5
    labels, _ = ndi.label(prob.free)
    for q in prob.queries:
        assert q.optimal is None
        assert q.start != q.goal
        (sx, sy), (gx, gy) = q.start, q.goal
        assert prob.free[sy, sx] and prob.free[gy, gx]
        assert labels[sy, sx] == labels[gy, gx]
    # unknown cells are blocked
    assert not prob.free[10:14, 30:34].any()
    again = load_bench_problem(ros_map(tmp_path), n_random=5, seed=0)
    assert [(q.start, q.goal) for q in again.queries] == [(q.start, q.goal) for q in prob.queries]
    other = load_bench_problem(ros_map(tmp_path), n_random=5, seed=1)
    assert [q.start for q in other.queries] != [q.start for q in prob.queries]
    assert "random" in prob.description


def test_random_queries_diagonal_touch_is_not_connected() -> None:
    free = np.array([[True, False], [False, True]])
    # (0, 0) touches the rest only at a corner: never paired with it
    padded = np.pad(free, ((0, 0), (0, 1)), constant_values=True)
    for q in random_queries(padded, 20, seed=3):
        assert (0, 0) not in (q.start, q.goal)
        assert astar_heapq(padded, q.start, q.goal) is not None
    with pytest.raises(ValueError):
        random_queries(free, 3)  # no two 4-connected free cells


@settings(max_examples=40, deadline=None)
@given(
    h=st.integers(1, 20),
    w=st.integers(1, 20),
    seed=st.integers(0, 2**32 - 1),
    density=st.floats(0.0, 0.6),
)
@pytest.mark.slow
def test_random_queries_property(h: int, w: int, seed: int, density: float) -> None:
    free = np.random.default_rng(seed).random((h, w)) >= density
    labels, _ = ndi.label(free)
    if not (np.bincount(labels.ravel())[1:] >= 2).any():
        with pytest.raises(ValueError):
            random_queries(free, 4, seed=seed)
        return
    for q in random_queries(free, 8, seed=seed):
        (sx, sy), (gx, gy) = q.start, q.goal
        assert q.start != q.goal and free[sy, sx] and free[gy, gx]
        assert labels[sy, sx] == labels[gy, gx]
        assert astar_heapq(free, q.start, q.goal) is not None


def test_run_bench_ros(tmp_path: Path) -> None:
    prob = load_bench_problem(ros_map(tmp_path), n_random=5, seed=0)
    result = run_bench(prob, peers=["heapq", *OPTIONAL])
    res = result["results"]
    assert set(res) == {OURS, "heapq", *OPTIONAL} and result["skipped"] == {}
    # no optimal length known: the reference is our own A*
    assert res[OURS]["exact"] == 5 and res[OURS]["max_rel_error"] == 0.0
    assert res["heapq"]["exact"] == 5 and res["heapq"]["no_path"] == 0
    for name in ("pathfinding", "networkx"):
        if name in OPTIONAL:
            assert res[name]["exact"] == 5 and res[name]["no_path"] == 0
    json.dumps(result, allow_nan=False)


def test_ros_inscribed_radius(tmp_path: Path) -> None:
    yaml_path = ros_map(tmp_path)
    raw = load_bench_problem(yaml_path, n_random=3)
    fat = load_bench_problem(yaml_path, n_random=3, inscribed_radius=0.1)
    assert fat.free.sum() < raw.free.sum()
    assert not (fat.free & ~raw.free).any()
    assert raw.free[5:25, 19].all() and not raw.free[5:25, 20].any()
    assert not fat.free[5:25, 18:23].any()  # the wall and 2 cells (0.1 m) each side
    with pytest.raises(ValueError):
        load_bench_problem(yaml_path, inscribed_radius=-1.0)
    with pytest.raises(MapLoadError):
        load_bench_problem(yaml_path, tmp_path / "x.scen")


def test_empty_query_list_is_fine() -> None:
    free = np.ones((3, 3), dtype=bool)
    result = run_bench(BenchProblem(free, 3, 3, [], "empty"), peers=["heapq"])
    assert result["queries"] == 0
    assert result["results"][OURS]["median_ms"] is None
    format_table(result)


def test_astar_query_defaults() -> None:
    q = AstarQuery((0, 0), (1, 1), None)
    assert q.precision == 0.0


# ---------------------------------------------------------------------------------------------
# the command line


def test_cli_bench_astar(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from planner.cli.main import main

    m, _ = write_tiny(tmp_path)  # MAP.scen beside MAP is picked up by itself
    out = tmp_path / "bench.json"
    rc = main(["bench", "astar", "--map", str(m), "--open-list", "binary", "--json", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "our open list: binary heap" in text and "expansions/query" in text
    assert "move masks and jump tables" in text
    result = json.loads(out.read_text())
    n = len(TINY_QUERIES)
    assert result["queries"] == n and result["open_list"] == "binary"
    assert result["results"][OURS]["exact"] == n
    rc = main(["bench", "astar", "--map", str(m), "--peers", "heapq", "--limit", "2"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "heapq" in text and "2/2" in text and "open list" not in text


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--seed", "-1"], "--seed must be non-negative, got -1"),
        (["--limit", "-3"], "--limit must be at least 1, got -3"),
        (["--limit", "0"], "--limit must be at least 1, got 0"),
        (["--random", "-5"], "--random must be at least 1, got -5"),
        (["--peer-limit", "-1"], "--peer-limit must be at least 1, got -1"),
    ],
)
def test_cli_bench_astar_bad_numbers_name_the_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], needle: str
) -> None:
    from planner.cli.main import main

    m, _ = write_tiny(tmp_path)
    assert main(["bench", "astar", "--map", str(m), *extra]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"error: {needle}"


def test_cli_bench_astar_empty_scen_is_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from planner.cli.main import main

    m, s = write_tiny(tmp_path, queries=[])
    assert main(["bench", "astar", "--map", str(m), "--scen", str(s)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {s}: no queries") and "Traceback" not in err


def test_cli_bench_astar_runs_only_ours_without_peers(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``--peers`` adds peers (its help and the README): without it only ours runs."""
    import planner.bench.astar as bench_astar
    from planner.cli.main import main

    seen: list[Any] = []
    real = bench_astar.run_bench

    def spy(problem: Any, **kw: Any) -> Any:
        seen.append(kw["peers"])
        return real(problem, **kw)

    monkeypatch.setattr(bench_astar, "run_bench", spy)
    m, _ = write_tiny(tmp_path)
    out = tmp_path / "b.json"
    assert main(["bench", "astar", "--map", str(m), "--json", str(out)]) == 0
    assert seen == [[]]
    assert set(json.loads(out.read_text())["results"]) == {OURS}
    capsys.readouterr()
    assert main(["bench", "astar", "--map", str(m), "--peers"]) == 0
    assert seen[-1] == ["heapq", "pyastar2d", "pathfinding", "networkx"]
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    assert "--map ../shared/bench-data/movingai/<map>.map --peers" in readme

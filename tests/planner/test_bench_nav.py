"""The BARN-style world generator and ``bench nav`` (issue 12)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from planner.tuning.navbench import (
    NavCase,
    barn_metric,
    execute,
    format_markdown,
    make_cases,
    run_case,
    summarize,
    write_outputs,
)
from planner.world.barn import CELLS, LATTICE, RES, WIDTH, generate_world, stale_map


def test_same_seed_same_world_other_seed_other_world() -> None:
    a, b = generate_world(3, 5), generate_world(3, 5)
    assert np.array_equal(a.grid.data, b.grid.data) and a.ref_length == b.ref_length
    assert not np.array_equal(a.grid.data, generate_world(4, 5).grid.data)


def test_world_layout_follows_the_published_method() -> None:
    w = generate_world(0, 1)
    assert w.lattice.shape == (CELLS, CELLS) and LATTICE * CELLS == pytest.approx(4.5)
    occ = w.grid.data >= 65
    # walled corridor 4.5 m wide (walls of 0.1 m above and below)
    assert occ.shape[0] * RES == pytest.approx(WIDTH + 0.2)
    assert occ[0].all() and occ[-1].all()
    # each lattice cell is a 0.15 m square block of 3 x 3 grid cells
    k = int(round(LATTICE / RES))
    x0 = int(round(1.5 / RES))
    ix, iy = np.argwhere(w.lattice)[0]
    block = occ[2 + iy * k : 2 + (iy + 1) * k, x0 + ix * k : x0 + (ix + 1) * k]
    assert block.all()
    # start before the field, goal beyond it
    assert w.start.x < 1.5 and w.goal[0] > 1.5 + 4.5


@pytest.mark.parametrize("index", range(6))
def test_a_collision_free_path_exists_for_the_footprint(index: int) -> None:
    w = generate_world(7, index)
    occ = w.grid.data >= 65
    free = ndimage.distance_transform_edt(~occ) * RES > 0.105 + 0.1
    labels, _ = ndimage.label(free, structure=np.ones((3, 3)))
    s = labels[int(w.start.y / RES), int(w.start.x / RES)]
    g = labels[int(w.goal[1] / RES), int(w.goal[0] / RES)]
    assert s > 0 and s == g
    assert w.ref_length >= w.goal[0] - w.start.x - 1e-9
    assert set(w.metrics) >= {"mean_clearance", "dispersion", "fill", "tortuosity"}


def test_stale_map_misses_obstacles() -> None:
    w = generate_world(0, 2)
    stale = stale_map(w, seed=0, drop=1.0)
    occ, old = w.grid.data >= 65, stale.data >= 65
    assert (old <= occ).all() and old.sum() < occ.sum()


def test_barn_metric() -> None:
    assert barn_metric(False, 10.0, 4.0) == 0.0
    assert barn_metric(True, 1.0, 4.0) == pytest.approx(0.5)  # clipped at 2 OT
    assert barn_metric(True, 16.0, 4.0) == pytest.approx(0.25)
    assert barn_metric(True, 100.0, 4.0) == pytest.approx(1 / 8)


def test_cases_cover_suites_modes_speeds_and_fixes() -> None:
    cases = make_cases(
        ["barn", "dynamic"],
        modes=["known", "stale"],
        speeds=[0.5, 2.0],
        fixes=[True, False],
        worlds=3,
        seed=0,
        dynamic_seeds=2,
    )
    barn = [c for c in cases if c.suite == "barn"]
    assert len(barn) == 2 * 2 * 2 * 3  # modes x speeds x fixes x worlds
    dyn = [c for c in cases if c.suite == "dynamic"]
    assert {c.mode for c in dyn} == {"known"}  # stale applies to barn only
    assert len(dyn) == 2 * 2 * 4 * 2
    with pytest.raises(ValueError, match="unknown suite"):
        make_cases(["nope"], modes=["known"], speeds=[1.0], fixes=[True], worlds=1, seed=0)


def test_runs_rows_and_outputs(tmp_path: Path) -> None:
    cases = [
        NavCase("barn", "known", 1.0, True, 0),
        NavCase("barn", "known", 1.0, False, 0),
        NavCase("barn", "mapless", 1.0, True, 0),
    ]
    runs = execute(cases, workers=1)
    assert [r["fixes"] for r in runs] == [True, False, True]
    for r in runs:
        assert r["metric"] == barn_metric(r["success"], r["time"], r["ot"])
        assert r["ot"] == pytest.approx(generate_world(0, 0).ref_length / 2.0)
    rows = summarize(runs)
    keys = {"suite", "mode", "max_speed", "worlds", "success", "collision", "timeout"}
    assert keys | {"mean_time", "metric"} <= set(rows[0])
    assert [r["worlds"] for r in rows] == [1, 1, 1]
    for r in rows:
        assert math.isclose(r["success"] + r["collision"] + r["timeout"], 1.0)
    files = write_outputs(tmp_path, rows, runs, ["a note"])
    data = json.loads(files["nav.json"].read_text())
    assert data["rows"][0]["suite"] == "barn" and len(data["runs"]) == 3
    assert files["nav.png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| suite |" in format_markdown(rows)


def test_a_fast_robot_needs_the_fixes_in_clutter() -> None:
    """At 2 m/s in a cluttered world the unregulated APF drives into an obstacle; with
    regulation and prediction it gets through."""
    off = run_case(NavCase("barn", "known", 2.0, False, 0))
    on = run_case(NavCase("barn", "known", 2.0, True, 0))
    assert off["status"] == "collision"
    assert on["status"] == "reached" and on["metric"] > 0.1


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--speeds", "fast"], "--speeds"),
        (["--speeds", "3.0"], "outside"),
        (["--fixes", "maybe"], "--fixes"),
        (["--suite", "nope"], "unknown suite"),
        (["--modes", "guess"], "unknown mode"),
        (["--worlds", "0"], "--worlds"),
    ],
)
def test_bench_nav_bad_options_are_one_line_errors(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    from planner.cli.main import main

    assert main(["bench", "nav", *argv]) != 0
    err = capsys.readouterr().err.strip()
    assert message in err and "Traceback" not in err and len(err.splitlines()) == 1


def test_bench_nav_command_writes_its_outputs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from planner.cli.main import main

    out = tmp_path / "nav"
    argv = ["bench", "nav", "--worlds", "2", "--modes", "known", "--speeds", "1.0"]
    assert main([*argv, "--fixes", "on", "--workers", "1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "barn" in text and "metric" in text
    assert {p.name for p in out.iterdir()} == {"nav.json", "nav.md", "nav.png"}


def test_cpu_summary_splits_reached_and_not_reached_runs() -> None:
    from planner.tuning.navbench import cpu_summary

    runs = [
        {"success": True, "cpu_time": 0.5, "steps": 500},
        {"success": True, "cpu_time": 0.3, "steps": 300},
        {"success": False, "cpu_time": 2.0, "steps": 2000},
    ]
    line = cpu_summary(runs, wall=2.8)
    assert "run CPU 2.8 s (1.00 cores busy)" in line
    assert "reached 0.40 s (2), not reached 2.00 s (1)" in line
    assert "2800 steps, 1000 steps per CPU second" in line


def test_auto_batch_keeps_many_tasks_per_worker() -> None:
    from planner.tuning.navbench import auto_batch

    assert auto_batch(300, 2) == 5  # 60 tasks for 2 workers
    assert auto_batch(3000, 2) == 10  # at most 10 runs per task
    assert auto_batch(7, 4) == 1
    assert auto_batch(0, 2) == 1

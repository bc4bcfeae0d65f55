"""``bench tune --nav``'s BARN suite export: known and mapless scenarios of a training seed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planner.sim.scenario import load_scenario
from planner.tuning.bench_tune import bench_tune_nav, export_barn_suite
from planner.tuning.tune_spec import TuneError
from planner.world.barn import generate_world


@pytest.mark.parametrize("mapless", [False, True])
def test_exported_worlds_run_as_bench_nav_runs_them(tmp_path: Path, mapless: bool) -> None:
    (path,) = export_barn_suite(tmp_path, suite_seed=1, indices=[2], mapless=mapless)
    sc = load_scenario(path)
    w = generate_world(1, 2)
    assert sc.name == w.name == "barn_1_2"
    sim = sc.make_simulator()
    np.testing.assert_array_equal(sim.world_map.data >= 65, w.grid.data >= 65)
    assert sim.mapless == mapless
    assert sim.params.obstacle_layer.use_obstacle_layer == mapless
    if mapless:  # the robot's map is all free: only the laser tells
        assert not (sim.grid.data >= 65).any()
    else:
        np.testing.assert_array_equal(sim.grid.data, w.grid.data)


def test_an_unknown_mode_is_a_one_line_error(tmp_path: Path) -> None:
    with pytest.raises(TuneError, match="mode must be known or mapless"):
        bench_tune_nav(out_dir=tmp_path, mode="stale", tuning_worlds=1, held_out_worlds=1)


def test_an_unknown_objective_is_a_one_line_error(tmp_path: Path) -> None:
    with pytest.raises(TuneError, match="objective must be lexicographic or barn"):
        bench_tune_nav(out_dir=tmp_path, objective="fast", tuning_worlds=1, held_out_worlds=1)


@pytest.mark.slow
def test_the_barn_objective_scores_what_bench_nav_reports(tmp_path: Path) -> None:
    """Two trials on one training world, one held out: the defaults' held-out score is
    the BARN metric ``bench nav`` gives that world with the same settings."""
    from planner.tuning.navbench import make_cases, run_case

    r = bench_tune_nav(
        out_dir=tmp_path,
        workers=1,
        trials=2,
        tuning_worlds=1,
        held_out_worlds=1,
        max_speed=2.0,
        mode="known",
        objective="barn",
    )
    assert "BARN metric" in r["objective"]
    held = r["held_out_defaults"]
    assert held["runs"] == 1
    (case,) = [
        c
        for c in make_cases(
            ["barn"], modes=["known"], speeds=[2.0], fixes=[True], worlds=2, seed=1
        )  # fmt: skip
        if c.index == 1
    ]
    got = run_case(case)
    assert got["success"] and held["success_rate"] == 1.0
    assert held["score"] == pytest.approx(got["metric"], rel=1e-9)


def test_a_params_file_goes_under_the_bench_values(tmp_path: Path) -> None:
    from planner.config.yaml_io import overrides_from_file
    from planner.tuning.navbench import bench_params, make_cases

    f = tmp_path / "p.yaml"
    f.write_text("apf_local:\n  rho0: 0.3\n  max_speed: 0.2\n")
    ov = sorted(overrides_from_file(str(f)).items())
    cases = make_cases(
        ["barn"], modes=["mapless"], speeds=[2.0], fixes=[False], worlds=2, seed=0, overrides=ov
    )
    assert all(c.overrides == tuple(ov) for c in cases)
    p = bench_params(2.0, False, mode="mapless", overrides=cases[0].overrides)
    assert p.local_planner.rho0 == 0.3  # the file's
    assert p.local_planner.max_speed == 2.0  # the bench's speed cap wins
    assert not p.local_planner.use_collision_detection  # fixes off still off
    assert p.obstacle_layer.use_obstacle_layer  # mapless keeps what it saw


@pytest.mark.slow
@pytest.mark.parametrize(("name", "speed"), [("barn_mapless_2ms", 2.0), ("barn_mapless_1ms", 1.0)])
def test_a_shipped_speed_file_drives_faster_than_the_defaults(name: str, speed: float) -> None:
    """maps/params/barn_mapless_{2,1}ms.yaml at their speed caps, on training-suite worlds
    they were neither tuned nor held out on (seed 1, worlds 40, 42, 43; tuned on 0-19, held
    out 20-39): every run reaches the goal without a collision, with a clearly better BARN
    metric than the defaults."""
    from planner.config.yaml_io import overrides_from_file
    from planner.tuning.navbench import NavCase, run_case

    path = Path(__file__).resolve().parents[2] / "maps" / "params" / f"{name}.yaml"
    ov = tuple(sorted(overrides_from_file(str(path)).items()))
    assert all(k.startswith("apf_local.") for k, _ in ov)  # controller only, no robot limits

    def runs(o: tuple[tuple[str, Any], ...]) -> list[dict[str, Any]]:
        return [
            run_case(NavCase("barn", "mapless", speed, True, i, suite_seed=1, overrides=o))
            for i in (40, 42, 43)
        ]

    tuned, defaults = runs(ov), runs(())
    assert all(r["status"] == "reached" for r in tuned)
    m_tuned = float(np.mean([float(r["metric"]) for r in tuned]))
    m_def = float(np.mean([float(r["metric"]) for r in defaults]))
    assert m_tuned > 1.5 * m_def

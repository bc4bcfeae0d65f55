"""``bench tune --nav``'s BARN suite export: known and mapless scenarios of a training seed."""

from __future__ import annotations

from pathlib import Path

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

"""Robot presets: burger is the defaults, jackal carries Clearpath's values and its laser;
selectable in scenarios (``robot:``) and on the command line (``--robot``)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from planner.config.params import Params, with_values
from planner.config.robot_presets import (
    ROBOT_PRESETS,
    apply_robot_preset,
    matching_robot_preset,
    robot_preset,
)
from planner.config.sensor_presets import SENSOR_PRESETS
from planner.errors import ParameterError, ScenarioError
from planner.navigation.setup import robot_footprint
from planner.sim.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[2]


def test_burger_is_the_defaults() -> None:
    assert apply_robot_preset(Params(), "burger") == Params()
    assert matching_robot_preset(Params()) == "burger"


def test_jackal_has_clearpaths_footprint_limits_and_laser() -> None:
    p = apply_robot_preset(Params(), "jackal")
    fp = robot_footprint(p)
    assert fp.is_polygon and fp.padding == 0.1
    assert fp.body_inscribed_radius == pytest.approx(0.165)
    assert fp.body_circumscribed_radius == pytest.approx(math.hypot(0.21, 0.165))
    assert fp.inscribed_radius == pytest.approx(0.265)  # padded by 0.1 in x and y
    r = p.robot
    assert (r.max_vel_x, r.min_vel_x, r.max_vel_theta) == (2.0, -2.0, 4.0)
    assert (r.acc_lim_x, r.decel_lim_x, r.acc_lim_theta) == (20.0, 20.0, 25.0)
    assert p.local_planner.max_speed == 0.5
    assert p.laser.num_beams == 1081 and p.laser.range_max == 30.0  # the UST-10
    assert p.laser.laser_offset_x == pytest.approx(0.12)
    assert matching_robot_preset(p) == "jackal"
    assert matching_robot_preset(with_values(p, {"apf_local.max_speed": 0.4})) is None
    # applying burger over jackal restores every default
    assert apply_robot_preset(p, "burger") == Params()


def test_every_preset_names_a_sensor_preset_and_validates() -> None:
    for name, preset in ROBOT_PRESETS.items():
        assert preset.sensor in SENSOR_PRESETS, name
        apply_robot_preset(Params(), name)


def test_unknown_preset_is_one_line_with_a_suggestion() -> None:
    with pytest.raises(
        ParameterError, match=r"unknown robot preset 'jackl' \(did you mean 'jackal'"
    ):
        robot_preset("jackl")
    with pytest.raises(ParameterError, match="unknown robot preset"):
        robot_preset(3)  # type: ignore[arg-type]


def _scenario(**extra: object) -> dict[str, object]:
    return {
        "name": "t",
        "map": str(ROOT / "maps" / "house.yaml"),
        "start": [-3.8, -0.4, 0.0],
        "goal": [3.3, -1.8],
        **extra,
    }


def test_a_scenario_selects_a_robot_and_its_blocks_override_it() -> None:
    sc = parse_scenario(_scenario(robot="jackal"), source="s.yaml", base_dir=ROOT)
    assert sc.params == apply_robot_preset(Params(), "jackal")
    sc = parse_scenario(
        _scenario(robot="jackal", sensor="lds_01", params={"apf_local": {"max_speed": 0.3}}),
        source="s.yaml",
        base_dir=ROOT,
    )
    assert sc.params.local_planner.max_speed == 0.3
    assert sc.params.laser.num_beams == 360  # sensor: wins over the robot's laser
    assert robot_footprint(sc.params).is_polygon
    with pytest.raises(ScenarioError, match=r"s.yaml: key 'robot': unknown robot preset 'r2d2'"):
        parse_scenario(_scenario(robot="r2d2"), source="s.yaml", base_dir=ROOT)


def test_the_cli_takes_a_robot(tmp_path: Path) -> None:
    out = tmp_path / "m.json"
    run = subprocess.run(
        [sys.executable, "-m", "planner.cli.main", "run", str(ROOT / "maps/scenarios/house.yaml")]
        + ["--robot", "jackal", "--json", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert "reached" in run.stdout
    metrics = yaml.safe_load(out.read_text())
    assert metrics["runs"][0]["collisions"] == 0
    bad = subprocess.run(
        [sys.executable, "-m", "planner.cli.main", "run", str(ROOT / "maps/scenarios/house.yaml")]
        + ["--robot", "nope"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines() == [
        "error: unknown robot preset 'nope' (known: burger, jackal)"
    ]

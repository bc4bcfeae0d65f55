"""Tests for planner.sim.scenario: loading, errors naming the key, saving, bare maps."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from planner.config.params import Params, with_values
from planner.errors import ScenarioError
from planner.navigation.setup import build_costmap, planner_options
from planner.planning.astar import GlobalPlanner
from planner.sim.scenario import load_scenario, parse_scenario, save_scenario, scenario_for_map
from planner.types import Pose2D
from planner.world.obstacles import DynamicObstacleSpec

ROOT = Path(__file__).resolve().parents[2]
MAPS = ROOT / "maps"
SCENARIOS = sorted((MAPS / "scenarios").glob("*.yaml"))
HOUSE = MAPS / "house.yaml"


def write(tmp: Path, data: dict[str, Any] | str, name: str = "sc.yaml") -> Path:
    p = tmp / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data), encoding="utf-8")
    return p


def base(**kw: Any) -> dict[str, Any]:
    d: dict[str, Any] = {"map": str(HOUSE), "start": [-3.8, -0.4, 0.0], "goal": [3.3, -1.8]}
    d.update(kw)
    return {k: v for k, v in d.items() if v is not None}


def error_of(tmp: Path, data: dict[str, Any] | str) -> str:
    path = write(tmp, data)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    msg = str(err.value)
    assert msg.startswith(str(path)), msg
    assert "\n" not in msg
    return msg


# ----------------------------------------------------------------------------------- loading


def test_there_are_bundled_scenarios() -> None:
    names = {p.stem for p in SCENARIOS}
    assert {"house", "corridor", "u_trap", "wall_goal", "dynamic_corridor"} <= names


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_bundled_scenario_loads(path: Path) -> None:
    sc = load_scenario(path)
    assert sc.name == path.stem
    assert sc.path == path.resolve()
    assert sc.map_path.is_file() and sc.map_path.parent == MAPS
    assert sc.description
    geo = sc.map.grid.geometry
    assert geo.contains_world((sc.start.x, sc.start.y))
    assert geo.contains_world(sc.goal[:2])
    assert sc.params.simulation.time_limit > 0
    sim = sc.make_simulator()
    sim.run(max_steps=3)
    assert sim.status == "running", sim.message


def test_house_values() -> None:
    sc = load_scenario(MAPS / "scenarios" / "house.yaml")
    assert sc.start == Pose2D(-3.8, -0.4, 0.0)
    assert sc.goal == (3.3, -1.8)
    assert sc.params.simulation.seed == 0
    assert sc.params.simulation.time_limit == 90.0
    assert sc.obstacles == ()


def test_dynamic_obstacles_are_loaded() -> None:
    sc = load_scenario(MAPS / "scenarios" / "dynamic_corridor.yaml")
    assert len(sc.obstacles) == 2
    o = sc.obstacles[0]
    assert o.radius == 0.25 and o.speed == 0.2 and o.loop is False
    assert o.waypoints == ((5.0, 0.55), (5.0, 2.65))


def test_map_path_is_relative_to_the_scenario_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    sub = tmp_path / "deep" / "er"
    sub.mkdir(parents=True)
    rel = os.path.relpath(HOUSE, sub)
    assert not Path(rel).is_absolute()
    p = write(sub, base(map=rel))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    sc = load_scenario(p)
    assert sc.map_path == HOUSE.resolve()
    # and the same text in a deeper folder does not find the map
    other = tmp_path / "a" / "b" / "c" / "d"
    other.mkdir(parents=True)
    with pytest.raises(ScenarioError, match="key 'map'"):
        load_scenario(write(other, base(map=rel)))


def test_overrides_seed_and_time_limit() -> None:
    sc = parse_scenario(
        base(
            params={"apf_local": {"att_gain": 2.5}, "inflation_layer": {"inflation_radius": 0.6}},
            seed=12,
            time_limit=33,
            name="mine",
        ),
        source="mem.yaml",
        base_dir=ROOT,
    )
    assert sc.name == "mine"
    assert sc.params.local_planner.att_gain == 2.5
    assert sc.params.costmap.inflation_radius == 0.6
    assert sc.params.simulation.seed == 12
    assert sc.params.simulation.time_limit == 33.0
    assert sc.start.theta == 0.0


def test_the_simulation_block() -> None:
    sc = parse_scenario(
        base(
            simulation={"seed": 12, "time_limit": 33, "noise_std": 0.0, "num_beams": 90},
            params={"apf_local": {"att_gain": 2.5}},
        ),
        source="mem.yaml",
        base_dir=ROOT,
    )
    assert sc.params.simulation.seed == 12
    assert sc.params.simulation.time_limit == 33.0
    assert sc.params.laser.noise_std == 0.0 and sc.params.laser.num_beams == 90
    assert sc.params.local_planner.att_gain == 2.5


@pytest.mark.parametrize(
    "old",
    [
        {"seed": 12, "time_limit": 33},  # old top-level keys
        {"params": {"sim_robot": {"seed": 12, "time_limit": 33}}},  # old node name
        {"params": {"simulation": {"seed": 12, "time_limit": 33}}},
        {"seed": 12, "params": {"sim_robot": {"time_limit": 33}}},
        {"seed": 12, "simulation": {"seed": 12, "time_limit": 33}},  # equal values agree
    ],
)
def test_old_seed_and_time_limit_forms_are_aliases(old: dict[str, Any]) -> None:
    new = parse_scenario(
        base(simulation={"seed": 12, "time_limit": 33}), source="new.yaml", base_dir=ROOT
    )
    sc = parse_scenario(base(**old), source="old.yaml", base_dir=ROOT)
    assert sc.params == new.params
    assert sc.params.simulation.seed == 12 and sc.params.simulation.time_limit == 33.0


@pytest.mark.parametrize(
    ("data", "key", "words"),
    [
        ({"seed": 1, "simulation": {"seed": 2}}, "seed", "2 under 'simulation' and 1 under 'seed'"),
        ({"simulation": {"seed": 2}, "seed": 1}, "seed", "simulation.seed is given twice"),
        (
            {"params": {"sim_robot": {"seed": 1}}, "simulation": {"seed": 2}},
            "simulation",
            "1 under 'params' and 2 under 'simulation'",
        ),
        (
            {"time_limit": 30, "params": {"simulation": {"time_limit": 40}}},
            "time_limit",
            "simulation.time_limit is given twice with different values",
        ),
        (
            {"params": {"sim_robot": {"seed": 1}, "simulation": {"seed": 2}}},
            "params",
            "simulation.seed is given twice",
        ),
    ],
)
def test_two_values_for_one_setting_are_an_error(
    tmp_path: Path, data: dict[str, Any], key: str, words: str
) -> None:
    msg = error_of(tmp_path, base(**data))
    assert f"key '{key}'" in msg and "given twice" in msg and words in msg


def test_dt_in_an_old_scenario_is_the_control_rate() -> None:
    sc = parse_scenario(base(params={"sim_robot": {"dt": 0.1}}), source="m", base_dir=ROOT)
    assert sc.params.local_planner.controller_frequency == 10.0
    sc = parse_scenario(base(simulation={"dt": 0.025}), source="m", base_dir=ROOT)
    assert sc.params.local_planner.controller_frequency == 40.0


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_bundled_scenarios_use_the_new_form(path: Path) -> None:
    data = yaml.safe_load(path.read_text())
    assert "seed" not in data and "time_limit" not in data
    # seed and time_limit always; other simulation settings only where a scenario needs them
    assert {"seed", "time_limit"} <= set(data["simulation"])
    assert "sim_robot" not in data.get("params", {}) and "simulation" not in data.get("params", {})
    # and saving one reproduces that form
    saved = load_scenario(path).to_dict(relative_to=path.parent)
    assert saved["simulation"] == data["simulation"]
    assert {k: v for k, v in saved.items() if k not in ("start", "goal")} == {
        k: v for k, v in data.items() if k not in ("start", "goal")
    }


def test_start_without_yaw_and_goal_with_yaw() -> None:
    sc = parse_scenario(base(start=[-3.8, -0.4], goal=[3.3, -1.8, 1.57]), source="m", base_dir=ROOT)
    assert sc.start == Pose2D(-3.8, -0.4, 0.0)
    assert sc.goal == (3.3, -1.8, 1.57)


def test_ros2_layout_params_work_too() -> None:
    sc = parse_scenario(
        base(params={"apf_local": {"ros__parameters": {"rep_gain": 4.0}}}),
        source="m",
        base_dir=ROOT,
    )
    assert sc.params.local_planner.rep_gain == 4.0


# ------------------------------------------------------------------------------------ errors


@pytest.mark.parametrize("key", ["map", "start", "goal"])
def test_missing_required_key(tmp_path: Path, key: str) -> None:
    msg = error_of(tmp_path, base(**{key: None}))
    assert f"key '{key}'" in msg and "missing" in msg


@pytest.mark.parametrize(
    ("bad", "suggestion"),
    [("gaol", "goal"), ("strat", "start"), ("time_limt", "time_limit"), ("paramz", "params")],
)
def test_unknown_key_with_suggestion(tmp_path: Path, bad: str, suggestion: str) -> None:
    msg = error_of(tmp_path, {**base(), bad: 1})
    assert f"key '{bad}'" in msg and "unknown key" in msg
    assert f"did you mean '{suggestion}'" in msg


def test_unknown_key_without_a_close_match_lists_the_keys(tmp_path: Path) -> None:
    msg = error_of(tmp_path, {**base(), "zzzz": 1})
    assert "did you mean" not in msg
    assert "known keys" in msg and "dynamic_obstacles" in msg


@pytest.mark.parametrize(
    ("key", "value"),
    [("start", [50.0, 0.0]), ("start", [-3.8, -40.0, 0.0]), ("goal", [-6.0, 0.0])],
)
def test_pose_outside_the_map(tmp_path: Path, key: str, value: list[float]) -> None:
    msg = error_of(tmp_path, base(**{key: value}))
    assert f"key '{key}'" in msg and "outside the map" in msg and "house.yaml" in msg


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("goal", 3),
        ("goal", "3.3, -1.8"),
        ("goal", [1.0]),
        ("goal", [1.0, 2.0, 3.0, 4.0]),
        ("goal", [1.0, "a"]),
        ("goal", [1.0, True]),
        ("goal", [1.0, float("nan")]),
        ("start", {"x": 1.0, "y": 2.0}),
        ("start", [".inf", 0.0]),
    ],
)
def test_bad_pose_values(tmp_path: Path, key: str, value: object) -> None:
    msg = error_of(tmp_path, base(**{key: value}))
    assert f"key '{key}'" in msg and "expected" in msg


def test_bad_params_key_names_params_and_suggests(tmp_path: Path) -> None:
    msg = error_of(tmp_path, base(params={"apf_local": {"att_gian": 2.0}}))
    assert "key 'params'" in msg and "did you mean 'apf_local.att_gain'" in msg
    msg = error_of(tmp_path, base(params={"apf_locl": {"att_gain": 2.0}}))
    assert "key 'params'" in msg and "did you mean 'apf_local'" in msg


def test_bad_params_value(tmp_path: Path) -> None:
    msg = error_of(tmp_path, base(params={"apf_local": {"att_gain": -1.0}}))
    assert "key 'params'" in msg and "apf_local.att_gain" in msg and "minimum" in msg


@pytest.mark.parametrize(
    ("obstacle", "key", "words"),
    [
        ({"radius": -0.2, "waypoints": [[0, 0]], "speed": 0.1}, "dynamic_obstacles[0]", "radius"),
        ({"radius": 0.2, "waypoints": [[0, 0]], "speed": -1}, "dynamic_obstacles[0]", "speed"),
        ({"radius": 0.2, "waypoints": [], "speed": 0.1}, "dynamic_obstacles[0].waypoints", ""),
        ({"radius": 0.2, "waypoints": [[0, 0, 0]]}, "dynamic_obstacles[0].waypoints", ""),
        ({"radius": 0.2, "waypoints": [[0, 0]], "colour": 1}, "dynamic_obstacles[0]", "colour"),
        ("not a mapping", "dynamic_obstacles[0]", "mapping"),
    ],
)
def test_bad_obstacle(tmp_path: Path, obstacle: object, key: str, words: str) -> None:
    msg = error_of(tmp_path, base(dynamic_obstacles=[obstacle]))
    assert f"key '{key}'" in msg and words in msg


def test_obstacles_not_a_list(tmp_path: Path) -> None:
    msg = error_of(tmp_path, base(dynamic_obstacles={"radius": 0.2}))
    assert "key 'dynamic_obstacles'" in msg


@pytest.mark.parametrize(
    ("key", "value"), [("seed", -1), ("seed", 1.5), ("seed", True), ("time_limit", 0)]
)
def test_bad_seed_or_time_limit(tmp_path: Path, key: str, value: object) -> None:
    msg = error_of(tmp_path, base(**{key: value}))
    assert f"key '{key}'" in msg


def test_time_limit_above_its_maximum(tmp_path: Path) -> None:
    msg = error_of(tmp_path, base(time_limit=1e6))
    assert "key 'time_limit'" in msg and "maximum" in msg
    msg = error_of(tmp_path, base(simulation={"time_limit": 1e6}))
    assert "key 'simulation'" in msg and "simulation.time_limit" in msg and "maximum" in msg


@pytest.mark.parametrize(
    ("value", "words"),
    [
        ({"seed": -1}, "simulation.seed"),
        ({"seed": 1.5}, "simulation.seed"),
        ({"seed": True}, "simulation.seed"),
        ({"time_limit": 0}, "simulation.time_limit"),
        ({"sed": 1}, "did you mean 'simulation.seed'"),
        ({"att_gain": 2.0}, "did you mean 'apf_local.att_gain'"),  # a robot parameter
        ([1, 2], "mapping"),
        ("seed: 1", "mapping"),
    ],
)
def test_bad_simulation_block(tmp_path: Path, value: object, words: str) -> None:
    msg = error_of(tmp_path, base(simulation=value))
    assert "key 'simulation'" in msg and words in msg


@pytest.mark.parametrize("text", ["map: [1, 2\n", "map: a\n  start: b: c\n", "\tmap: x\n"])
def test_invalid_yaml(tmp_path: Path, text: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert "not valid YAML" in str(err.value)
    assert err.value.__cause__ is None and err.value.__suppress_context__


@pytest.mark.parametrize("text", ["- 1\n- 2\n", "just text\n", ""])
def test_not_a_mapping(tmp_path: Path, text: str) -> None:
    msg = error_of(tmp_path, text)
    assert "must be a mapping" in msg


def test_missing_map_file(tmp_path: Path) -> None:
    msg = error_of(tmp_path, base(map="no_such_map.yaml"))
    assert "key 'map'" in msg and "no_such_map.yaml" in msg


def test_map_not_a_string(tmp_path: Path) -> None:
    msg = error_of(tmp_path, base(map=3))
    assert "key 'map'" in msg


def test_missing_scenario_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="scenario file not found"):
        load_scenario(tmp_path / "absent.yaml")


# ------------------------------------------------------------------------------------ saving


def test_save_round_trip(tmp_path: Path) -> None:
    sc = load_scenario(MAPS / "scenarios" / "dynamic_corridor.yaml")
    params = with_values(
        sc.params,
        {
            "local_planner.att_gain": 2.0,
            "costmap.cost_scaling_factor": 3.0,
            "simulation.seed": 5,
            "simulation.time_limit": 44.0,
            "laser.num_beams": 180,
        },
    )
    extra = DynamicObstacleSpec(0.3, ((2.0, 1.0), (3.0, 1.0), (3.0, 2.0)), speed=0.1, loop=True)
    sc = sc.with_changes(
        params=params,
        start=Pose2D(1.2, 1.5, 0.25),
        goal=(10.5, 1.7, -0.5),
        obstacles=(*sc.obstacles, extra),
        name="copy",
    )
    out = tmp_path / "sub" / "copy.yaml"
    out.parent.mkdir()
    assert save_scenario(sc, out) == out.resolve()
    back = load_scenario(out)
    assert back.name == "copy"
    assert back.description == sc.description
    assert back.start == sc.start
    assert back.goal == sc.goal
    assert back.params == sc.params
    assert back.obstacles == sc.obstacles
    assert back.map_path == sc.map_path
    # the map reference is relative to the saved file, and only changed params are written
    data = yaml.safe_load(out.read_text())
    assert not Path(data["map"]).is_absolute()
    assert data["simulation"] == {"seed": 5, "time_limit": 44.0, "num_beams": 180}
    assert "seed" not in data and "time_limit" not in data  # one seed key
    assert data["params"] == {
        "apf_local": {"att_gain": 2.0},
        "inflation_layer": {"cost_scaling_factor": 3.0},
    }
    assert list(data) == ["name", "description", "map", "start", "goal", "simulation"] + [
        "params",
        "dynamic_obstacles",
    ]
    # saving again gives the same text
    out2 = tmp_path / "sub" / "copy2.yaml"
    save_scenario(back, out2)
    assert out2.read_text() == out.read_text()


def test_save_defaults_writes_no_params(tmp_path: Path) -> None:
    sc = load_scenario(MAPS / "scenarios" / "house.yaml")
    out = save_scenario(sc, tmp_path / "h.yaml")
    data = yaml.safe_load(out.read_text())
    assert "params" not in data and "dynamic_obstacles" not in data
    assert data["simulation"] == {"seed": 0, "time_limit": 90.0}
    back = load_scenario(out)
    assert back.params == sc.params == Params(simulation=sc.params.simulation)


def test_save_leaves_no_temp_files(tmp_path: Path) -> None:
    sc = load_scenario(MAPS / "scenarios" / "house.yaml")
    target = tmp_path / "house_copy.yaml"
    save_scenario(sc, target)
    save_scenario(sc, target)  # overwrite
    assert sorted(p.name for p in tmp_path.iterdir()) == ["house_copy.yaml"]


def test_failed_save_keeps_the_original(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sc = load_scenario(MAPS / "scenarios" / "house.yaml")
    target = tmp_path / "keep.yaml"
    target.write_text("original contents\n")

    def fail(src: object, dst: object) -> None:
        raise OSError("disk on fire")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk on fire"):
        save_scenario(sc.with_changes(name="new"), target)
    assert target.read_text() == "original contents\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.yaml"]


def test_to_yaml_is_loadable(tmp_path: Path) -> None:
    sc = load_scenario(MAPS / "scenarios" / "u_trap.yaml")
    text = sc.to_yaml(relative_to=tmp_path)
    p = write(tmp_path, text)
    back = load_scenario(p)
    assert back.start == sc.start and back.goal == sc.goal and back.params == sc.params
    d = sc.to_dict(relative_to=MAPS / "scenarios")
    assert d["map"] == os.path.join("..", "u_trap.yaml")
    assert d["start"] == [1.2, 3.0, 0.0] and d["goal"] == [6.6, 3.0]


# ------------------------------------------------------------------------- maps without one


@pytest.mark.parametrize(
    "name",
    ["house.yaml", "corridor.yaml", "u_trap.yaml", "wall_goal.yaml", "dynamic_corridor.yaml"],
)
def test_scenario_for_map_picks_free_start_and_goal(name: str) -> None:
    sc = scenario_for_map(MAPS / name)
    p = Params()
    cm = build_costmap(sc.map.grid, p)
    geo = sc.map.grid.geometry
    for xy in ((sc.start.x, sc.start.y), sc.goal[:2]):
        assert geo.contains_world(xy)
        ix, iy = (int(v) for v in geo.world_to_grid(np.asarray(xy)))
        assert cm.cost[iy, ix] < 253, (name, xy)
        assert sc.map.grid.data[iy, ix] == 0
    # far apart and connected
    assert np.hypot(sc.goal[0] - sc.start.x, sc.goal[1] - sc.start.y) > 2.0
    plan = GlobalPlanner(cm, planner_options(p)).create_plan(sc.start, sc.goal)
    assert plan.length > 2.0
    # deterministic
    again = scenario_for_map(MAPS / name)
    assert again.start == sc.start and again.goal == sc.goal
    assert sc.name == Path(name).stem and sc.obstacles == ()


def test_scenario_for_missing_map() -> None:
    with pytest.raises(ScenarioError):
        scenario_for_map(MAPS / "nope.yaml")


# ------------------------------------------------------------------------- the CLI's names


def test_run_with_canonical_and_bare_set_names_is_the_same_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``hybrid-planner run maps/scenarios/u_trap.yaml --set apf_local.att_gain=2`` and
    ``--set att_gain=2`` (and the old ``local_planner.att_gain=2``) run the same."""
    from planner.cli.main import main

    monkeypatch.chdir(ROOT)
    runs = []
    for name in ("apf_local.att_gain", "att_gain", "local_planner.att_gain"):
        js = tmp_path / f"{name}.json"
        assert main(
            ["run", "maps/scenarios/u_trap.yaml", "--set", f"{name}=2", "--json", str(js)]
        ) in (0, 1)
        runs.append(json.loads(js.read_text()))
    assert runs[0] == runs[1] == runs[2]
    assert runs[0]["status"] == "reached"
    default = tmp_path / "default.json"
    assert main(["run", "maps/scenarios/u_trap.yaml", "--json", str(default)]) in (0, 1)
    assert json.loads(default.read_text()) != runs[0]  # the value did change the run

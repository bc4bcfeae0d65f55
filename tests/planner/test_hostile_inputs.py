"""Hostile inputs (issue 16): alias bombs, deep nesting, duplicate keys, devices, extreme numbers,
files of the wrong kind. Every one is refused with one short line naming the problem, fast."""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from planner.config.params import Params, from_yaml, validation_errors, with_value
from planner.errors import MapLoadError, ParameterError, ScenarioError
from planner.fileio import load_yaml, read_bytes_limited, short_repr
from planner.sim.scenario import load_scenario, load_target
from planner.world.maps import load_map_bytes, load_map_yaml, load_movingai_map

REPO = Path(__file__).resolve().parents[2]
MAPS = REPO / "maps"

#: 342 bytes, 9^9 = 387 million strings once expanded.
BOMB = "\n".join(
    ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    + [
        f"{n}: &{n} [{', '.join(['*' + p] * 9)}]"
        for p, n in zip("abcdefgh", "bcdefghi", strict=True)
    ]
)


class Refused(Exception):
    pass


def one_line(msg: str, limit: int = 400) -> str:
    assert "\n" not in msg and len(msg) < limit, msg
    return msg


@pytest.fixture
def house(tmp_path: Path) -> Path:
    """A copy of the u_trap map in tmp_path (m.yaml + its image) and a scenario s.yaml."""
    doc = yaml.safe_load((MAPS / "u_trap.yaml").read_text())
    shutil.copy(MAPS / doc["image"], tmp_path / doc["image"])
    shutil.copy(MAPS / "u_trap.yaml", tmp_path / "m.yaml")
    return tmp_path


SCEN = "map: m.yaml\nstart: [1.2, 3.0, 0.0]\ngoal: [6.6, 3.0]\n"


def scen_error(folder: Path, text: str) -> str:
    (folder / "s.yaml").write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(folder / "s.yaml")
    return one_line(str(info.value))


# ---------------------------------------------------------------------------------------------
# the one loader


def test_alias_bomb_is_refused_fast_everywhere(house: Path) -> None:
    t0 = time.perf_counter()
    with pytest.raises(Refused, match="billion laughs"):
        load_yaml(BOMB, source="b.yaml", error=Refused)
    # a map, a scenario, a parameter file: every value that shows up in a message
    (house / "bomb.yaml").write_text(BOMB.replace("i:", "origin:").replace("h:", "image:"))
    with pytest.raises(MapLoadError, match="billion laughs"):
        load_map_yaml(house / "bomb.yaml")
    with pytest.raises(MapLoadError, match="billion laughs"):
        load_map_bytes(BOMB.encode(), b"", image_name="x.pgm")
    assert "billion laughs" in scen_error(house, SCEN + BOMB.replace("i:", "description:"))
    with pytest.raises(ParameterError, match="billion laughs"):
        from_yaml(BOMB + "\napf_local: {att_gain: *i}\n", source="p.yaml")
    assert time.perf_counter() - t0 < 5.0


def test_deep_nesting_and_recursive_aliases_are_one_line() -> None:
    for text in ("[" * 100_000, "a: " + "{b: " * 5000 + "1" + "}" * 5000, "- " * 3000 + "x"):
        with pytest.raises(Refused) as info:
            load_yaml(text, source="deep.yaml", error=Refused)
        assert "nested deeper than 64 levels" in one_line(str(info.value))
    with pytest.raises(Refused, match="recursive YAML alias"):
        load_yaml("a: &a [1, *a]", source="r.yaml", error=Refused)


def test_duplicate_keys_are_refused_with_key_and_line() -> None:
    with pytest.raises(Refused) as info:
        load_yaml("image: a.pgm\nresolution: 0.05\nimage: b.pgm\n", source="d.yaml", error=Refused)
    msg = one_line(str(info.value))
    assert "duplicate key 'image' at line 3 (first at line 1)" in msg
    assert "map_server would silently keep the last" in msg
    with pytest.raises(Refused, match="duplicate key 'att_gain' at line 3 \\(first at line 2\\)"):
        load_yaml("apf_local:\n  att_gain: 1\n  att_gain: 2\n", source="p", error=Refused)
    # merge keys still override (that is what they are for)
    assert load_yaml("b: &b {x: 1}\nc: {<<: *b, x: 2}", source="m", error=Refused) == {
        "b": {"x": 1},
        "c": {"x": 2},
    }


def test_loader_other_refusals() -> None:
    cases = {
        "a: 1" + "0" * 5000: "cannot read a YAML value",
        "--- 1\n--- 2\n": "not valid YAML at line 2",
        "t: 2001-13-45 00:00:00": "cannot read a YAML value",
        "k: [unclosed": "not valid YAML",
    }
    for text, want in cases.items():
        with pytest.raises(Refused) as info:
            load_yaml(text, source="x", error=Refused)
        assert want in one_line(str(info.value))
    with pytest.raises(Refused, match="not valid YAML"):
        load_yaml(b"\xff\xfe\x00garbage\x00", source="bin", error=Refused)


def test_short_repr_is_bounded_in_size_and_work() -> None:
    shared = yaml.safe_load(BOMB.split("\ni:")[0])  # 43 million strings, shared
    t0 = time.perf_counter()
    assert len(short_repr(shared)) <= 60
    assert short_repr(10**5000) == "an integer of about 5001 digits"
    assert len(short_repr("x" * 10**7, 80)) == 80
    rec: list[object] = []
    rec.append(rec)
    assert short_repr(rec).startswith("[[")
    assert time.perf_counter() - t0 < 1.0


# ---------------------------------------------------------------------------------------------
# bounded reads


def test_reads_are_capped_and_devices_refused(tmp_path: Path) -> None:
    big = tmp_path / "big.yaml"
    big.write_bytes(b"a: 1\n" + b"#" * 2_000_000)
    with pytest.raises(Refused, match="larger than 1,048,576 bytes"):
        read_bytes_limited(big, error=Refused)
    with pytest.raises(MapLoadError, match="larger than"):
        load_map_yaml(big)
    for dev in ("/dev/zero", "/dev/null"):
        with pytest.raises(Refused, match="not a regular file"):
            read_bytes_limited(dev, what="map", error=Refused)
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    with pytest.raises(ScenarioError, match="not a regular file"):  # and does not block
        load_scenario(fifo)


def test_image_path_of_a_device_is_named_as_such(tmp_path: Path) -> None:
    (tmp_path / "m.yaml").write_text("image: /dev/zero\nresolution: 0.05\n")
    with pytest.raises(MapLoadError) as info:
        load_map_yaml(tmp_path / "m.yaml")
    msg = one_line(str(info.value))
    assert "/dev/zero: is not a regular file" in msg and "not found" not in msg


def test_symlinks_are_followed_and_loops_are_one_line(house: Path) -> None:
    (house / "link.yaml").symlink_to(house / "m.yaml")
    assert load_map_yaml(house / "link.yaml").grid.data.size > 0
    (house / "loop.yaml").symlink_to(house / "loop.yaml")
    with pytest.raises(MapLoadError) as info:
        load_map_yaml(house / "loop.yaml")
    assert "loop.yaml" in one_line(str(info.value))


def test_movingai_header_with_huge_size(tmp_path: Path) -> None:
    (tmp_path / "x.map").write_text("type octile\nheight 99999999\nwidth 99999999\nmap\n")
    with pytest.raises(MapLoadError, match="more than 50,000,000 cells"):
        load_movingai_map(tmp_path / "x.map")


# ---------------------------------------------------------------------------------------------
# map vs scenario, by the parsed keys


def test_map_or_scenario_is_decided_on_keys_not_text(house: Path) -> None:
    text = (house / "m.yaml").read_text()
    (house / "m.yaml").write_text(text + "# goal: a comment must not make this a scenario\n")
    assert load_target(house / "m.yaml").description.startswith("map ")
    (house / "s.yaml").write_text("# image: not a map\n" + SCEN)
    assert load_target(house / "s.yaml").goal == (6.6, 3.0)


def test_scenario_given_as_a_map_and_map_as_a_scenario(house: Path) -> None:
    (house / "s.yaml").write_text(SCEN)
    with pytest.raises(MapLoadError) as info:
        load_map_yaml(house / "s.yaml")
    assert "this is a scenario YAML" in one_line(str(info.value))
    with pytest.raises(ScenarioError) as info2:
        load_scenario(house / "m.yaml")
    assert "this is a map YAML" in one_line(str(info2.value))


# ---------------------------------------------------------------------------------------------
# extreme numbers


@pytest.mark.parametrize(
    ("field", "want"),
    [
        ("origin: [1.0e300, 0.0, 0.0]", "'origin'"),
        ("origin: [-1.0e7, 0.0, 0.0]", "out of range"),
        ("origin: [0.0, 0.0, 1.0e300]", "yaw"),
        ("resolution: 1.0e-300", "'resolution'"),
        ("resolution: 1.0e300", "'resolution'"),
        ("resolution: 1" + "0" * 400, "'resolution'"),
        ("resolution: .nan", "'resolution'"),
        ("resolution: '1e308'", "'resolution'"),
        ("resolution: not a number", "'resolution'"),
    ],
)
def test_extreme_map_numbers_are_clear_errors(tmp_path: Path, field: str, want: str) -> None:
    Image.fromarray(np.full((4, 4), 254, np.uint8)).save(tmp_path / "m.pgm")
    base = {"image": "image: m.pgm", "resolution": "resolution: 0.05", "origin": "origin: [0, 0]"}
    base[field.split(":")[0]] = field
    (tmp_path / "m.yaml").write_text("\n".join(base.values()) + "\n")
    with pytest.raises(MapLoadError) as info:
        load_map_yaml(tmp_path / "m.yaml")
    msg = one_line(str(info.value), 300)
    assert want in msg and "0" * 30 not in msg


def test_map_too_wide_in_metres(tmp_path: Path) -> None:
    Image.fromarray(np.full((2, 2000), 254, np.uint8)).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 900\n")
    with pytest.raises(MapLoadError, match="more than 1e\\+06 m across"):
        load_map_yaml(tmp_path / "m.yaml")


@pytest.mark.parametrize(
    ("text", "want"),
    [
        ("start: [1.0e300, 3.0]", "key 'start': '1.0e300' is out of range"),
        ("start: [1" + "0" * 400 + ", 3.0]", "key 'start': expected finite numbers"),
        ("start: [3.0e6, 3.0]", "out of range"),
        ("goal: [6.6, 3.0, 1.0e300]", "out of range"),
        ("start: [.nan, 3.0]", "expected finite numbers"),
        ("start: ['one', 3.0]", "expected finite numbers"),
        ("start: [.inf, 3.0]", "expected finite numbers"),
        ("goal: [6.6, 3.0e5]", "outside the map"),  # a string in YAML 1.1, a number in ROS
        ("goal: [6.6, 3.0e+5]", "outside the map"),
    ],
)
def test_extreme_scenario_coordinates(house: Path, text: str, want: str) -> None:
    key = text.split(":")[0]
    lines = [ln for ln in SCEN.splitlines() if not ln.startswith(key + ":")] + [text]
    msg = scen_error(house, "\n".join(lines) + "\n")
    assert want in msg and "0" * 30 not in msg


def test_huge_numbers_in_parameters(house: Path) -> None:
    big = "1" + "0" * 400
    msg = scen_error(house, SCEN + f"simulation: {{seed: {big}}}\n")
    assert "key 'simulation': simulation.seed = an integer of about 401 digits" in msg
    msg = scen_error(house, SCEN + "time_limit: 60\nseed: 3000000000\n")
    assert "key 'seed': simulation.seed = 3000000000 is above its maximum 2147483647" in msg
    msg = scen_error(house, SCEN + f"params: {{apf_local: {{att_gain: {big}}}}}\n")
    assert "apf_local.att_gain" in msg and "401 digits" in msg
    with pytest.raises(ParameterError) as info:
        from_yaml(f"apf_local: {{att_gain: {big}}}", source="p.yaml")
    assert "0" * 30 not in one_line(str(info.value))


def test_huge_keys_get_no_fuzzy_match() -> None:
    t0 = time.perf_counter()
    with pytest.raises(ParameterError) as info:
        from_yaml('apf_local:\n  ? "' + "k" * 500_000 + '"\n  : 1\n', source="p.yaml")
    assert "unknown parameter apf_local/" in one_line(str(info.value))
    assert time.perf_counter() - t0 < 2.0


# ---------------------------------------------------------------------------------------------
# accepted nonsense, misleading messages


def test_stuck_speed_must_be_below_max_speed(house: Path) -> None:
    assert not validation_errors(Params())
    with pytest.raises(ParameterError) as info:
        with_value(Params(), "apf_local.stuck_speed", 0.3)
    msg = str(info.value)
    assert "apf_local.stuck_speed (0.3 m/s) must be below apf_local.max_speed (0.25 m/s)" in msg
    msg = scen_error(house, SCEN + "params: {apf_local: {stuck_speed: 0.3}}\n")
    assert "key 'params'" in msg and "apf_local.stuck_speed" in msg


def test_cross_field_errors_blame_the_block_holding_the_values(house: Path) -> None:
    msg = scen_error(
        house, SCEN + "simulation: {time_limit: 60}\nparams: {apf_local: {stuck_speed: 0.3}}\n"
    )
    assert "key 'params'" in msg and "'simulation'" not in msg


def test_obstacle_loop_must_be_a_boolean(house: Path) -> None:
    obs = "dynamic_obstacles:\n  - {radius: 0.2, waypoints: [[3, 1], [3, 2]], loop: 'false'}\n"
    msg = scen_error(house, SCEN + obs)
    assert "key 'dynamic_obstacles[0].loop': expected true or false, got 'false'" in msg
    (house / "ok.yaml").write_text(SCEN + obs.replace("'false'", "false"))
    assert load_scenario(house / "ok.yaml").obstacles[0].loop is False
    ok = obs.replace("'false'", "false")
    msg = scen_error(house, SCEN + ok.replace("radius: 0.2", "radius: 1.0e+400"))
    assert "dynamic_obstacles[0].radius" in msg
    msg = scen_error(house, SCEN + ok.replace("loop: false", "speed: fast"))
    assert "dynamic_obstacles[0].speed" in msg


def test_all_unknown_map_names_its_warnings(tmp_path: Path) -> None:
    Image.fromarray(np.full((40, 40), 205, np.uint8)).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text(
        "image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    (tmp_path / "s.yaml").write_text("map: m.yaml\nstart: [1.0, 1.0]\ngoal: [3.0, 3.0]\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(tmp_path / "s.yaml")
    msg = one_line(str(info.value))
    assert "key 'start': (1, 1) is in an unknown cell of m.yaml" in msg
    assert "every cell is unknown" in msg
    with pytest.raises(ScenarioError) as info:
        load_target(tmp_path / "m.yaml")
    assert "every cell is unknown" in one_line(str(info.value))


def test_scenario_text_fields_and_garbage(house: Path) -> None:
    assert "key 'description': expected a text" in scen_error(house, SCEN + "description: [1]\n")
    assert "a scenario must be a mapping, got an empty file" in scen_error(house, "")
    (house / "s.yaml").write_bytes(b"\x00\x01\x02\xff" * 100)
    with pytest.raises(ScenarioError) as info:
        load_scenario(house / "s.yaml")
    assert "not valid YAML" in one_line(str(info.value))
    msg = scen_error(house, SCEN.replace("map: m.yaml", 'map: "m\\0.yaml"'))
    assert "key 'map'" in msg


def test_cli_run_and_studio_tell_map_from_scenario_by_keys(house: Path) -> None:
    from planner.cli.run import load_run_target
    from studio.targets import load_target as studio_target

    text = (house / "m.yaml").read_text()
    (house / "m.yaml").write_text(text + "# goal: only a comment\n")
    assert load_run_target(str(house / "m.yaml"), None).description.startswith("map ")
    assert studio_target(house / "m.yaml")[1] == "map"
    (house / "s.yaml").write_text("# image: only a comment\n" + SCEN)
    assert load_run_target(str(house / "s.yaml"), None).goal == (6.6, 3.0)
    assert studio_target(house / "s.yaml")[1] == "scenario"


def test_sweep_files_go_through_the_one_loader(tmp_path: Path) -> None:
    from planner.tuning.spec import SweepError, load_sweep

    for text, want in (
        ("[" * 100_000, "nested deeper than 64 levels"),
        (BOMB + "\ngrid: {att_gain: *i}\n", "billion laughs"),
        ("repeats: 1\nrepeats: 2\n", "duplicate key 'repeats' at line 2"),
    ):
        (tmp_path / "s.yaml").write_text(text)
        with pytest.raises(SweepError) as info:
            load_sweep(tmp_path / "s.yaml")
        assert want in one_line(str(info.value))


def test_a_sparse_huge_image_is_refused_without_reading_it(tmp_path: Path) -> None:
    with open(tmp_path / "big.pgm", "wb") as fh:
        fh.truncate(2 << 30)  # 2 GiB, sparse
    (tmp_path / "m.yaml").write_text("image: big.pgm\nresolution: 0.05\n")
    t0 = time.perf_counter()
    with pytest.raises(MapLoadError, match="larger than 268,435,456 bytes"):
        load_map_yaml(tmp_path / "m.yaml")
    assert time.perf_counter() - t0 < 0.5

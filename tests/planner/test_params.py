"""Tests for planner.config.params: the one parameter tree, validation, coercion and ROS YAML."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import pytest
import yaml
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planner.config.params import (
    NODES,
    Layout,
    ParamInfo,
    Params,
    changed_sections,
    coerce_value,
    default_params,
    from_nested,
    from_yaml,
    get_value,
    iter_params,
    markdown_table,
    overrides_from_nested,
    param_info,
    to_nested,
    to_yaml,
    validate,
    validation_errors,
    with_value,
    with_values,
)
from planner.errors import ParameterError

INFOS = list(iter_params())
NUMERIC = [i for i in INFOS if i.spec.kind in (int, float) and i.spec.choices is None]
PROPS = settings(max_examples=60, deadline=None)


def _replace_field(p: Params, path: str, value: Any) -> Params:
    """Set a value bypassing coercion and checks (like a careless ``dataclasses.replace``)."""
    sec, name = path.split(".")
    return dataclasses.replace(p, **{sec: dataclasses.replace(getattr(p, sec), **{name: value})})


# --------------------------------------------------------------------------------- metadata


def test_defaults_validate() -> None:
    p = default_params()
    assert validation_errors(p) == []
    assert validate(p) is p
    assert p == Params()


def test_iter_params_covers_every_dataclass_field() -> None:
    expected = {
        f"{sec.name}.{f.name}"
        for sec in dataclasses.fields(Params)
        for f in dataclasses.fields(getattr(Params(), sec.name))
    }
    assert {i.path for i in INFOS} == expected
    assert len(INFOS) == len(expected)  # no duplicates


@pytest.mark.parametrize("info", INFOS, ids=lambda i: i.path)
def test_every_field_is_documented_and_consistent(info: ParamInfo) -> None:
    spec = info.spec
    assert spec.doc.strip(), f"{info.path} has no doc"
    assert info.node in NODES
    assert get_value(Params(), info.path) == spec.default
    if spec.choices is not None:
        assert spec.default in spec.choices
    if info in NUMERIC:
        assert spec.min is not None and spec.max is not None, info.path
        assert spec.min <= spec.default <= spec.max, info.path
        assert spec.step is not None and spec.step > 0, info.path
        assert spec.step <= spec.max - spec.min, info.path


def test_yaml_keys_are_unique_per_node() -> None:
    seen: set[tuple[str, str]] = set()
    for info in INFOS:
        assert (info.node, info.name) not in seen
        seen.add((info.node, info.name))


# ------------------------------------------------------------------------------- rejection


@pytest.mark.parametrize(
    ("path", "value", "words"),
    [
        ("local_planner.att_gain", math.nan, "finite"),
        ("local_planner.att_gain", math.inf, "finite"),
        ("local_planner.att_gain", -math.inf, "finite"),
        ("local_planner.att_gain", -0.5, "below its minimum"),
        ("local_planner.rep_gain", 1000.0, "above its maximum"),
        ("costmap.cost_scaling_factor", "abc", "must be a number"),
        ("costmap.cost_scaling_factor", None, "must be a number"),
        ("costmap.cost_scaling_factor", True, "must be a number"),
        ("costmap.cost_scaling_factor", [1.0], "must be a number"),
        ("global_planner.lethal_cost_threshold", 2.5, "integer"),
        ("global_planner.lethal_cost_threshold", "2.5", "integer"),
        ("global_planner.lethal_cost_threshold", 0, "below its minimum"),
        ("global_planner.heuristic", "dijkstra", "must be one of"),
        ("global_planner.heuristic", 3, "must be one of"),
        ("global_planner.connectivity", 6, "must be one of"),
        ("global_planner.allow_unknown", "maybe", "true or false"),
        ("global_planner.allow_unknown", 2, "true or false"),
        ("laser.num_beams", math.nan, "integer"),
    ],
)
def test_with_value_rejects_bad_values_naming_the_field(path: str, value: Any, words: str) -> None:
    with pytest.raises(ParameterError) as err:
        with_value(Params(), path, value)
    msg = str(err.value)
    assert path in msg
    assert words in msg


@pytest.mark.parametrize(
    ("path", "value"),
    [
        ("local_planner.att_gain", math.nan),
        ("local_planner.rho0", math.inf),
        ("robot.max_vel_theta", -1.0),
        ("robot.max_vel_theta", 11.0),
        ("costmap.inflation_radius", "0.5"),
        ("laser.num_beams", 360.5),
        ("global_planner.allow_unknown", "yes"),
        ("global_planner.heuristic", "bfs"),
    ],
)
def test_validate_rejects_values_set_behind_its_back(path: str, value: Any) -> None:
    """``dataclasses.replace`` skips coercion: validate must still catch type/NaN/range."""
    p = _replace_field(Params(), path, value)
    errs = validation_errors(p)
    assert errs and any(path in e for e in errs), errs
    with pytest.raises(ParameterError, match=path.replace(".", r"\.")):
        validate(p)


def test_validation_lists_every_problem() -> None:
    p = _replace_field(Params(), "local_planner.att_gain", math.nan)
    p = _replace_field(p, "robot.max_vel_x", 99.0)
    msg = str(pytest.raises(ParameterError, validate, p).value)
    assert "local_planner.att_gain" in msg and "robot.max_vel_x" in msg


@pytest.mark.parametrize(
    ("values", "names"),
    [
        # inscribed zone 0.105 + 0.05 = 0.155 > 0.15
        ({"costmap.inflation_radius": 0.15}, ("costmap.inflation_radius", "safety_margin")),
        ({"local_planner.max_speed": 0.3}, ("local_planner.max_speed", "robot.max_vel_x")),
        ({"robot.max_vel_x": 0.2}, ("local_planner.max_speed", "robot.max_vel_x")),
        ({"local_planner.rho0": 2.0, "laser.range_max": 2.0}, ("rho0", "range_max")),
        ({"local_planner.rho0": 2.5, "laser.range_max": 2.0}, ("rho0", "range_max")),
        ({"laser.range_min": 1.0, "laser.range_max": 1.0}, ("range_min", "range_max")),
        ({"laser.range_min": 0.9, "laser.range_max": 0.5}, ("range_min", "range_max")),
    ],
)
def test_cross_field_checks(values: dict[str, float], names: tuple[str, ...]) -> None:
    with pytest.raises(ParameterError) as err:
        with_values(Params(), values)
    for n in names:
        assert n in str(err.value)
    # Without the check the tree is built, and validation_errors names the problem.
    p = with_values(Params(), values, check=False)
    errs = validation_errors(p)
    assert errs and all(any(n in e for e in errs) for n in names)


def test_cross_field_boundaries_are_accepted() -> None:
    ok = with_values(
        Params(),
        {
            "costmap.inflation_radius": 0.155,  # exactly robot_radius + safety_margin
            "local_planner.max_speed": 0.26,  # exactly robot.max_vel_x
            "local_planner.rho0": 0.5,
            "laser.range_max": 0.6,
            "laser.range_min": 0.59,
        },
    )
    assert validation_errors(ok) == []


def test_inflation_check_only_when_the_costmap_is_enabled() -> None:
    p = with_values(Params(), {"costmap.enabled": False, "costmap.inflation_radius": 0.0})
    assert p.costmap.inflation_radius == 0.0


def test_with_value_does_not_mutate_and_returns_a_copy() -> None:
    p = Params()
    q = with_value(p, "local_planner.att_gain", 2.0)
    assert p.local_planner.att_gain == 1.5
    assert q.local_planner.att_gain == 2.0
    assert q.costmap is p.costmap  # untouched sections are shared


def test_unknown_parameter_path_suggests() -> None:
    with pytest.raises(ParameterError, match="did you mean 'local_planner.att_gain'"):
        with_value(Params(), "local_planner.att_gian", 1.0)
    with pytest.raises(ParameterError, match="did you mean 'local_planner.rep_gain'"):
        param_info("local.rep_gain")


# ------------------------------------------------------------------------------ coercion


@pytest.mark.parametrize(
    ("path", "text", "expected"),
    [
        ("global_planner.allow_unknown", "true", True),
        ("global_planner.allow_unknown", "True", True),
        ("global_planner.allow_unknown", "yes", True),
        ("global_planner.allow_unknown", "1", True),
        ("global_planner.allow_unknown", "false", False),
        ("global_planner.allow_unknown", "off", False),
        ("global_planner.allow_unknown", " 0 ", False),
        ("global_planner.connectivity", "4", 4),
        ("global_planner.lethal_cost_threshold", "2", 2),
        ("global_planner.lethal_cost_threshold", "200.0", 200),
        ("local_planner.att_gain", "2", 2.0),
        ("local_planner.att_gain", "2.5", 2.5),
        ("local_planner.att_gain", " 1e-1 ", 0.1),
        ("global_planner.heuristic", " euclidean ", "euclidean"),
    ],
)
def test_cli_string_coercion(path: str, text: str, expected: Any) -> None:
    value = coerce_value(param_info(path), text)
    assert value == expected
    assert type(value) is type(expected)
    p = with_value(Params(), path, text)
    got = get_value(p, path)
    assert got == expected and type(got) is type(expected)


def test_float_field_set_with_an_int_stores_a_float() -> None:
    p = with_value(Params(), "global_planner.weight", 2)
    assert type(p.global_planner.weight) is float


# ---------------------------------------------------------------------------------- YAML


def test_floats_always_have_a_decimal_point() -> None:
    p = with_values(Params(), {"global_planner.weight": 1, "local_planner.att_gain": 2})
    layouts: tuple[Layout, ...] = ("ros1", "ros2")
    for layout in layouts:
        text = to_yaml(p, layout=layout)
        lines = [ln.strip() for ln in text.splitlines()]
        assert "weight: 1.0" in lines
        assert "att_gain: 2.0" in lines
        assert "cost_scaling_factor: 10.0" in lines
        assert "time_limit: 120.0" in lines
        assert "max_planning_time: 2.0" in lines
        # ints stay ints
        assert "lethal_cost_threshold: 253" in lines
        assert "num_beams: 360" in lines
        assert "seed: 0" in lines
        assert "connectivity: 8" in lines


def test_floats_keep_their_point_even_when_set_as_ints_behind_its_back() -> None:
    """``dataclasses.replace(weight=2)`` validates (an int is a number) and must still be
    written as ``2.0``, or ROS 2 declares the parameter as an integer."""
    p = _replace_field(Params(), "global_planner.weight", 2)
    p = _replace_field(p, "costmap.cost_scaling_factor", 3)
    assert validation_errors(p) == []
    lines = [ln.strip() for ln in to_yaml(p, layout="ros2").splitlines()]
    assert "weight: 2.0" in lines
    assert "cost_scaling_factor: 3.0" in lines
    body = yaml.safe_load(to_yaml(p))
    assert type(body["astar_global"]["weight"]) is float
    # and an integral float in an int field is written as an int
    q = _replace_field(Params(), "global_planner.lethal_cost_threshold", 200.0)
    assert validation_errors(q) == []
    assert "    lethal_cost_threshold: 200" in to_yaml(q, layout="ros2").splitlines()


@pytest.mark.parametrize("value", [1e-5, 1e-7, 5e-324, 0.1 + 0.2, 1.0 / 3.0, 9.999999999999998])
def test_awkward_floats_round_trip_as_floats(value: float) -> None:
    p = _replace_field(Params(), "global_planner.cost_travel_multiplier", value)
    text = to_yaml(p)
    loaded = yaml.safe_load(text)["astar_global"]["cost_travel_multiplier"]
    assert type(loaded) is float and loaded == value
    assert from_yaml(text).global_planner.cost_travel_multiplier == value


def test_layouts() -> None:
    ros1 = yaml.safe_load(to_yaml(Params(), layout="ros1"))
    ros2 = yaml.safe_load(to_yaml(Params(), layout="ros2"))
    assert list(ros1) == list(NODES)
    assert list(ros2) == list(NODES)
    for node in NODES:
        assert set(ros2[node]) == {"ros__parameters"}
        assert ros2[node]["ros__parameters"] == ros1[node]
    assert ros1["apf_local"]["att_gain"] == 1.5
    assert ros1["inflation_layer"]["inflation_radius"] == 0.55
    assert ros1["inflation_layer"]["cost_scaling_factor"] == 10.0
    assert ros1["sim_robot"]["num_beams"] == 360
    assert ros1["astar_global"]["weight"] == 1.1
    # every parameter appears exactly once over all nodes
    assert sum(len(b) for b in ros1.values()) == len(INFOS)


def test_ros2_values_are_ros_parameter_types() -> None:
    for body in to_nested(Params(), layout="ros2").values():
        for v in body["ros__parameters"].values():
            assert type(v) in (bool, int, float, str)


def test_header_is_a_comment() -> None:
    text = to_yaml(Params(), header="line one\n\nline three")
    assert text.startswith("# line one\n#\n# line three\n")
    assert from_yaml(text) == Params()


@st.composite
def _valid_value(draw: st.DrawFn, info: ParamInfo) -> Any:
    s = info.spec
    if s.choices is not None:
        return draw(st.sampled_from(s.choices))
    if s.kind is bool:
        return draw(st.booleans())
    if s.kind is int:
        assert s.min is not None and s.max is not None
        return draw(st.integers(int(s.min), int(s.max)))
    return draw(st.floats(s.min, s.max, allow_nan=False, allow_infinity=False))


@st.composite
def _overrides(draw: st.DrawFn) -> dict[str, Any]:
    chosen = draw(st.lists(st.sampled_from(INFOS), min_size=1, max_size=12, unique=True))
    return {i.path: draw(_valid_value(i)) for i in chosen}


@PROPS
@given(values=_overrides(), layout=st.sampled_from(["ros1", "ros2"]))
def test_yaml_round_trip(values: dict[str, Any], layout: str) -> None:
    p = with_values(Params(), values, check=False)
    assume(not validation_errors(p))
    text = to_yaml(p, layout=layout)  # type: ignore[arg-type]
    back = from_yaml(text)
    assert back == p
    for info in INFOS:
        got = get_value(back, info.path)
        kind = type(got)
        assert kind is info.spec.kind, info.path  # ints stay ints, floats stay floats
        if kind is float:  # and keeps the sign of -0.0
            assert math.copysign(1.0, got) == math.copysign(1.0, get_value(p, info.path))
    # every float is written with a decimal point (or an exponent with one)
    node = ""
    for ln in text.splitlines():
        if not ln.startswith(" "):
            node = ln.rstrip(":")
            continue
        key, _, raw = ln.strip().partition(": ")
        if raw and BY_NODE_KEY[(node, key)].spec.kind is float:
            assert "." in raw, ln


BY_NODE_KEY = {(i.node, i.name): i for i in INFOS}


def test_from_yaml_applies_over_base_and_accepts_partial_files() -> None:
    base = with_value(Params(), "local_planner.rep_gain", 3.0)
    p = from_yaml("apf_local:\n  att_gain: 2.0\n", base=base)
    assert p.local_planner.att_gain == 2.0
    assert p.local_planner.rep_gain == 3.0
    p2 = from_yaml("apf_local:\n  ros__parameters:\n    att_gain: 2.0\n")
    assert p2.local_planner.att_gain == 2.0
    assert from_yaml("") == Params()
    assert from_yaml("apf_local:\n") == Params()


def test_from_yaml_validates_values_and_cross_checks() -> None:
    with pytest.raises(ParameterError, match="local_planner.att_gain"):
        from_yaml("apf_local: {att_gain: .nan}")
    with pytest.raises(ParameterError, match="max_speed"):
        from_yaml("apf_local: {max_speed: 1.0}", source="p.yaml")
    with pytest.raises(ParameterError, match="^p.yaml: "):
        from_yaml("apf_local: {max_speed: 1.0}", source="p.yaml")


@pytest.mark.parametrize(
    ("text", "suggestion"),
    [
        ("apf_locl:\n  att_gain: 1.0\n", "'apf_local'"),
        ("astar_globel: {weight: 1.0}", "'astar_global'"),
        ("inflation: {inflation_radius: 0.6}", "'inflation_layer'"),
        ("apf_local:\n  att_gian: 1.0\n", "'att_gain'"),
        ("apf_local:\n  ros__parameters:\n    rep_gian: 1.0\n", "'rep_gain'"),
        ("inflation_layer: {inflation_radious: 0.6}", "'inflation_radius'"),
        ("sim_robot: {num_beam: 90}", "'num_beams'"),
    ],
)
def test_unknown_node_or_key_did_you_mean(text: str, suggestion: str) -> None:
    with pytest.raises(ParameterError) as err:
        from_yaml(text, source="params.yaml")
    msg = str(err.value)
    assert msg.startswith("params.yaml: ")
    assert "did you mean" in msg and suggestion in msg


def test_key_in_the_wrong_node_is_rejected() -> None:
    # inflation_radius belongs to inflation_layer, not apf_local
    with pytest.raises(ParameterError, match="apf_local/inflation_radius"):
        from_yaml("apf_local: {inflation_radius: 0.6}")


def test_ros2_with_extra_keys_is_rejected() -> None:
    text = "apf_local:\n  ros__parameters:\n    att_gain: 2.0\n  use_sim_time: true\n"
    with pytest.raises(ParameterError, match="ros__parameters") as err:
        from_yaml(text)
    assert "use_sim_time" in str(err.value)


@pytest.mark.parametrize(
    "text",
    ["apf_local: [1, 2", "apf_local:\n  att_gain: 1.0\n    rep_gain: 2\n", "a: b: c", "{"],
)
def test_invalid_yaml_gives_a_clear_error(text: str) -> None:
    with pytest.raises(ParameterError) as err:
        from_yaml(text, source="bad.yaml")
    msg = str(err.value)
    assert msg.startswith("bad.yaml: not valid YAML")
    assert err.value.__cause__ is None and err.value.__suppress_context__
    assert "\n" not in msg


@pytest.mark.parametrize(
    "text", ["- 1\n- 2\n", "42", "apf_local: 3", "apf_local: [1, 2]", "just a string"]
)
def test_wrong_shapes_are_rejected(text: str) -> None:
    with pytest.raises(ParameterError, match="mapping"):
        from_yaml(text)


def test_from_yaml_accepts_bytes() -> None:
    assert from_yaml(to_yaml(Params()).encode()) == Params()


def test_overrides_from_nested() -> None:
    data = {"apf_local": {"att_gain": 2.0}, "inflation_layer": {"ros__parameters": {"enabled": 0}}}
    assert overrides_from_nested(data) == {
        "local_planner.att_gain": 2.0,
        "costmap.enabled": 0,
    }
    assert overrides_from_nested(None) == {}
    p = from_nested(data)
    assert p.costmap.enabled is False


def test_changed_sections() -> None:
    p = Params()
    assert changed_sections(p, p) == set()
    assert changed_sections(p, Params()) == set()
    q = with_value(p, "local_planner.att_gain", 2.0)
    assert changed_sections(p, q) == {"local_planner"}
    r = with_values(q, {"costmap.inflation_radius": 0.6, "laser.noise_std": 0.0})
    assert changed_sections(p, r) == {"local_planner", "costmap", "laser"}
    assert changed_sections(r, p) == {"local_planner", "costmap", "laser"}
    # setting a value to what it already is changes nothing
    assert changed_sections(p, with_value(p, "robot.max_vel_x", 0.26)) == set()


def test_markdown_table_lists_every_parameter() -> None:
    table = markdown_table()
    lines = table.splitlines()
    assert lines[0].startswith("| parameter |")
    assert len(lines) == 2 + len(INFOS)
    for info in INFOS:
        row = next(ln for ln in lines if ln.startswith(f"| `{info.path}` |"))
        assert info.node in row
        assert info.spec.doc in row
    att = next(ln for ln in lines if "`local_planner.att_gain`" in ln)
    assert "| 0 - 20 |" in att
    heur = next(ln for ln in lines if "`global_planner.heuristic`" in ln)
    assert "octile/euclidean/manhattan" in heur

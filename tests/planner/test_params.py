"""Tests for planner.config (through its facade planner.config.params): the one parameter tree,
its names and aliases, validation, coercion and ROS YAML."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import pytest
import yaml
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planner.config.params import (
    ALIASES,
    NODES,
    RENAMED_KEYS,
    ROBOT_NODES,
    Layout,
    NameTable,
    ParamInfo,
    Params,
    ParamSpec,
    canonical_name,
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
    resolve,
    resolve_name,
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
    info = param_info(path)
    sec, name = info.section, info.name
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
    assert {i.attr for i in INFOS} == expected
    assert len(INFOS) == len(expected)  # no duplicates
    assert all(i.path == f"{i.node}.{i.name}" and i.key == i.name for i in INFOS)
    assert len({i.path for i in INFOS}) == len(INFOS)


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
        ("apf_local.att_gain", math.nan, "finite"),
        ("apf_local.att_gain", math.inf, "finite"),
        ("apf_local.att_gain", -math.inf, "finite"),
        ("apf_local.att_gain", -0.5, "below its minimum"),
        ("apf_local.rep_gain", 1000.0, "above its maximum"),
        ("inflation_layer.cost_scaling_factor", "abc", "must be a number"),
        ("inflation_layer.cost_scaling_factor", None, "must be a number"),
        ("inflation_layer.cost_scaling_factor", True, "must be a number"),
        ("inflation_layer.cost_scaling_factor", [1.0], "must be a number"),
        ("astar_global.lethal_cost_threshold", 2.5, "integer"),
        ("astar_global.lethal_cost_threshold", "2.5", "integer"),
        ("astar_global.lethal_cost_threshold", 0, "below its minimum"),
        ("astar_global.heuristic", "dijkstra", "must be one of"),
        ("astar_global.heuristic", 3, "must be one of"),
        ("astar_global.connectivity", 6, "must be one of"),
        ("astar_global.allow_unknown", "maybe", "true or false"),
        ("astar_global.allow_unknown", 2, "true or false"),
        ("simulation.num_beams", math.nan, "integer"),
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
        ("apf_local.att_gain", math.nan),
        ("apf_local.rho0", math.inf),
        ("apf_local.max_vel_theta", -1.0),
        ("apf_local.max_vel_theta", 11.0),
        ("inflation_layer.inflation_radius", "0.5"),
        ("simulation.num_beams", 360.5),
        ("astar_global.allow_unknown", "yes"),
        ("astar_global.heuristic", "bfs"),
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
    p = _replace_field(Params(), "apf_local.att_gain", math.nan)
    p = _replace_field(p, "apf_local.max_vel_x", 99.0)
    msg = str(pytest.raises(ParameterError, validate, p).value)
    assert "apf_local.att_gain" in msg and "apf_local.max_vel_x" in msg


RHO0_RANGE = ("apf_local.rho0", "simulation.range_max")
RANGES = ("simulation.range_min", "simulation.range_max")


@pytest.mark.parametrize(
    ("values", "names"),
    [
        # inscribed zone 0.105 + 0.05 = 0.155 > 0.15
        (
            {"inflation_layer.inflation_radius": 0.15},
            (
                "inflation_layer.inflation_radius",
                "apf_local.robot_radius",
                "inflation_layer.safety_margin",
            ),
        ),
        ({"apf_local.max_speed": 0.3}, ("apf_local.max_speed", "apf_local.max_vel_x")),
        ({"apf_local.max_vel_x": 0.2}, ("apf_local.max_speed", "apf_local.max_vel_x")),
        ({"apf_local.rho0": 2.0, "simulation.range_max": 2.0}, RHO0_RANGE),
        ({"apf_local.rho0": 2.5, "simulation.range_max": 2.0}, RHO0_RANGE),
        ({"simulation.range_min": 1.0, "simulation.range_max": 1.0}, RANGES),
        ({"simulation.range_min": 0.9, "simulation.range_max": 0.5}, RANGES),
        # old names in, canonical names out
        ({"local_planner.max_speed": 0.3}, ("apf_local.max_speed", "apf_local.max_vel_x")),
        ({"max_v": 0.2}, ("apf_local.max_speed", "apf_local.max_vel_x")),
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
            "inflation_layer.inflation_radius": 0.155,  # exactly robot_radius + safety_margin
            "apf_local.max_speed": 0.26,  # exactly apf_local.max_vel_x
            "apf_local.rho0": 0.5,
            "simulation.range_max": 0.6,
            "simulation.range_min": 0.59,
        },
    )
    assert validation_errors(ok) == []


def test_inflation_check_only_when_the_costmap_is_enabled() -> None:
    p = with_values(
        Params(), {"inflation_layer.enabled": False, "inflation_layer.inflation_radius": 0.0}
    )
    assert p.costmap.inflation_radius == 0.0


def test_with_value_does_not_mutate_and_returns_a_copy() -> None:
    p = Params()
    q = with_value(p, "apf_local.att_gain", 2.0)
    assert p.local_planner.att_gain == 1.5
    assert q.local_planner.att_gain == 2.0
    assert q.costmap is p.costmap  # untouched sections are shared


def test_unknown_parameter_path_suggests() -> None:
    with pytest.raises(ParameterError, match=r"did you mean 'apf_local\.att_gain'\?"):
        with_value(Params(), "apf_local.att_gian", 1.0)
    with pytest.raises(ParameterError, match=r"did you mean 'apf_local\.att_gain'\?"):
        with_value(Params(), "local_planner.att_gian", 1.0)  # an old section, misspelt
    with pytest.raises(ParameterError, match=r"did you mean 'apf_local\.rep_gain'\?"):
        param_info("local.rep_gain")
    with pytest.raises(ParameterError, match=r"did you mean 'astar_global\.weight'\?"):
        param_info("weigth")  # bare
    # a key under the wrong node names the node it belongs to
    with pytest.raises(ParameterError, match=r"did you mean 'inflation_layer\.inflation_radius'"):
        param_info("apf_local.inflation_radius")
    with pytest.raises(ParameterError, match=r"^unknown parameter 'zzzz'$"):
        param_info("zzzz")


# ------------------------------------------------------------------------------ coercion


@pytest.mark.parametrize(
    ("path", "text", "expected"),
    [
        ("astar_global.allow_unknown", "true", True),
        ("astar_global.allow_unknown", "True", True),
        ("astar_global.allow_unknown", "yes", True),
        ("astar_global.allow_unknown", "1", True),
        ("astar_global.allow_unknown", "false", False),
        ("astar_global.allow_unknown", "off", False),
        ("astar_global.allow_unknown", " 0 ", False),
        ("astar_global.connectivity", "4", 4),
        ("astar_global.lethal_cost_threshold", "2", 2),
        ("astar_global.lethal_cost_threshold", "200.0", 200),
        ("apf_local.att_gain", "2", 2.0),
        ("apf_local.att_gain", "2.5", 2.5),
        ("apf_local.att_gain", " 1e-1 ", 0.1),
        ("astar_global.heuristic", " euclidean ", "euclidean"),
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
    p = with_value(Params(), "astar_global.weight", 2)
    assert type(p.global_planner.weight) is float


# ---------------------------------------------------------------------------------- YAML


def test_floats_always_have_a_decimal_point() -> None:
    p = with_values(Params(), {"astar_global.weight": 1, "apf_local.att_gain": 2})
    layouts: tuple[Layout, ...] = ("ros1", "ros2")
    for layout in layouts:
        text = to_yaml(p, layout=layout, simulation=True)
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
    p = _replace_field(Params(), "astar_global.weight", 2)
    p = _replace_field(p, "inflation_layer.cost_scaling_factor", 3)
    assert validation_errors(p) == []
    lines = [ln.strip() for ln in to_yaml(p, layout="ros2").splitlines()]
    assert "weight: 2.0" in lines
    assert "cost_scaling_factor: 3.0" in lines
    body = yaml.safe_load(to_yaml(p))
    assert type(body["astar_global"]["weight"]) is float
    # and an integral float in an int field is written as an int
    q = _replace_field(Params(), "astar_global.lethal_cost_threshold", 200.0)
    assert validation_errors(q) == []
    assert "    lethal_cost_threshold: 200" in to_yaml(q, layout="ros2").splitlines()


@pytest.mark.parametrize("value", [1e-5, 1e-7, 5e-324, 0.1 + 0.2, 1.0 / 3.0, 9.999999999999998])
def test_awkward_floats_round_trip_as_floats(value: float) -> None:
    p = _replace_field(Params(), "astar_global.cost_travel_multiplier", value)
    text = to_yaml(p)
    loaded = yaml.safe_load(text)["astar_global"]["cost_travel_multiplier"]
    assert type(loaded) is float and loaded == value
    assert from_yaml(text).global_planner.cost_travel_multiplier == value


def test_layouts() -> None:
    ros1 = yaml.safe_load(to_yaml(Params(), layout="ros1", simulation=True))
    ros2 = yaml.safe_load(to_yaml(Params(), layout="ros2", simulation=True))
    assert list(ros1) == list(NODES)
    assert list(ros2) == ["global_costmap", *NODES]
    assert NODES == ("astar_global", "inflation_layer", "obstacle_layer", "apf_local", "simulation")
    nav2_inflation = {"enabled", "inflation_radius", "cost_scaling_factor"}
    for node in NODES:
        assert set(ros2[node]) == {"ros__parameters"}
        ours = ros2[node]["ros__parameters"]
        if node == "inflation_layer":  # the keys with Nav2's names live in global_costmap
            assert ours == {k: v for k, v in ros1[node].items() if k not in nav2_inflation}
        elif node == "obstacle_layer":
            nav2_obstacle = {"use_obstacle_layer", "footprint_clearing_enabled"}
            nav2_obstacle |= {"combination_method", "marking", "clearing", "inf_is_valid"}
            nav2_obstacle |= {
                f"{a}_{b}_range" for a in ("obstacle", "raytrace") for b in ("min", "max")
            }
            assert ours == {k: v for k, v in ros1[node].items() if k not in nav2_obstacle}
        else:
            assert ours == ros1[node]
    # Nav2's nesting: global_costmap: global_costmap: ros__parameters: inflation_layer: ...
    cm = ros2["global_costmap"]["global_costmap"]["ros__parameters"]
    assert cm["plugins"] == ["static_layer", "obstacle_layer", "inflation_layer"]
    ol = cm["obstacle_layer"]
    assert ol["plugin"] == "nav2_costmap_2d::ObstacleLayer" and ol["observation_sources"] == "scan"
    assert ol["enabled"] is ros1["obstacle_layer"]["use_obstacle_layer"]
    assert ol["scan"]["obstacle_max_range"] == ros1["obstacle_layer"]["obstacle_max_range"]
    assert "obstacle_max_range" not in ros2["obstacle_layer"]["ros__parameters"]  # not twice
    assert "rolling_window" in ros2["obstacle_layer"]["ros__parameters"]  # ours, not Nav2's
    assert cm["inflation_layer"]["plugin"] == "nav2_costmap_2d::InflationLayer"
    assert {k: cm["inflation_layer"][k] for k in nav2_inflation} == {
        k: ros1["inflation_layer"][k] for k in nav2_inflation
    }
    assert cm["robot_radius"] == ros1["apf_local"]["robot_radius"]
    assert from_yaml(to_yaml(Params(), layout="ros2")) == Params()
    assert ros1["apf_local"]["att_gain"] == 1.5
    assert ros1["inflation_layer"]["inflation_radius"] == 0.55
    assert ros1["inflation_layer"]["cost_scaling_factor"] == 10.0
    assert ros1["simulation"]["num_beams"] == 360
    assert ros1["astar_global"]["weight"] == 1.1
    # every parameter appears exactly once over all nodes, under its canonical name
    assert sum(len(b) for b in ros1.values()) == len(INFOS)
    for info in INFOS:
        assert ros1[info.node][info.key] == info.spec.default, info.path


def test_the_robot_file_has_no_simulation_block() -> None:
    """Laser model, time limit and seed are simulation-only: the default export (the file a
    robot loads) has the three planner nodes; ``simulation=True`` adds the fourth."""
    assert ROBOT_NODES == ("astar_global", "inflation_layer", "obstacle_layer", "apf_local")
    p = with_values(Params(), {"simulation.seed": 7, "simulation.noise_std": 0.0})
    for layout in ("ros1", "ros2"):
        nav2 = ["global_costmap"] if layout == "ros2" else []
        robot = yaml.safe_load(to_yaml(p, layout=layout))  # type: ignore[arg-type]
        assert list(robot) == [*nav2, *ROBOT_NODES]
        full = yaml.safe_load(to_yaml(p, layout=layout, simulation=True))  # type: ignore[arg-type]
        assert list(full) == [*nav2, *NODES]
        body = full["simulation"]["ros__parameters"] if layout == "ros2" else full["simulation"]
        assert body == {
            "num_beams": 360,
            "range_min": 0.12,
            "range_max": 3.5,
            "noise_std": 0.0,
            "angle_min": -math.pi,
            "angle_max": math.pi,
            "dropout_probability": 0.0,
            "laser_offset_x": 0.0,
            "laser_offset_y": 0.0,
            "laser_offset_yaw": 0.0,
            "time_limit": 120.0,
            "time_limit_factor": 3.0,
            "seed": 7,
            "mapless_fill": "free",
        }
        for node in ROBOT_NODES:
            assert robot[node] == full[node]
    text = to_yaml(p)
    for key in ("num_beams", "noise_std", "time_limit", "seed"):
        assert f"{key}:" not in text
    # loading the robot file keeps the base's simulation settings
    assert from_yaml(text, base=p) == p
    assert from_yaml(text) == dataclasses.replace(
        p, simulation=Params().simulation, laser=Params().laser
    )
    assert from_yaml(to_yaml(p, simulation=True)) == p
    assert list(to_nested(p, simulation=False)) == list(ROBOT_NODES)
    assert list(to_nested(p)) == list(NODES)


def test_ros2_values_are_ros_parameter_types() -> None:
    nested = to_nested(Params(), layout="ros2")
    cm = nested.pop("global_costmap")["global_costmap"]["ros__parameters"]
    bodies = [b["ros__parameters"] for b in nested.values()]
    bodies += [{k: v for k, v in cm.items() if not isinstance(v, dict | list)}]
    bodies += [cm["inflation_layer"]]
    for body in bodies:
        for v in body.values():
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
    if s.parse is not None:  # the footprint: a disc, a rectangle (string or list), a pentagon
        return draw(
            st.sampled_from(
                [
                    "[]",
                    "[[0.3, 0.15], [-0.3, 0.15], [-0.3, -0.15], [0.3, -0.15]]",
                    [[0.21, -0.165], [0.21, 0.165], [-0.21, 0.165], [-0.21, -0.165]],
                    [[0.2, 0.0], [0.05, 0.15], [-0.15, 0.1], [-0.15, -0.1], [0.05, -0.15]],
                ]
            )
        )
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
    text = to_yaml(p, layout=layout, simulation=True)  # type: ignore[arg-type]
    back = from_yaml(text)
    assert back == p
    # the robot's file round-trips over a base with the same simulation settings
    robot = to_yaml(p, layout=layout)  # type: ignore[arg-type]
    assert (
        from_yaml(robot, base=dataclasses.replace(Params(), laser=p.laser, simulation=p.simulation))
        == p
    )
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
        if node == "global_costmap":  # Nav2's nesting: the same values under Nav2's names
            continue
        if raw and BY_NODE_KEY[(node, key)].spec.kind is float:
            assert "." in raw, ln


BY_NODE_KEY = {(i.node, i.name): i for i in INFOS}


def test_from_yaml_applies_over_base_and_accepts_partial_files() -> None:
    base = with_value(Params(), "apf_local.rep_gain", 3.0)
    p = from_yaml("apf_local:\n  att_gain: 2.0\n", base=base)
    assert p.local_planner.att_gain == 2.0
    assert p.local_planner.rep_gain == 3.0
    p2 = from_yaml("apf_local:\n  ros__parameters:\n    att_gain: 2.0\n")
    assert p2.local_planner.att_gain == 2.0
    assert from_yaml("") == Params()
    assert from_yaml("apf_local:\n") == Params()


def test_from_yaml_validates_values_and_cross_checks() -> None:
    with pytest.raises(ParameterError, match="apf_local.att_gain"):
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
        ("apf_local:\n  att_gian: 1.0\n", "'apf_local.att_gain'"),
        ("apf_local:\n  ros__parameters:\n    rep_gian: 1.0\n", "'apf_local.rep_gain'"),
        ("inflation_layer: {inflation_radious: 0.6}", "'inflation_layer.inflation_radius'"),
        ("sim_robot: {num_beam: 90}", "'simulation.num_beams'"),
        ("simulation: {num_beam: 90}", "'simulation.num_beams'"),
        ("apf_local: {max_vel: 0.2}", "'apf_local.max_vel_x'"),
        ("simulaton: {seed: 1}", "'simulation'"),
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
    with pytest.raises(ParameterError, match="apf_local/inflation_radius") as err:
        from_yaml("apf_local: {inflation_radius: 0.6}")
    assert "did you mean 'inflation_layer.inflation_radius'" in str(err.value)
    # bare names are for --set and sweeps: inside a node block only that node's keys count
    with pytest.raises(ParameterError, match="astar_global/att_gain"):
        from_yaml("astar_global: {att_gain: 2.0}")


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
        "apf_local.att_gain": 2.0,
        "inflation_layer.enabled": 0,
    }
    assert overrides_from_nested(None) == {}
    p = from_nested(data)
    assert p.costmap.enabled is False


def test_changed_sections() -> None:
    p = Params()
    assert changed_sections(p, p) == set()
    assert changed_sections(p, Params()) == set()
    q = with_value(p, "apf_local.att_gain", 2.0)
    assert changed_sections(p, q) == {"local_planner"}
    r = with_values(q, {"inflation_layer.inflation_radius": 0.6, "simulation.noise_std": 0.0})
    assert changed_sections(p, r) == {"local_planner", "costmap", "laser"}
    assert changed_sections(r, p) == {"local_planner", "costmap", "laser"}
    # setting a value to what it already is changes nothing
    assert changed_sections(p, with_value(p, "apf_local.max_vel_x", 0.26)) == set()


def test_markdown_table_lists_every_parameter() -> None:
    table = markdown_table()
    lines = table.splitlines()
    assert lines[0].startswith("| parameter |")
    assert len(lines) == 2 + len(INFOS)
    for info in INFOS:
        row = next(ln for ln in lines if ln.startswith(f"| `{info.path}` |"))
        assert info.node in row
        assert info.spec.doc in row
    att = next(ln for ln in lines if "`apf_local.att_gain`" in ln)
    assert "| 0 - 20 |" in att
    heur = next(ln for ln in lines if "`astar_global.heuristic`" in ln)
    assert "octile/euclidean/manhattan" in heur
    seed = next(ln for ln in lines if "`simulation.seed`" in ln)
    assert f"| 0 - {2**31 - 1} |" in seed  # integer bounds written in full
    # one vocabulary: no old section name in the table
    for old in ("local_planner.", "global_planner.", "costmap.", "robot.", "laser.", "sim_robot"):
        assert old not in table


# ---------------------------------------------------------------------------------- names

BY_PATH = {i.path: i for i in INFOS}


def _attr_alias(info: ParamInfo) -> str:
    return f"{info.section}.{info.name}"


@pytest.mark.parametrize("info", INFOS, ids=lambda i: i.path)
def test_every_parameter_resolves_by_every_form(info: ParamInfo) -> None:
    """Canonical ``node.key``, the old ``section.key``, ``sim_robot.key`` and the bare key
    (every key is unique in the tree) all name the same parameter."""
    assert resolve_name(info.path) is info
    assert param_info(info.path) is info
    assert canonical_name(info.path) == info.path
    forms = [info.path, _attr_alias(info), info.key, f" {info.path} "]
    if info.node == "simulation":
        forms.append(f"sim_robot.{info.key}")
    for form in forms:
        r = resolve(form)
        assert r.info is info, form
        assert r.convert is None
        assert r.is_alias == (form.strip() != info.path)


def test_the_alias_table() -> None:
    expected = {
        "local_planner.att_gain": "apf_local.att_gain",
        "costmap.inflation_radius": "inflation_layer.inflation_radius",
        "global_planner.weight": "astar_global.weight",
        "recovery.stuck_time": "apf_local.stuck_time",
        "robot.max_vel_x": "apf_local.max_vel_x",
        "laser.num_beams": "simulation.num_beams",
        "sim_robot.seed": "simulation.seed",
        "sim_robot.noise_std": "simulation.noise_std",
        "robot.max_v": "apf_local.max_vel_x",
        "apf_local.max_v": "apf_local.max_vel_x",
        "robot.min_v": "apf_local.min_vel_x",
        "robot.max_w": "apf_local.max_vel_theta",
        "robot.max_accel_v": "apf_local.acc_lim_x",
        "robot.max_decel_v": "apf_local.decel_lim_x",
        "robot.max_accel_w": "apf_local.acc_lim_theta",
        "global_planner.lethal_cost": "astar_global.lethal_cost_threshold",
        "astar_global.goal_tolerance": "astar_global.tolerance",
        "global_planner.goal_tolerance": "astar_global.tolerance",
        "simulation.dt": "apf_local.controller_frequency",
        "sim_robot.dt": "apf_local.controller_frequency",
    }
    for alias, target in expected.items():
        assert ALIASES[alias] == target, alias
    # no alias shadows a canonical name, every alias names a real parameter
    assert not set(ALIASES) & set(BY_PATH)
    assert set(ALIASES.values()) <= set(BY_PATH)
    # the section and node spellings of every parameter are there
    for info in INFOS:
        if _attr_alias(info) != info.path:
            assert ALIASES[_attr_alias(info)] == info.path


@pytest.mark.parametrize(("old", "new"), sorted(RENAMED_KEYS.items()))
def test_old_keys_are_accepted_everywhere(old: str, new: str) -> None:
    info = BY_PATH[new]
    value = info.spec.default - 3 if info.spec.kind is int else info.spec.default * 1.1
    expected = with_value(Params(), new, value)
    for name in (old, f"{info.section}.{old}", f"{info.node}.{old}"):
        assert resolve_name(name) is info
        assert with_value(Params(), name, value) == expected, name
    # and in a YAML node (the import of an old file)
    assert from_yaml(yaml.safe_dump({info.node: {old: value}})) == expected
    assert overrides_from_nested({info.node: {old: value}}) == {new: value}


def test_goal_tolerance_is_the_global_planners_only() -> None:
    assert resolve_name("goal_tolerance").path == "astar_global.tolerance"
    for name in ("apf_local.goal_tolerance", "local_planner.goal_tolerance"):
        with pytest.raises(ParameterError, match="unknown parameter"):
            resolve_name(name)
    with pytest.raises(ParameterError, match="apf_local/goal_tolerance"):
        from_yaml("apf_local: {goal_tolerance: 0.2}")


@pytest.mark.parametrize(
    "name",
    ["apf_local.att_gain", "local_planner.att_gain", "att_gain", " att_gain "],
)
def test_with_values_accepts_every_form_alike(name: str) -> None:
    assert with_value(Params(), name, "2") == with_value(Params(), "apf_local.att_gain", 2.0)
    assert get_value(with_value(Params(), name, 2.5), name) == 2.5


def test_one_parameter_given_twice() -> None:
    same = with_values(Params(), {"att_gain": 2.0, "local_planner.att_gain": "2"})
    assert same.local_planner.att_gain == 2.0
    with pytest.raises(ParameterError) as err:
        with_values(Params(), {"att_gain": 2.0, "apf_local.att_gain": 3.0})
    msg = str(err.value)
    assert "apf_local.att_gain is given twice" in msg and "'att_gain'" in msg
    with pytest.raises(ParameterError, match="simulation.seed is given twice"):
        from_yaml("sim_robot: {seed: 1}\nsimulation: {seed: 2}")
    with pytest.raises(ParameterError, match="apf_local.max_vel_x is given twice"):
        from_yaml("apf_local: {max_v: 0.3, max_vel_x: 0.4}")
    assert from_yaml("sim_robot: {seed: 3}\nsimulation: {seed: 3}").simulation.seed == 3


def test_errors_name_the_canonical_parameter_and_how_it_was_given() -> None:
    with pytest.raises(ParameterError) as err:
        with_value(Params(), "local_planner.att_gain", math.nan)
    msg = str(err.value)
    assert msg.startswith("apf_local.att_gain must be a finite number")
    assert "(given as 'local_planner.att_gain')" in msg
    with pytest.raises(ParameterError) as err:
        with_value(Params(), "max_v", 99.0)
    assert str(err.value).startswith("apf_local.max_vel_x = 99 m/s is above its maximum 3 m/s")
    with pytest.raises(ParameterError) as err:
        with_value(Params(), "laser.range_max", 100.0)
    assert "simulation.range_max" in str(err.value) and "laser.range_max'" in str(err.value)
    # the canonical name alone when it was used
    with pytest.raises(ParameterError) as err:
        with_value(Params(), "apf_local.att_gain", -1.0)
    assert "given as" not in str(err.value)
    # cross-field rules name canonical names
    msg = "; ".join(validation_errors(with_value(Params(), "max_speed", 0.3, check=False)))
    assert msg == "apf_local.max_speed (0.3 m/s) exceeds apf_local.max_vel_x (0.26 m/s)"


def test_sim_robot_is_an_alias_of_the_simulation_block() -> None:
    old = from_yaml("sim_robot:\n  num_beams: 90\n  seed: 4\n  time_limit: 30.0\n")
    new = from_yaml("simulation:\n  num_beams: 90\n  seed: 4\n  time_limit: 30.0\n")
    assert old == new
    assert (new.laser.num_beams, new.simulation.seed, new.simulation.time_limit) == (90, 4, 30.0)
    assert overrides_from_nested({"sim_robot": {"ros__parameters": {"seed": 4}}}) == {
        "simulation.seed": 4
    }
    # written back under the new name only
    assert "sim_robot" not in to_yaml(old, simulation=True)
    assert yaml.safe_load(to_yaml(old, simulation=True))["simulation"]["num_beams"] == 90


# ------------------------------------------------------------------------ dt -> frequency


@pytest.mark.parametrize(
    ("name", "dt", "hz"),
    [
        ("dt", 0.05, 20.0),
        ("simulation.dt", "0.1", 10.0),
        ("sim_robot.dt", 0.025, 40.0),
        ("local_planner.dt", 0.2, 5.0),
        ("apf_local.dt", 0.01, 100.0),
    ],
)
def test_dt_becomes_controller_frequency(name: str, dt: Any, hz: float) -> None:
    """``dt`` (the old control period, s) is ``controller_frequency`` = 1/dt (Hz), not a
    rename: the value is converted wherever it comes in."""
    r = resolve(name)
    assert r.info.path == "apf_local.controller_frequency" and r.convert is not None
    p = with_value(Params(), name, dt)
    assert p.local_planner.controller_frequency == pytest.approx(hz)
    assert p.local_planner.dt == pytest.approx(float(dt))
    assert p == with_value(Params(), "apf_local.controller_frequency", 1.0 / float(dt))
    node, _, _ = name.rpartition(".")
    if node in ("simulation", "sim_robot", "apf_local"):
        q = from_yaml(yaml.safe_dump({node: {"dt": dt}}))
        assert q == p
        assert overrides_from_nested({node: {"dt": dt}}) == {
            "apf_local.controller_frequency": pytest.approx(hz)
        }
    # written back as the frequency
    text = to_yaml(p)
    assert "controller_frequency:" in text and "dt:" not in text


@pytest.mark.parametrize("bad", [0, -0.05, "abc", True, None, math.nan, math.inf])
def test_bad_dt_is_refused_naming_the_new_parameter(bad: Any) -> None:
    with pytest.raises(ParameterError) as err:
        with_value(Params(), "dt", bad)
    assert "apf_local.controller_frequency" in str(err.value)
    with pytest.raises(ParameterError, match="apf_local.controller_frequency"):
        from_nested({"simulation": {"dt": bad}})


def test_dt_out_of_the_frequency_range() -> None:
    with pytest.raises(ParameterError) as err:
        with_value(Params(), "dt", 0.001)  # 1000 Hz
    msg = str(err.value)
    assert "apf_local.controller_frequency = 1000 Hz is above its maximum 200 Hz" in msg
    assert "'dt' = 0.001" in msg


def test_dt_cannot_be_read_as_a_period_by_name() -> None:
    with pytest.raises(ParameterError, match="apf_local.controller_frequency"):
        get_value(Params(), "dt")


# ----------------------------------------------------------------------- ambiguous names


def _spec(default: Any = True) -> ParamSpec:
    return ParamSpec(default=default, doc="test")


def test_an_ambiguous_bare_name_is_refused_with_the_candidates() -> None:
    """The tree has no key twice today; a table with one shared key shows the rule."""
    extra = ParamInfo("local_planner", "enabled", _spec(), "apf_local")
    table = NameTable((*INFOS, extra))
    with pytest.raises(ParameterError) as err:
        table.resolve("enabled")
    msg = str(err.value)
    assert msg.startswith("ambiguous parameter name 'enabled'")
    assert "did you mean 'inflation_layer.enabled', 'apf_local.enabled'?" in msg
    # the qualified names still work, and so does every other bare name
    assert table.resolve("apf_local.enabled").info is extra
    assert table.resolve("inflation_layer.enabled").info.node == "inflation_layer"
    assert table.resolve("costmap.enabled").info.node == "inflation_layer"
    assert table.resolve("att_gain").info.path == "apf_local.att_gain"
    # a bare name that is an old key of one parameter and a key of another is ambiguous too
    clash = NameTable(INFOS, renamed={**RENAMED_KEYS, "weight": "apf_local.att_gain"})
    with pytest.raises(ParameterError, match="ambiguous parameter name 'weight'") as err2:
        clash.resolve("weight")
    assert "'astar_global.weight'" in str(err2.value) and "'apf_local.att_gain'" in str(err2.value)


def test_every_bare_key_of_the_tree_is_unique() -> None:
    keys = [i.key for i in INFOS] + list(RENAMED_KEYS) + ["dt"]
    assert len(keys) == len(set(keys))
    for info in INFOS:
        assert resolve_name(info.key) is info


@pytest.mark.parametrize("name", ["", ".", "apf_local.", ".att_gain", "apf_local", "a.b.c"])
def test_malformed_names_are_unknown(name: str) -> None:
    with pytest.raises(ParameterError, match="unknown parameter"):
        resolve_name(name)


def test_int_parameters_show_numbers_readably() -> None:
    """Issue 16 (18, 19): ints exactly, huge ones shortened, never 300 digits; inf is named."""
    from planner.config.params import with_value

    for value, want in (
        (3_000_000_000, "simulation.seed = 3000000000 is above its maximum 2147483647"),
        (10**30, "simulation.seed = 1e+30 is above its maximum 2147483647"),
        (10**400, "simulation.seed = an integer of about 401 digits"),
        ("1e400", "simulation.seed must be a finite integer, got '1e400'"),
    ):
        with pytest.raises(ParameterError) as info:
            with_value(Params(), "simulation.seed", value)
        assert want in str(info.value) and "0" * 30 not in str(info.value)


def test_ros2_nav2_costmap_block_is_read_and_checked() -> None:
    """A Nav2 global_costmap block pasted from nav2_params.yaml: the keys with our names are
    read, Nav2's other costmap keys ignored, a typo in the inflation layer refused."""
    text = (
        "global_costmap:\n  global_costmap:\n    ros__parameters:\n"
        "      update_frequency: 1.0\n      robot_radius: 0.2\n"
        "      inflation_layer:\n        plugin: nav2_costmap_2d::InflationLayer\n"
        "        inflation_radius: 0.7\n        inflate_unknown: false\n"
    )
    p = from_yaml(text)
    assert p.costmap.inflation_radius == 0.7 and p.robot.robot_radius == 0.2
    with pytest.raises(ParameterError, match="inflation_layer: unknown key 'inflation_radus'"):
        from_yaml(text.replace("inflation_radius", "inflation_radus"))
    clash = text + "apf_local:\n  ros__parameters:\n    robot_radius: 0.3\n"
    with pytest.raises(ParameterError, match="given twice with different values"):
        from_yaml(clash)


def test_ros2_nav2_obstacle_layer_block_is_read_and_checked() -> None:
    """Nav2's ObstacleLayer as nav2_params.yaml writes it: the layer's keys and its listed
    observation source's are read; Nav2 keys we do not model are ignored; typos refused."""
    text = (
        "global_costmap:\n  global_costmap:\n    ros__parameters:\n"
        "      obstacle_layer:\n        plugin: nav2_costmap_2d::ObstacleLayer\n"
        "        enabled: true\n        combination_method: 0\n"
        "        observation_sources: scan\n        scan:\n          topic: /scan\n"
        "          max_obstacle_height: 2.0\n          clearing: true\n"
        "          marking: true\n          data_type: LaserScan\n"
        "          raytrace_max_range: 3.0\n          obstacle_max_range: 2.5\n"
    )
    p = from_yaml(text)
    assert p.obstacle_layer.use_obstacle_layer is True
    assert p.obstacle_layer.combination_method == 0
    assert p.obstacle_layer.obstacle_max_range == 2.5
    assert p.obstacle_layer.raytrace_max_range == 3.0
    with pytest.raises(ParameterError, match="scan: unknown key 'obstacle_max_rang'"):
        from_yaml(text.replace("obstacle_max_range", "obstacle_max_rang"))
    with pytest.raises(ParameterError, match="obstacle_layer: unknown key 'enabeld'"):
        from_yaml(text.replace("enabled", "enabeld"))
    # our own ROS 2 export reads back to the same parameters
    q = with_values(
        Params(), {"obstacle_layer.use_obstacle_layer": True, "raytrace_max_range": 4.0}
    )
    assert from_yaml(to_yaml(q, layout="ros2")) == q

"""The parameters as YAML: nested ``{node: {key: value}}`` mappings in two layouts, and the
README's parameter table.

* ROS 1 rosparam: ``{astar_global: {...}, inflation_layer: {...}, apf_local: {...}}``, loaded
  with ``<rosparam command="load" file=...>``;
* ROS 2: ``{astar_global: {ros__parameters: {...}}, ...}``, plus the parameters whose names
  are Nav2's nested the way Nav2 reads them (:data:`NAV2_COSTMAP`): ``global_costmap:
  global_costmap: ros__parameters:`` with the footprint (``robot_radius``, ``footprint``,
  ``footprint_padding``), ``plugins: [static_layer, obstacle_layer, inflation_layer]``,
  ``obstacle_layer: {plugin: nav2_costmap_2d::ObstacleLayer, enabled, ..., observation_sources:
  scan, scan: {marking, clearing, obstacle_max_range, ...}}`` (:data:`NAV2_OBSTACLE`,
  :data:`NAV2_OBSTACLE_SOURCE`) and ``inflation_layer: {plugin:
  nav2_costmap_2d::InflationLayer, enabled, inflation_radius, cost_scaling_factor}`` (what a
  Nav2 user pastes into nav2_params.yaml). Our own nodes' blocks keep every other key
  (``astar_global``, ``apf_local`` are this project's nodes; ``inflation_layer`` keeps the
  keys Nav2 has no such name for: ``safety_margin``, ``lethal_threshold``, ``unknown_mode``;
  ``obstacle_layer`` its update rate, unknown tracking and rolling window).

The file a robot loads has those three nodes only (:func:`to_yaml`'s default). The
simulation-only settings (laser model, time limit, seed) form a fourth block, ``simulation:``,
written on request (``simulation=True``: the ROS simulated robot's launch, scenarios).
Loading accepts both layouts, a subset of nodes and keys, the old node name ``sim_robot:``
and the old keys of :data:`planner.config.names.RENAMED_KEYS` (and ``dt``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import yaml

from planner.config.names import NAMES
from planner.config.spec import NODES, ROBOT_NODES
from planner.config.tree import INFOS, ParamInfo, Params
from planner.config.values import with_values
from planner.errors import ParameterError
from planner.fileio import load_yaml, short_repr

Layout = Literal["ros1", "ros2"]

#: Nav2 ``global_costmap`` parameters with exactly our names: Nav2 key -> our canonical name.
#: Costmap level (nav2_costmap_2d::Costmap2DROS) and the InflationLayer plugin's keys.
NAV2_COSTMAP: dict[str, str] = {
    "robot_radius": "apf_local.robot_radius",
    "footprint": "apf_local.footprint",
    "footprint_padding": "apf_local.footprint_padding",
}
NAV2_INFLATION: dict[str, str] = {
    "enabled": "inflation_layer.enabled",
    "inflation_radius": "inflation_layer.inflation_radius",
    "cost_scaling_factor": "inflation_layer.cost_scaling_factor",
}
#: Nav2 ObstacleLayer keys with our names: the layer's own, and its laser source's.
NAV2_OBSTACLE: dict[str, str] = {
    "enabled": "obstacle_layer.use_obstacle_layer",
    "footprint_clearing_enabled": "obstacle_layer.footprint_clearing_enabled",
    "combination_method": "obstacle_layer.combination_method",
}
NAV2_OBSTACLE_SOURCE: dict[str, str] = {
    "marking": "obstacle_layer.marking",
    "clearing": "obstacle_layer.clearing",
    "obstacle_max_range": "obstacle_layer.obstacle_max_range",
    "obstacle_min_range": "obstacle_layer.obstacle_min_range",
    "raytrace_max_range": "obstacle_layer.raytrace_max_range",
    "raytrace_min_range": "obstacle_layer.raytrace_min_range",
    "inf_is_valid": "obstacle_layer.inf_is_valid",
}
#: The one observation source we write (our laser), as Nav2 configures a LaserScan source.
NAV2_SCAN_SOURCE = "scan"
NAV2_OBSTACLE_PLUGIN = "nav2_costmap_2d::ObstacleLayer"
#: Nav2 ObstacleLayer / source keys we read from a pasted block but do not model (ignored).
_NAV2_OBSTACLE_OTHER = frozenset(
    {"plugin", "observation_sources", "min_obstacle_height", "max_obstacle_height"}
)
_NAV2_SOURCE_OTHER = frozenset(
    {
        "topic",
        "sensor_frame",
        "data_type",
        "observation_persistence",
        "expected_update_rate",
        "min_obstacle_height",
        "max_obstacle_height",
    }
)
NAV2_INFLATION_PLUGIN = "nav2_costmap_2d::InflationLayer"
NAV2_STATIC_PLUGIN = "nav2_costmap_2d::StaticLayer"
#: Nav2 InflationLayer keys we read from a pasted block but do not model (ignored).
_NAV2_INFLATION_OTHER = frozenset({"plugin", "inflate_unknown", "inflate_around_unknown"})


def _by_node() -> dict[str, dict[str, ParamInfo]]:
    out: dict[str, dict[str, ParamInfo]] = {n: {} for n in NODES}
    for info in INFOS:
        out[info.node][info.name] = info
    return out


_NODE_KEYS = _by_node()


def _as_kind(info: ParamInfo, value: Any) -> Any:
    kind = info.spec.kind
    if kind is float and isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    if kind is int and isinstance(value, float) and value == int(value):
        return int(value)
    return value


def to_nested(
    params: Params, *, layout: Layout = "ros1", simulation: bool = True
) -> dict[str, Any]:
    """The parameters as a nested mapping: every node, or without ``simulation`` only the
    nodes a robot loads (see the module doc)."""
    out: dict[str, Any] = {}
    values: dict[str, Any] = {}
    for node in NODES if simulation else ROBOT_NODES:
        keys = _NODE_KEYS[node]
        # Write by the declared type: floats always with a decimal point, ints as ints.
        body = {
            name: _as_kind(info, getattr(getattr(params, info.section), info.name))
            for name, info in keys.items()
        }
        values.update({f"{node}.{k}": v for k, v in body.items()})
        if layout == "ros2" and node in ("inflation_layer", "obstacle_layer"):
            # the keys Nav2 names the same live in global_costmap (below), not twice
            nested = (
                *NAV2_INFLATION.values(),
                *NAV2_OBSTACLE.values(),
                *NAV2_OBSTACLE_SOURCE.values(),
            )
            nav2_names = {p.split(".", 1)[1] for p in nested if p.startswith(f"{node}.")}
            body = {k: v for k, v in body.items() if k not in nav2_names}
        out[node] = {"ros__parameters": body} if layout == "ros2" else body
    if layout == "ros2":
        costmap: dict[str, Any] = {k: values[p] for k, p in NAV2_COSTMAP.items()}
        costmap["plugins"] = ["static_layer", "obstacle_layer", "inflation_layer"]
        costmap["static_layer"] = {"plugin": NAV2_STATIC_PLUGIN}
        costmap["obstacle_layer"] = {
            "plugin": NAV2_OBSTACLE_PLUGIN,
            **{k: values[p] for k, p in NAV2_OBSTACLE.items()},
            "observation_sources": NAV2_SCAN_SOURCE,
            NAV2_SCAN_SOURCE: {
                "topic": "/scan",
                "data_type": "LaserScan",
                **{k: values[p] for k, p in NAV2_OBSTACLE_SOURCE.items()},
            },
        }
        costmap["inflation_layer"] = {
            "plugin": NAV2_INFLATION_PLUGIN,
            **{k: values[p] for k, p in NAV2_INFLATION.items()},
        }
        out = {"global_costmap": {"global_costmap": {"ros__parameters": costmap}}, **out}
    return out


def _nav2_costmap_overrides(body: Any, source: str) -> list[tuple[str, str, Any]]:
    """``global_costmap:`` as Nav2 nests it -> ``[(where, canonical name, value)]`` for the
    keys with our names; Nav2's other costmap keys are ignored (we do not model them)."""
    where = "global_costmap"
    if isinstance(body, Mapping) and "global_costmap" in body:
        body, where = body["global_costmap"], "global_costmap/global_costmap"
    if isinstance(body, Mapping) and "ros__parameters" in body:
        body = body["ros__parameters"]
    if body is None:
        return []
    if not isinstance(body, Mapping):
        raise ParameterError(f"{_at(source)}{where} must be a mapping of parameters")
    out = [(f"{where}/{k}", NAV2_COSTMAP[k], v) for k, v in body.items() if k in NAV2_COSTMAP]
    layer = body.get("inflation_layer")
    if layer is not None:
        if not isinstance(layer, Mapping):
            raise ParameterError(f"{_at(source)}{where}/inflation_layer must be a mapping")
        out += _nav2_keys(
            layer,
            NAV2_INFLATION,
            _NAV2_INFLATION_OTHER,
            f"{where}/inflation_layer",
            source,
            "InflationLayer",
        )
    out.extend(
        _nav2_obstacle_overrides(body.get("obstacle_layer"), f"{where}/obstacle_layer", source)
    )
    return out


def _nav2_keys(
    body: Mapping[str, Any],
    table: Mapping[str, str],
    other: Any,
    where: str,
    source: str,
    what: str,
) -> list[tuple[str, str, Any]]:
    """The keys of one pasted Nav2 block that ``table`` maps to canonical names ->
    ``[(where/key, canonical name, value)]``; keys in ``other`` (Nav2's, not modelled) are
    ignored, any other key is refused as a typo naming ``what``'s known keys."""
    out: list[tuple[str, str, Any]] = []
    for k, v in body.items():
        if k in table:
            out.append((f"{where}/{k}", table[k], v))
        elif k not in other:
            known = ", ".join((*table, *sorted(other)))
            raise ParameterError(
                f"{_at(source)}{where}: unknown key {short_repr(k)} (Nav2's {what} keys: {known})"
            )
    return out


def _nav2_obstacle_overrides(layer: Any, where: str, source: str) -> list[tuple[str, str, Any]]:
    """A pasted Nav2 ``obstacle_layer`` block (the layer's keys and those of the sources its
    ``observation_sources`` lists) -> ``[(where, canonical name, value)]``; Nav2 keys we do
    not model are ignored, others refused (a typo)."""
    if layer is None:
        return []
    if not isinstance(layer, Mapping):
        raise ParameterError(f"{_at(source)}{where} must be a mapping")
    raw_sources = layer.get("observation_sources", "")
    if not isinstance(raw_sources, str):
        raise ParameterError(f"{_at(source)}{where}/observation_sources must be a string")
    sources = raw_sources.split()
    out: list[tuple[str, str, Any]] = []
    for k, v in layer.items():
        if k in NAV2_OBSTACLE:
            out.append((f"{where}/{k}", NAV2_OBSTACLE[k], v))
        elif k in sources:
            if not isinstance(v, Mapping):
                raise ParameterError(f"{_at(source)}{where}/{k} must be a mapping")
            out += _nav2_keys(
                v,
                NAV2_OBSTACLE_SOURCE,
                _NAV2_SOURCE_OTHER,
                f"{where}/{k}",
                source,
                "observation source",
            )
        elif k not in _NAV2_OBSTACLE_OTHER:
            known = ", ".join((*NAV2_OBSTACLE, *sorted(_NAV2_OBSTACLE_OTHER), *sources))
            raise ParameterError(
                f"{_at(source)}{where}: unknown key {short_repr(k)} "
                f"(Nav2's ObstacleLayer keys: {known})"
            )
    return out


class _FloatDumper(yaml.SafeDumper):
    pass


def _repr_float(dumper: yaml.SafeDumper, value: float) -> yaml.Node:
    text = repr(float(value))
    if "e" in text or "E" in text:
        text = f"{value:.17g}"
        if "." not in text.split("e")[0]:
            mant, _, exp = text.partition("e")
            text = f"{mant}.0e{exp}" if exp else f"{mant}.0"
    elif "." not in text and "inf" not in text and "nan" not in text:
        text += ".0"
    return dumper.represent_scalar("tag:yaml.org,2002:float", text)


_FloatDumper.add_representer(float, _repr_float)


def dump_yaml(data: Any) -> str:
    """``data`` as block YAML in insertion order, floats always with a decimal point."""
    return yaml.dump(data, Dumper=_FloatDumper, sort_keys=False, default_flow_style=False)


def to_yaml(
    params: Params,
    *,
    layout: Layout = "ros1",
    header: str | None = None,
    simulation: bool = False,
) -> str:
    """The file a robot loads (astar_global, inflation_layer, apf_local), as ROS 1 or ROS 2
    parameter YAML; ``simulation=True`` adds the ``simulation:`` block."""
    text = dump_yaml(to_nested(params, layout=layout, simulation=simulation))
    lines = []
    if header:
        lines += [f"# {h}" if h else "#" for h in header.splitlines()]
    return "\n".join(lines + [text]) if lines else text


def _at(source: str) -> str:
    return f"{source}: " if source else ""


def overrides_from_nested(data: Any, *, source: str = "<yaml>") -> dict[str, Any]:
    """Parse a ROS 1 or ROS 2 nested mapping into ``{node.key: value}`` overrides (canonical
    names; old keys renamed, ``dt`` converted to ``controller_frequency``).

    Accepts a subset of nodes/keys. Raises :class:`ParameterError` naming unknown nodes or keys
    (with a suggestion) and a parameter given twice with two values (``sim_robot:`` and
    ``simulation:``, an old and a new key).
    """
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ParameterError(
            f"{_at(source)}parameters must be a mapping of node names, got {type(data).__name__}"
        )
    out: dict[str, Any] = {}
    given: dict[str, str] = {}
    for raw_node, raw_body in data.items():
        if str(raw_node) == "global_costmap":
            for where, path, value in _nav2_costmap_overrides(raw_body, source):
                r = NAMES.resolve(path)
                v = r.convert(value) if r.convert is not None else value
                if path in out and out[path] != v:
                    raise ParameterError(
                        f"{_at(source)}{path} is given twice with different values: "
                        f"{given[path]} = {short_repr(out[path])} and {where} = {short_repr(v)}"
                    )
                out[path] = v
                given[path] = where
            continue
        try:
            node = NAMES.node_of(str(raw_node))
        except ParameterError as exc:
            raise ParameterError(f"{_at(source)}{exc}") from None
        body = raw_body
        if isinstance(body, Mapping) and "ros__parameters" in body:
            if len(body) != 1:
                extra = [k for k in body if k != "ros__parameters"]
                raise ParameterError(
                    f"{_at(source)}{raw_node}: unexpected keys beside ros__parameters: "
                    f"{short_repr(extra)}"
                )
            body = body["ros__parameters"]
        if body is None:
            continue
        if not isinstance(body, Mapping):
            raise ParameterError(
                f"{_at(source)}{short_repr(raw_node)} must be a mapping of parameters"
            )
        for key, value in body.items():
            try:
                r = NAMES.resolve_in_node(node, str(key))
                v = r.convert(value) if r.convert is not None else value
            except ParameterError as exc:
                raise ParameterError(f"{_at(source)}{exc}") from None
            where = f"{raw_node}/{key}"
            path = r.info.path
            if path in out and out[path] != v:
                raise ParameterError(
                    f"{_at(source)}{path} is given twice with different values: "
                    f"{given[path]} = {short_repr(out[path])} and {where} = {short_repr(v)}"
                )
            out[path] = v
            given[path] = where
    return out


def from_nested(data: Any, *, base: Params | None = None, source: str = "<yaml>") -> Params:
    """Apply a nested mapping (either layout) over ``base`` (defaults) and validate."""
    overrides = overrides_from_nested(data, source=source)
    try:
        return with_values(base or Params(), overrides)
    except ParameterError as exc:
        raise ParameterError(f"{_at(source)}{exc}") from None


def from_yaml(text: str | bytes, *, base: Params | None = None, source: str = "<yaml>") -> Params:
    """Load parameter YAML in either layout; clear errors for bad YAML or keys."""
    data = load_yaml(text, source=source, error=ParameterError)
    return from_nested(data, base=base, source=source)


#: The largest parameter file read from disk.
MAX_PARAMS_FILE_BYTES = 1_000_000


def overrides_from_file(path: str) -> dict[str, Any]:
    """The ``{node.key: value}`` overrides of a ROS 1 / ROS 2 parameter YAML file (e.g. the
    studio's export); raises :class:`ParameterError` naming the file."""
    from planner.fileio import read_bytes_limited

    raw = read_bytes_limited(
        path, limit=MAX_PARAMS_FILE_BYTES, what="parameter file", error=ParameterError
    )
    data = load_yaml(raw, source=str(path), error=ParameterError)
    return overrides_from_nested(data, source=str(path))


def _num(info: ParamInfo, x: float) -> str:
    return str(int(x)) if info.spec.kind is int else f"{x:g}"


def markdown_table() -> str:
    """A Markdown table of every parameter under its canonical name, node by node as in the
    YAML (for the README)."""
    rows = [
        "| parameter | default | unit | range | what it does |",
        "|---|---|---|---|---|",
    ]
    for info in sorted(INFOS, key=lambda i: NODES.index(i.node)):
        s = info.spec
        if s.choices:
            rng = "/".join(str(c) for c in s.choices)
        elif s.min is not None and s.max is not None:
            rng = f"{_num(info, s.min)} - {_num(info, s.max)}"
        else:
            rng = ""
        rows.append(f"| `{info.path}` | {s.default!r} | {s.unit} | {rng} | {s.doc} |")
    return "\n".join(rows)

"""The parameters as YAML: nested ``{node: {key: value}}`` mappings in two layouts, and the
README's parameter table.

* ROS 1 rosparam: ``{astar_global: {...}, inflation_layer: {...}, apf_local: {...}}``, loaded
  with ``<rosparam command="load" file=...>``;
* ROS 2: ``{astar_global: {ros__parameters: {...}}, ...}``.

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
    for node in NODES if simulation else ROBOT_NODES:
        keys = _NODE_KEYS[node]
        # Write by the declared type: floats always with a decimal point, ints as ints.
        body = {
            name: _as_kind(info, getattr(getattr(params, info.section), info.name))
            for name, info in keys.items()
        }
        out[node] = {"ros__parameters": body} if layout == "ros2" else body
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

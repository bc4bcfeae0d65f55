"""The one parameter tree: every tunable of the stack, declared once, under one name.

Each field carries its default, bounds, slider step, unit, a one-line doc and the YAML node
it belongs to. That single declaration drives validation, the studio's sliders (grouped by
node, label = YAML key), the CLI's ``--set node.key=value``, sweeps, scenario overrides and
the ROS YAML export, all under the parameter's canonical name ``node.key``
(``apf_local.att_gain``); old names stay accepted as aliases (see :mod:`planner.config.names`).

This module gathers the package's names; the code lives in one module per idea:

* :mod:`planner.config.spec` - :class:`ParamSpec`, :func:`param`, the node names;
* :mod:`planner.config.sections` - the section dataclasses (every field declared once);
* :mod:`planner.config.tree` - :class:`Params`, :class:`ParamInfo`, the leaves in order;
* :mod:`planner.config.names` - canonical names, aliases, the resolver, "did you mean";
* :mod:`planner.config.values` - coercion, checks, validation, ``with_values``;
* :mod:`planner.config.yaml_io` - the YAML layouts and the README table.

Example::

    p = default_params()
    p = with_value(p, "apf_local.att_gain", 2.0)      # or "att_gain", "local_planner.att_gain"
    text = to_yaml(p, layout="ros2")                  # the robot's file (no simulation block)
    assert from_yaml(text) == p
"""

from __future__ import annotations

from planner.config.names import (
    ALIASES,
    NAMES,
    NODE_ALIASES,
    RENAMED_KEYS,
    NameTable,
    Resolved,
    canonical_name,
    did_you_mean,
    param_info,
    period_to_frequency,
    resolve,
    resolve_name,
)
from planner.config.sections import (
    CostmapParams,
    GlobalPlannerParams,
    LaserParams,
    LocalPlannerParams,
    RecoveryParams,
    RobotParams,
    SimulationParams,
)
from planner.config.spec import (
    NODE_GLOBAL,
    NODE_INFLATION,
    NODE_LOCAL,
    NODE_OBSTACLE,
    NODE_SIM,
    NODES,
    ROBOT_NODES,
    ParamSpec,
    param,
)
from planner.config.tree import (
    BY_ATTR,
    INFOS,
    SECTION_NODES,
    ParamInfo,
    Params,
    changed_sections,
    default_params,
    iter_params,
)
from planner.config.values import (
    check_value,
    checked_value,
    coerce_value,
    get_value,
    resolve_value,
    validate,
    validation_errors,
    with_value,
    with_values,
)
from planner.config.yaml_io import (
    Layout,
    dump_yaml,
    from_nested,
    from_yaml,
    markdown_table,
    overrides_from_nested,
    to_nested,
    to_yaml,
)

__all__ = [
    "ALIASES",
    "BY_ATTR",
    "INFOS",
    "NAMES",
    "NODES",
    "NODE_ALIASES",
    "NODE_GLOBAL",
    "NODE_INFLATION",
    "NODE_OBSTACLE",
    "NODE_LOCAL",
    "NODE_SIM",
    "RENAMED_KEYS",
    "ROBOT_NODES",
    "SECTION_NODES",
    "CostmapParams",
    "GlobalPlannerParams",
    "LaserParams",
    "Layout",
    "LocalPlannerParams",
    "NameTable",
    "ParamInfo",
    "ParamSpec",
    "Params",
    "RecoveryParams",
    "Resolved",
    "RobotParams",
    "SimulationParams",
    "canonical_name",
    "changed_sections",
    "check_value",
    "checked_value",
    "coerce_value",
    "default_params",
    "did_you_mean",
    "dump_yaml",
    "from_nested",
    "from_yaml",
    "get_value",
    "iter_params",
    "markdown_table",
    "overrides_from_nested",
    "param",
    "param_info",
    "period_to_frequency",
    "resolve",
    "resolve_name",
    "resolve_value",
    "to_nested",
    "to_yaml",
    "validate",
    "validation_errors",
    "with_value",
    "with_values",
]

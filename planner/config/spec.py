"""One parameter's declaration (:class:`ParamSpec`, :func:`param`) and the YAML nodes.

A parameter is a dataclass field declared with :func:`param`: default, doc, unit, bounds,
slider step, choices and (when it differs from its section's) the node it belongs to. The
node is the top-level key of the exported YAML and, on ROS, the namespace the value lives in
(``/apf_local/att_gain``); ``node.key`` is the parameter's one user-facing name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

NODE_GLOBAL = "astar_global"
NODE_INFLATION = "inflation_layer"
#: The laser obstacle layer of the global costmap (read by astar_global).
NODE_OBSTACLE = "obstacle_layer"
NODE_LOCAL = "apf_local"
#: Simulation-only settings (laser model, time limit, seed): never in the file a robot loads.
NODE_SIM = "simulation"
NODES = (NODE_GLOBAL, NODE_INFLATION, NODE_OBSTACLE, NODE_LOCAL, NODE_SIM)
#: The nodes of the file a robot loads.
ROBOT_NODES = (NODE_GLOBAL, NODE_INFLATION, NODE_OBSTACLE, NODE_LOCAL)


@dataclass(frozen=True)
class ParamSpec:
    """Metadata of one parameter: default, bounds (inclusive), step, unit, doc, node."""

    default: Any
    doc: str
    unit: str = ""
    min: float | None = None
    max: float | None = None
    step: float | None = None
    choices: tuple[Any, ...] | None = None
    node: str | None = None
    #: For a structured value kept as a string (``footprint``): ``parse(value, name)`` turns
    #: any accepted form into the canonical string, or raises ParameterError naming ``name``.
    parse: Callable[[Any, str], str] | None = None

    @property
    def kind(self) -> type:
        return type(self.default)


def param(
    default: Any,
    *,
    doc: str,
    unit: str = "",
    min: float | None = None,  # noqa: A002 - mirrors the slider vocabulary
    max: float | None = None,  # noqa: A002
    step: float | None = None,
    choices: tuple[Any, ...] | None = None,
    node: str | None = None,
    parse: Callable[[Any, str], str] | None = None,
) -> Any:
    """Declare a parameter field (see :class:`ParamSpec` for the metadata)."""
    return field(
        default=default,
        metadata={
            "spec": ParamSpec(
                default=default,
                doc=doc,
                unit=unit,
                min=min,
                max=max,
                step=step,
                choices=choices,
                node=node,
                parse=parse,
            )
        },
    )

"""The parameter tree: :class:`Params` (one field per section) and its leaves.

Sections are the Python side (``params.local_planner.att_gain``); each field belongs to a
YAML node (``apf_local``), and ``node.key`` is its user-facing name (:attr:`ParamInfo.path`).
Several sections share a node (``apf_local`` holds the local planner, recovery and robot
sections; ``simulation`` the laser and simulation sections), so keys are unique per node.
Values change with ``dataclasses.replace`` or :func:`planner.config.values.with_values`;
comparing sections (``old.costmap != new.costmap``) tells what to recompute.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass, field

from planner.config.sections import (
    CostmapParams,
    GlobalPlannerParams,
    LaserParams,
    LocalPlannerParams,
    ObstacleLayerParams,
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
    ParamSpec,
)


@dataclass(frozen=True)
class Params:
    """The whole tree."""

    global_planner: GlobalPlannerParams = field(default_factory=GlobalPlannerParams)
    costmap: CostmapParams = field(default_factory=CostmapParams)
    obstacle_layer: ObstacleLayerParams = field(default_factory=ObstacleLayerParams)
    local_planner: LocalPlannerParams = field(default_factory=LocalPlannerParams)
    recovery: RecoveryParams = field(default_factory=RecoveryParams)
    robot: RobotParams = field(default_factory=RobotParams)
    laser: LaserParams = field(default_factory=LaserParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)


#: The node of each section's fields (a field's ``node`` overrides it).
SECTION_NODES: dict[str, str] = {
    "global_planner": NODE_GLOBAL,
    "costmap": NODE_INFLATION,
    "obstacle_layer": NODE_OBSTACLE,
    "local_planner": NODE_LOCAL,
    "recovery": NODE_LOCAL,
    "robot": NODE_LOCAL,
    "laser": NODE_SIM,
    "simulation": NODE_SIM,
}


@dataclass(frozen=True)
class ParamInfo:
    """One leaf of the tree: its section and field (Python), its node and spec."""

    section: str
    name: str
    spec: ParamSpec
    node: str

    @property
    def path(self) -> str:
        """The name a user sees everywhere: ``node.key`` (``apf_local.att_gain``)."""
        return f"{self.node}.{self.name}"

    @property
    def key(self) -> str:
        """The YAML key inside its node (the field name)."""
        return self.name

    @property
    def attr(self) -> str:
        """The attribute path in :class:`Params` (``local_planner.att_gain``)."""
        return f"{self.section}.{self.name}"


def default_params() -> Params:
    return Params()


def _infos() -> tuple[ParamInfo, ...]:
    out = []
    seen: set[str] = set()
    for sec in dataclasses.fields(Params):
        sec_type = sec.default_factory
        for f in dataclasses.fields(sec_type):  # type: ignore[arg-type]
            spec: ParamSpec = f.metadata["spec"]
            info = ParamInfo(sec.name, f.name, spec, spec.node or SECTION_NODES[sec.name])
            if info.node not in NODES:
                raise AssertionError(f"{info.attr}: unknown node {info.node}")
            if info.path in seen:
                raise AssertionError(f"duplicate key {info.name} in node {info.node}")
            seen.add(info.path)
            out.append(info)
    return tuple(out)


#: Every parameter in declaration order (nodes contiguous: astar_global, inflation_layer,
#: apf_local, simulation).
INFOS: tuple[ParamInfo, ...] = _infos()
#: ``section.name`` -> info (for code that knows the attribute).
BY_ATTR: dict[str, ParamInfo] = {i.attr: i for i in INFOS}


def iter_params() -> Iterator[ParamInfo]:
    """Every parameter in declaration order."""
    return iter(INFOS)


def changed_sections(old: Params, new: Params) -> set[str]:
    """Names of the sections whose values differ."""
    return {
        f.name for f in dataclasses.fields(Params) if getattr(old, f.name) != getattr(new, f.name)
    }

"""The one parameter tree: every tunable of the stack, declared once.

Each field carries its default, bounds, slider step, unit, a one-line doc and the ROS node it
belongs to. That single declaration drives validation, the studio's sliders (label = field
name = YAML key), the CLI's ``--set section.key=value``, scenario overrides and the ROS YAML
export. Values change with :func:`with_value` / ``dataclasses.replace``; comparing sections
(``old.costmap != new.costmap``) tells what to recompute.

YAML layouts (both load, both export; keys are the field names, Nav2 names where they exist):

* ROS 1 rosparam: ``{astar_global: {...}, inflation_layer: {...}, apf_local: {...},
  sim_robot: {...}}``, loaded with ``<rosparam command="load" file=...>``;
* ROS 2: ``{astar_global: {ros__parameters: {...}}, ...}``.

Example::

    p = default_params()
    p = with_value(p, "local_planner.att_gain", 2.0)
    text = to_yaml(p, layout="ros2")
    assert from_yaml(text) == p
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import yaml

from planner.errors import ParameterError
from planner.fileio import load_yaml

Layout = Literal["ros1", "ros2"]

NODE_GLOBAL = "astar_global"
NODE_INFLATION = "inflation_layer"
NODE_LOCAL = "apf_local"
NODE_SIM = "sim_robot"
NODES = (NODE_GLOBAL, NODE_INFLATION, NODE_LOCAL, NODE_SIM)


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
            )
        },
    )


@dataclass(frozen=True)
class ParamSpec:
    """Metadata of one parameter: default, bounds (inclusive), step, unit, doc, ROS node."""

    default: Any
    doc: str
    unit: str = ""
    min: float | None = None
    max: float | None = None
    step: float | None = None
    choices: tuple[Any, ...] | None = None
    node: str | None = None

    @property
    def kind(self) -> type:
        return type(self.default)


@dataclass(frozen=True)
class GlobalPlannerParams:
    """A* global planner (the seed's ``astar_global`` node)."""

    connectivity: int = param(8, doc="4 or 8 neighbours per cell", choices=(4, 8))
    weight: float = param(
        1.1,
        doc="heuristic weight; 1.0 is optimal, larger searches faster",
        min=1.0,
        max=5.0,
        step=0.05,
    )
    heuristic: str = param(
        "octile", doc="A* heuristic", choices=("octile", "euclidean", "manhattan")
    )
    allow_corner_cutting: bool = param(False, doc="allow diagonal steps past blocked corners")
    cost_travel_multiplier: float = param(
        2.0,
        doc="Smac 2D cost penalty: step*(1 + m*cost/252); 0 = geometric A*",
        min=0.0,
        max=10.0,
        step=0.1,
    )
    lethal_cost_threshold: int = param(
        253,
        doc="cells with cost >= this are impassable (253 = inscribed)",
        min=1,
        max=255,
        step=1,
    )
    allow_unknown: bool = param(False, doc="plan through unknown (255) cells")
    tolerance: float = param(
        0.25,
        doc="if the goal cell is blocked, use a free cell within this distance",
        unit="m",
        min=0.0,
        max=2.0,
        step=0.05,
    )
    start_tolerance: float = param(
        0.3,
        doc="if the robot stands in the inscribed zone, start from a free cell this near",
        unit="m",
        min=0.0,
        max=2.0,
        step=0.05,
    )
    simplify: bool = param(False, doc="line-of-sight shortcut of the path (never into walls)")
    max_planning_time: float = param(
        2.0,
        doc="give up planning after this long (0 = no limit)",
        unit="s",
        min=0.0,
        max=30.0,
        step=0.1,
    )
    min_replan_interval: float = param(
        1.5,
        doc="replan throttle: at most one replan per interval (fix 5)",
        unit="s",
        min=0.0,
        max=10.0,
        step=0.1,
    )
    replan_on_block: bool = param(
        True, doc="replan when the laser sees the remaining path blocked (fix 5)"
    )
    planner_frequency: float = param(
        0.0,
        doc="fixed-rate replanning (0 = only on events, as move_base)",
        unit="Hz",
        min=0.0,
        max=20.0,
        step=0.5,
    )
    blocked_path_horizon: float = param(
        2.0,
        doc="how far ahead along the path the blocked check looks",
        unit="m",
        min=0.1,
        max=20.0,
        step=0.1,
    )


@dataclass(frozen=True)
class CostmapParams:
    """Inflated costmap (costmap_2d ``inflation_layer``)."""

    enabled: bool = param(
        True,
        doc="plan on the inflated costmap (fix 3); off = raw walls only",
        node=NODE_INFLATION,
    )
    inflation_radius: float = param(
        0.55,
        doc="distance at which the inflated cost reaches 0",
        unit="m",
        min=0.0,
        max=3.0,
        step=0.05,
        node=NODE_INFLATION,
    )
    cost_scaling_factor: float = param(
        10.0,
        doc="exponential decay rate of the inflated cost",
        unit="1/m",
        min=0.0,
        max=50.0,
        step=0.5,
        node=NODE_INFLATION,
    )
    safety_margin: float = param(
        0.05,
        doc="added to the robot radius for the inscribed (impassable) zone",
        unit="m",
        min=0.0,
        max=1.0,
        step=0.01,
        node=NODE_INFLATION,
    )
    lethal_threshold: int = param(
        65,
        doc="occupancy (0-100) at or above which a map cell is lethal",
        min=1,
        max=100,
        step=1,
        node=NODE_INFLATION,
    )
    unknown_mode: str = param(
        "lethal",
        doc="unknown cells: keep as unknown (255), treat as lethal, or as free",
        choices=("unknown", "lethal", "free"),
        node=NODE_INFLATION,
    )


@dataclass(frozen=True)
class LocalPlannerParams:
    """APF local controller (the seed's ``apf_local`` node)."""

    controller_frequency: float = param(
        20.0,
        doc="control rate (move_base/Nav2 name); the simulator steps at 1/controller_frequency",
        unit="Hz",
        min=2.0,
        max=200.0,
        step=1.0,
    )
    att_gain: float = param(
        1.5,
        doc="attractive gain k_att towards the lookahead point",
        min=0.0,
        max=20.0,
        step=0.1,
    )
    rep_gain: float = param(8.0, doc="repulsive gain eta (Khatib)", min=0.0, max=100.0, step=0.5)
    rho0: float = param(
        0.45,
        doc="repulsion influence distance rho0 (from the robot's surface)",
        unit="m",
        min=0.05,
        max=3.0,
        step=0.01,
    )
    lookahead: float = param(
        0.5,
        doc="lookahead distance along the A* path",
        unit="m",
        min=0.05,
        max=5.0,
        step=0.05,
    )
    max_speed: float = param(
        0.25,
        doc="forward speed limit of the commands",
        unit="m/s",
        min=0.01,
        max=2.0,
        step=0.01,
    )
    adaptive_rho0: bool = param(
        True, doc="in passages narrower than 2 rho0, shrink rho0 to the planned clearance"
    )
    follow_path: bool = param(
        True, doc="attract to the path's lookahead point (fix 1); off = pure APF to the goal"
    )
    att_conic_distance: float = param(
        1.0,
        doc="beyond this distance the attraction stops growing (conic)",
        unit="m",
        min=0.05,
        max=10.0,
        step=0.05,
    )
    max_force: float = param(
        5.0, doc="clip the total force norm to this", min=0.1, max=100.0, step=0.1
    )
    goal_factor: str = param(
        "exp",
        doc="GNRON repulsion factor near the goal (fix 2)",
        choices=("off", "exp", "ge_cui"),
    )
    alpha_goal: float = param(
        4.0,
        doc="exp factor rate: rep *= 1 - exp(-alpha_goal d_goal^2)",
        unit="1/m^2",
        min=0.01,
        max=100.0,
        step=0.1,
    )
    ge_cui_n: float = param(
        2.0, doc="Ge-Cui exponent n: rep *= d_goal^n", min=0.5, max=5.0, step=0.1
    )
    final_approach_radius: float = param(
        0.15,
        doc="direct servo to the goal inside this radius (fix 2; 0 = off)",
        unit="m",
        min=0.0,
        max=1.0,
        step=0.01,
    )
    use_lowpass: bool = param(True, doc="low-pass filter the commands (fix 4)")
    alpha: float = param(
        0.4,
        doc="low-pass coefficient: out = a*target + (1-a)*prev",
        min=0.01,
        max=1.0,
        step=0.01,
    )
    use_pid: bool = param(True, doc="steer with the heading PID (fix 4); off = bang-bang")
    heading_kp: float = param(
        2.5, doc="heading PID proportional gain", unit="1/s", min=0.0, max=20.0, step=0.1
    )
    heading_ki: float = param(
        0.0, doc="heading PID integral gain", unit="1/s^2", min=0.0, max=10.0, step=0.05
    )
    heading_kd: float = param(0.15, doc="heading PID derivative gain", min=0.0, max=5.0, step=0.01)
    rotate_in_place_angle: float = param(
        0.785,
        doc="rotate in place when the heading error exceeds this",
        unit="rad",
        min=0.1,
        max=3.14,
        step=0.05,
    )
    xy_goal_tolerance: float = param(
        0.1,
        doc="goal checker: position tolerance (Nav2 name)",
        unit="m",
        min=0.01,
        max=1.0,
        step=0.01,
    )
    yaw_goal_tolerance: float = param(
        0.25,
        doc="goal checker: heading tolerance when the goal has a yaw",
        unit="rad",
        min=0.01,
        max=3.14,
        step=0.01,
    )

    @property
    def dt(self) -> float:
        """The control period, s (``1 / controller_frequency``)."""
        return 1.0 / self.controller_frequency


@dataclass(frozen=True)
class RecoveryParams:
    """Stuck detection and progress checking (part of ``apf_local``)."""

    stuck_detection: bool = param(True, doc="detect being stuck and force a replan (fix 1)")
    stuck_speed: float = param(
        0.05,
        doc="below this speed the robot may be stuck",
        unit="m/s",
        min=0.0,
        max=0.5,
        step=0.01,
    )
    stuck_time: float = param(
        2.0,
        doc="slow and without progress for this long = stuck",
        unit="s",
        min=0.1,
        max=30.0,
        step=0.1,
    )
    stuck_progress: float = param(
        0.1,
        doc="moving less than this during stuck_time counts as no progress",
        unit="m",
        min=0.0,
        max=2.0,
        step=0.01,
    )
    max_stuck_replans: int = param(
        8, doc="give up (status stuck) after this many stuck events", min=1, max=100, step=1
    )
    escape_lookahead_gain: float = param(
        2.0,
        doc="after a stuck event, multiply the lookahead by this for a while",
        min=1.0,
        max=10.0,
        step=0.1,
    )
    escape_rep_scale: float = param(
        0.3,
        doc="... and scale the repulsion by this, so the planned path leads the way out",
        min=0.0,
        max=1.0,
        step=0.05,
    )
    mark_traps: bool = param(
        True, doc="on a stuck event, mark the path just ahead as a virtual obstacle and replan"
    )
    trap_radius: float = param(
        0.25,
        doc="radius of each virtual obstacle marked at a trap",
        unit="m",
        min=0.05,
        max=2.0,
        step=0.05,
    )
    required_movement_radius: float = param(
        0.5, doc="progress checker: move this far ...", unit="m", min=0.01, max=5.0, step=0.05
    )
    movement_time_allowance: float = param(
        10.0,
        doc="... within this time (Nav2 progress checker)",
        unit="s",
        min=0.5,
        max=120.0,
        step=0.5,
    )


@dataclass(frozen=True)
class RobotParams:
    """Differential-drive robot (TurtleBot3 Burger-like)."""

    robot_radius: float = param(
        0.105, doc="circular footprint radius", unit="m", min=0.02, max=1.0, step=0.005
    )
    max_vel_x: float = param(
        0.26, doc="hardware forward speed limit", unit="m/s", min=0.01, max=3.0, step=0.01
    )
    min_vel_x: float = param(
        -0.1,
        doc="hardware reverse speed limit (negative)",
        unit="m/s",
        min=-2.0,
        max=0.0,
        step=0.01,
    )
    max_vel_theta: float = param(
        2.84, doc="hardware turn-rate limit", unit="rad/s", min=0.1, max=10.0, step=0.05
    )
    acc_lim_x: float = param(
        2.5, doc="linear acceleration limit", unit="m/s^2", min=0.05, max=20.0, step=0.05
    )
    decel_lim_x: float = param(
        2.5,
        doc="linear deceleration limit (magnitude)",
        unit="m/s^2",
        min=0.05,
        max=20.0,
        step=0.05,
    )
    acc_lim_theta: float = param(
        3.2, doc="angular acceleration limit", unit="rad/s^2", min=0.1, max=50.0, step=0.1
    )


@dataclass(frozen=True)
class LaserParams:
    """Simulated 2-D laser (an LDS-01-like scanner)."""

    num_beams: int = param(360, doc="beams per scan", min=8, max=2048, step=1, node=NODE_SIM)
    range_min: float = param(
        0.12, doc="closest valid range", unit="m", min=0.0, max=1.0, step=0.01, node=NODE_SIM
    )
    range_max: float = param(
        3.5, doc="farthest valid range", unit="m", min=0.5, max=30.0, step=0.1, node=NODE_SIM
    )
    noise_std: float = param(
        0.01,
        doc="Gaussian range noise (one seeded RNG)",
        unit="m",
        min=0.0,
        max=0.2,
        step=0.005,
        node=NODE_SIM,
    )


@dataclass(frozen=True)
class SimulationParams:
    """Simulator loop."""

    time_limit: float = param(
        120.0,
        doc="status timeout after this much simulated time",
        unit="s",
        min=1.0,
        max=3600.0,
        step=1.0,
        node=NODE_SIM,
    )
    seed: int = param(
        0, doc="seed of the one RNG (laser noise)", min=0, max=2**31 - 1, step=1, node=NODE_SIM
    )


@dataclass(frozen=True)
class Params:
    """The whole tree."""

    global_planner: GlobalPlannerParams = field(default_factory=GlobalPlannerParams)
    costmap: CostmapParams = field(default_factory=CostmapParams)
    local_planner: LocalPlannerParams = field(default_factory=LocalPlannerParams)
    recovery: RecoveryParams = field(default_factory=RecoveryParams)
    robot: RobotParams = field(default_factory=RobotParams)
    laser: LaserParams = field(default_factory=LaserParams)
    simulation: SimulationParams = field(default_factory=SimulationParams)


#: Default ROS node of each section (a field's ``node`` overrides it).
SECTION_NODES: dict[str, str] = {
    "global_planner": NODE_GLOBAL,
    "costmap": NODE_INFLATION,
    "local_planner": NODE_LOCAL,
    "recovery": NODE_LOCAL,
    "robot": NODE_LOCAL,
    "laser": NODE_SIM,
    "simulation": NODE_SIM,
}


@dataclass(frozen=True)
class ParamInfo:
    """One leaf of the tree, for UIs and docs."""

    section: str
    name: str
    spec: ParamSpec
    node: str

    @property
    def path(self) -> str:
        return f"{self.section}.{self.name}"


def default_params() -> Params:
    return Params()


def iter_params() -> Iterator[ParamInfo]:
    """Every parameter in declaration order."""
    for sec in dataclasses.fields(Params):
        sec_type = sec.default_factory
        for f in dataclasses.fields(sec_type):  # type: ignore[arg-type]
            spec: ParamSpec = f.metadata["spec"]
            yield ParamInfo(sec.name, f.name, spec, spec.node or SECTION_NODES[sec.name])


_INFOS: dict[str, ParamInfo] = {i.path: i for i in iter_params()}


def param_info(path: str) -> ParamInfo:
    """Look up ``section.name``; unknown paths get a "did you mean" error."""
    info = _INFOS.get(path)
    if info is None:
        raise ParameterError(f"unknown parameter {path!r}{did_you_mean(path, list(_INFOS))}")
    return info


def get_value(params: Params, path: str) -> Any:
    info = param_info(path)
    return getattr(getattr(params, info.section), info.name)


def did_you_mean(key: str, candidates: Sequence[str], *, n: int = 3) -> str:
    """`` (did you mean 'a', 'b'?)`` for the up to ``n`` candidates closest to ``key`` (for
    dotted names, by the last part when the whole name matches none), else ``""``."""
    candidates = list(candidates)
    close = difflib.get_close_matches(key, candidates, n=n, cutoff=0.6)
    if not close:
        short = [c.rsplit(".", 1)[-1] for c in candidates]
        tail = key.rsplit(".", 1)[-1]
        close = [candidates[short.index(m)] for m in difflib.get_close_matches(tail, short, n=n)]
    return f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""


def coerce_value(info: ParamInfo, value: Any) -> Any:
    """Convert ``value`` (a Python value or a CLI string) to the parameter's type, or raise."""
    spec = info.spec
    kind = spec.kind
    where = f"parameter {info.path}"
    if kind is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.strip().lower() in ("true", "1", "yes", "on"):
            return True
        if isinstance(value, str) and value.strip().lower() in ("false", "0", "no", "off"):
            return False
        if isinstance(value, int) and value in (0, 1):
            return bool(value)
        raise ParameterError(f"{where} must be true or false, got {value!r}")
    if kind is str:
        if not isinstance(value, str):
            raise ParameterError(
                f"{where} must be one of {list(spec.choices or ())}, got {value!r}"
            )
        return value.strip()
    if isinstance(value, bool):
        raise ParameterError(f"{where} must be a number, got {value!r}")
    try:
        num = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{where} must be a number, got {value!r}") from None
    if kind is int:
        if not math.isfinite(num) or num != int(num):
            raise ParameterError(f"{where} must be an integer, got {value!r}")
        return int(num)
    return num


def check_value(info: ParamInfo, value: Any) -> list[str]:
    """Problems with one already-coerced value (empty list if fine)."""
    spec = info.spec
    errs: list[str] = []
    where = f"{info.path}"
    if spec.choices is not None and value not in spec.choices:
        errs.append(f"{where} must be one of {list(spec.choices)}, got {value!r}")
        return errs
    if spec.kind is bool and not isinstance(value, bool):
        return [f"{where} must be true or false, got {value!r}"]
    if spec.kind in (int, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            return [f"{where} must be a number, got {value!r}"]
        if not math.isfinite(value):
            return [f"{where} must be a finite number, got {value!r}"]
        if spec.kind is int and value != int(value):
            return [f"{where} must be an integer, got {value!r}"]
        unit = f" {spec.unit}" if spec.unit else ""
        if spec.min is not None and value < spec.min:
            errs.append(f"{where} = {value:g}{unit} is below its minimum {spec.min:g}{unit}")
        if spec.max is not None and value > spec.max:
            errs.append(f"{where} = {value:g}{unit} is above its maximum {spec.max:g}{unit}")
    return errs


def checked_value(info: ParamInfo, value: Any) -> Any:
    """``value`` coerced to the parameter's type (:func:`coerce_value`) and within its bounds
    (:func:`check_value`).

    Raises:
        ParameterError: naming every problem.
    """
    v = coerce_value(info, value)
    errs = check_value(info, v)
    if errs:
        raise ParameterError("; ".join(errs))
    return v


def validation_errors(params: Params) -> list[str]:
    """Every problem in the tree: per field (type, NaN, bounds) and across fields."""
    errs: list[str] = []
    for info in iter_params():
        errs.extend(check_value(info, getattr(getattr(params, info.section), info.name)))
    if errs:
        return errs
    r = params.robot.robot_radius
    lp = params.local_planner
    if lp.rho0 <= 0.0:
        errs.append("local_planner.rho0 must be positive")
    if (
        params.costmap.enabled
        and params.costmap.inflation_radius < r + params.costmap.safety_margin
    ):
        errs.append(
            f"costmap.inflation_radius ({params.costmap.inflation_radius:g} m) must be at least "
            f"robot_radius + safety_margin ({r + params.costmap.safety_margin:g} m)"
        )
    if lp.max_speed > params.robot.max_vel_x:
        errs.append(
            f"local_planner.max_speed ({lp.max_speed:g} m/s) exceeds robot.max_vel_x "
            f"({params.robot.max_vel_x:g} m/s)"
        )
    if params.laser.range_min >= params.laser.range_max:
        errs.append("laser.range_min must be below laser.range_max")
    if lp.rho0 >= params.laser.range_max:
        errs.append(
            f"local_planner.rho0 ({lp.rho0:g} m) must be below laser.range_max "
            f"({params.laser.range_max:g} m) or the laser cannot see the repulsion zone"
        )
    return errs


def validate(params: Params) -> Params:
    """Return ``params`` if valid, else raise :class:`ParameterError` listing every problem."""
    errs = validation_errors(params)
    if errs:
        raise ParameterError("invalid parameters: " + "; ".join(errs))
    return params


def with_value(params: Params, path: str, value: Any, *, check: bool = True) -> Params:
    """A copy of ``params`` with one value changed (coerced, and validated with ``check``)."""
    return with_values(params, {path: value}, check=check)


def with_values(params: Params, values: Mapping[str, Any], *, check: bool = True) -> Params:
    """A copy of ``params`` with several ``section.name`` values changed."""
    by_section: dict[str, dict[str, Any]] = {}
    for path, value in values.items():
        info = param_info(path)
        by_section.setdefault(info.section, {})[info.name] = checked_value(info, value)
    changes = {
        sec: dataclasses.replace(getattr(params, sec), **vals) for sec, vals in by_section.items()
    }
    out = dataclasses.replace(params, **changes)
    return validate(out) if check else out


def changed_sections(old: Params, new: Params) -> set[str]:
    """Names of the sections whose values differ."""
    return {
        f.name for f in dataclasses.fields(Params) if getattr(old, f.name) != getattr(new, f.name)
    }


# --------------------------------------------------------------------------------------------
# YAML
# --------------------------------------------------------------------------------------------


def _by_node() -> dict[str, dict[str, ParamInfo]]:
    out: dict[str, dict[str, ParamInfo]] = {n: {} for n in NODES}
    for info in iter_params():
        if info.name in out[info.node]:
            raise AssertionError(f"duplicate key {info.name} in node {info.node}")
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


def to_nested(params: Params, *, layout: Layout = "ros1") -> dict[str, Any]:
    """The parameters as the nested mapping a robot loads (see the module doc)."""
    out: dict[str, Any] = {}
    for node, keys in _NODE_KEYS.items():
        body = {name: get_value(params, info.path) for name, info in keys.items()}
        # Write by the declared type: floats always with a decimal point, ints as ints.
        body = {k: _as_kind(keys[k], v) for k, v in body.items()}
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


def to_yaml(params: Params, *, layout: Layout = "ros1", header: str | None = None) -> str:
    """Serialise as ROS 1 or ROS 2 parameter YAML (floats always with a decimal point)."""
    text = yaml.dump(
        to_nested(params, layout=layout),
        Dumper=_FloatDumper,
        sort_keys=False,
        default_flow_style=False,
    )
    lines = []
    if header:
        lines += [f"# {h}" if h else "#" for h in header.splitlines()]
    return "\n".join(lines + [text]) if lines else text


def overrides_from_nested(data: Any, *, source: str = "<yaml>") -> dict[str, Any]:
    """Parse a ROS 1 or ROS 2 nested mapping into ``{section.name: value}`` overrides.

    Accepts a subset of nodes/keys. Raises :class:`ParameterError` naming unknown nodes or keys
    (with a suggestion).
    """
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ParameterError(
            f"{source}: parameters must be a mapping of node names, got {type(data).__name__}"
        )
    out: dict[str, Any] = {}
    for node, body in data.items():
        if node not in _NODE_KEYS:
            raise ParameterError(
                f"{source}: unknown node {node!r}{did_you_mean(str(node), list(_NODE_KEYS))}"
            )
        if isinstance(body, Mapping) and "ros__parameters" in body:
            if len(body) != 1:
                extra = [k for k in body if k != "ros__parameters"]
                raise ParameterError(
                    f"{source}: {node}: unexpected keys beside ros__parameters: {extra}"
                )
            body = body["ros__parameters"]
        if body is None:
            continue
        if not isinstance(body, Mapping):
            raise ParameterError(f"{source}: {node} must be a mapping of parameters")
        keys = _NODE_KEYS[node]
        for key, value in body.items():
            if key not in keys:
                raise ParameterError(
                    f"{source}: unknown parameter {node}/{key}{did_you_mean(str(key), list(keys))}"
                )
            out[keys[key].path] = value
    return out


def from_nested(data: Any, *, base: Params | None = None, source: str = "<yaml>") -> Params:
    """Apply a nested mapping (either layout) over ``base`` (defaults) and validate."""
    overrides = overrides_from_nested(data, source=source)
    try:
        return with_values(base or Params(), overrides)
    except ParameterError as exc:
        raise ParameterError(f"{source}: {exc}") from None


def from_yaml(text: str | bytes, *, base: Params | None = None, source: str = "<yaml>") -> Params:
    """Load parameter YAML in either layout; clear errors for bad YAML or keys."""
    data = load_yaml(text, source=source, error=ParameterError)
    return from_nested(data, base=base, source=source)


def markdown_table() -> str:
    """A Markdown table of every parameter (for the README)."""
    rows = [
        "| parameter | node | default | unit | range | what it does |",
        "|---|---|---|---|---|---|",
    ]
    for info in iter_params():
        s = info.spec
        rng = (
            "/".join(str(c) for c in s.choices)
            if s.choices
            else (f"{s.min:g} - {s.max:g}" if s.min is not None and s.max is not None else "")
        )
        rows.append(f"| `{info.path}` | {info.node} | {s.default!r} | {s.unit} | {rng} | {s.doc} |")
    return "\n".join(rows)

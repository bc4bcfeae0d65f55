"""Scenario files: a map, a start, a goal, parameter overrides, simulation settings (seed,
time limit, laser), dynamic obstacles.

Format (YAML; ``map`` is relative to the scenario file)::

    name: u_trap
    description: pure APF is trapped by the U; the hybrid goes round it
    map: ../u_trap.yaml
    start: [1.2, 3.0, 0.0]          # x, y, yaw (m, m, rad)
    goal: [6.6, 3.0]                # x, y  or  x, y, yaw
    simulation:                     # the simulation block: simulation.* parameters
      seed: 0                       # the one RNG (laser noise)
      time_limit: 90.0
    params:                         # same layout as the robot's parameter YAML
      apf_local: {att_gain: 1.5}
    dynamic_obstacles:
      - {radius: 0.2, waypoints: [[5, 0.5], [5, 2.5]], speed: 0.3, loop: false}

Older files stay readable: top-level ``seed:`` and ``time_limit:`` are read as
``simulation.seed`` / ``simulation.time_limit``, and ``params: {sim_robot: ...}`` (or
``params: {simulation: ...}``) as the simulation block. One setting given twice with two
values is an error naming both places. Saving writes the form above.

Example::

    sc = load_scenario("maps/scenarios/house.yaml")
    sim = sc.make_simulator()
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from planner.config.params import (
    NODE_SIM,
    Params,
    did_you_mean,
    overrides_from_nested,
    resolve_value,
    to_nested,
    with_values,
)
from planner.errors import MapLoadError, ParameterError, ScenarioError
from planner.fileio import load_yaml, write_text_atomic
from planner.types import Pose2D
from planner.world.maps import LoadedMap, load_map_yaml
from planner.world.obstacles import DynamicObstacleSpec

KEYS = (
    "name",
    "description",
    "map",
    "start",
    "goal",
    "simulation",
    "params",
    "dynamic_obstacles",
)
#: Old top-level keys, read as ``simulation.<key>``.
OLD_SIM_KEYS = ("seed", "time_limit")
MAX_SCENARIO_BYTES = 1_000_000


@dataclass(frozen=True, eq=False)
class Scenario:
    """A loaded scenario. ``params`` already include the file's overrides and simulation
    settings (seed, time limit, laser)."""

    name: str
    description: str
    map_path: Path
    map: LoadedMap
    start: Pose2D
    goal: tuple[float, ...]
    params: Params
    obstacles: tuple[DynamicObstacleSpec, ...]
    path: Path | None = None

    def make_simulator(self, *, params: Params | None = None, seed: int | None = None) -> Any:
        """A :class:`~planner.sim.simulator.Simulator` for this scenario (optionally other
        params/seed)."""
        from planner.sim.simulator import Simulator, with_seed

        p = params or self.params
        if seed is not None:
            p = with_seed(p, seed)
        return Simulator(
            self.map.grid, start=self.start, goal=self.goal, params=p, obstacles=self.obstacles
        )

    def with_changes(self, **kw: Any) -> Scenario:
        return replace(self, **kw)

    def to_dict(self, *, relative_to: Path | None = None) -> dict[str, Any]:
        """The scenario as a YAML-ready mapping (only parameters that differ from defaults)."""
        base = (
            relative_to
            if relative_to is not None
            else (self.path.parent if self.path else Path.cwd())
        )
        try:
            map_ref = os.path.relpath(self.map_path, base)
        except ValueError:
            map_ref = str(self.map_path)
        defaults = to_nested(Params())
        current = to_nested(self.params)
        overrides: dict[str, dict[str, Any]] = {}
        for node, body in current.items():
            diff = {k: v for k, v in body.items() if defaults[node][k] != v}
            if diff and node != NODE_SIM:
                overrides[node] = diff
        sim_body = current[NODE_SIM]
        simulation = {k: sim_body[k] for k in OLD_SIM_KEYS}  # always written
        simulation.update(
            {
                k: v
                for k, v in sim_body.items()
                if k not in simulation and defaults[NODE_SIM][k] != v
            }
        )
        out: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "map": map_ref,
            "start": [self.start.x, self.start.y, self.start.theta],
            "goal": [float(v) for v in self.goal],
            "simulation": simulation,
        }
        if overrides:
            out["params"] = overrides
        if self.obstacles:
            out["dynamic_obstacles"] = [
                {
                    "radius": o.radius,
                    "waypoints": [[float(x), float(y)] for x, y in o.waypoints],
                    "speed": o.speed,
                    "loop": o.loop,
                }
                for o in self.obstacles
            ]
        return out

    def to_yaml(self, *, relative_to: Path | None = None) -> str:
        return yaml.safe_dump(self.to_dict(relative_to=relative_to), sort_keys=False)


def _err(source: str, key: str, problem: str) -> ScenarioError:
    return ScenarioError(f"{source}: key '{key}': {problem}")


def _numbers(value: Any, source: str, key: str, sizes: tuple[int, ...]) -> tuple[float, ...]:
    shape = " or ".join(f"{n} numbers" for n in sizes)
    if not isinstance(value, list | tuple) or len(value) not in sizes:
        raise _err(source, key, f"expected a list of {shape}, got {value!r}")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise _err(source, key, f"expected finite numbers, got {value!r}")
        out.append(float(v))
    return tuple(out)


def _parameters(data: Mapping[str, Any], source: str, base: Params) -> Params:
    """``base`` with the scenario's ``params``, ``simulation`` block and old top-level
    ``seed``/``time_limit``; each problem names the scenario key it is under."""
    blocks: list[tuple[str, dict[str, Any]]] = []
    try:
        blocks.append(("params", overrides_from_nested(data.get("params"), source="")))
    except ParameterError as exc:
        raise _err(source, "params", str(exc)) from None
    if data.get("simulation") is not None:
        sim = data["simulation"]
        if not isinstance(sim, Mapping):
            raise _err(
                source, "simulation", "expected a mapping of simulation settings (seed, ...)"
            )
        try:
            blocks.append(("simulation", overrides_from_nested({NODE_SIM: sim}, source="")))
        except ParameterError as exc:
            raise _err(source, "simulation", str(exc)) from None
    blocks += [(k, {f"{NODE_SIM}.{k}": data[k]}) for k in OLD_SIM_KEYS if k in data]
    values: dict[str, Any] = {}
    where: dict[str, str] = {}
    for key, overrides in blocks:
        for name, raw in overrides.items():
            try:
                info, value = resolve_value(name, raw)
            except ParameterError as exc:
                raise _err(source, key, str(exc)) from None
            if info.path in values and values[info.path] != value:
                raise _err(
                    source,
                    key,
                    f"{info.path} is given twice with different values: "
                    f"{values[info.path]!r} under '{where[info.path]}' and {value!r} under '{key}'",
                )
            values[info.path] = value
            where[info.path] = key
    try:
        return with_values(base, values)
    except ParameterError as exc:  # a rule across fields
        keys = [k for k, overrides in blocks if overrides]
        raise _err(source, keys[0] if keys else "params", str(exc)) from None


def parse_scenario(
    data: Any, *, source: str, base_dir: Path, base_params: Params | None = None
) -> Scenario:
    """Build a :class:`Scenario` from a parsed mapping (``base_dir`` resolves ``map``)."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{source}: a scenario must be a mapping, got {type(data).__name__}")
    for key in data:
        if key not in KEYS and key not in OLD_SIM_KEYS:
            hint = did_you_mean(str(key), (*KEYS, *OLD_SIM_KEYS), n=1)
            raise _err(source, str(key), f"unknown key{hint}; known keys: {', '.join(KEYS)}")
    for key in ("map", "start", "goal"):
        if key not in data:
            raise _err(source, key, "missing")
    if not isinstance(data["map"], str) or not data["map"].strip():
        raise _err(source, "map", f"expected a path to a map YAML, got {data['map']!r}")
    map_path = (base_dir / data["map"]).resolve()
    try:
        loaded = load_map_yaml(map_path)
    except MapLoadError as exc:
        raise _err(source, "map", str(exc)) from None
    sx, sy, *rest = _numbers(data["start"], source, "start", (2, 3))
    start = Pose2D(sx, sy, rest[0] if rest else 0.0)
    goal = _numbers(data["goal"], source, "goal", (2, 3))
    geo = loaded.grid.geometry
    for key, (x, y) in (("start", (sx, sy)), ("goal", goal[:2])):
        if not bool(geo.contains_world((x, y))):
            raise _err(source, key, f"({x:g}, {y:g}) is outside the map {map_path.name}")
    params = _parameters(data, source, base_params or Params())
    obstacles = []
    raw_obs = data.get("dynamic_obstacles") or []
    if not isinstance(raw_obs, list):
        raise _err(source, "dynamic_obstacles", "expected a list of obstacles")
    for i, o in enumerate(raw_obs):
        key = f"dynamic_obstacles[{i}]"
        if not isinstance(o, Mapping):
            raise _err(source, key, "expected a mapping with radius, waypoints, speed, loop")
        unknown = set(o) - {"radius", "waypoints", "speed", "loop"}
        if unknown:
            raise _err(source, key, f"unknown keys {sorted(unknown)}")
        wps = o.get("waypoints")
        if not isinstance(wps, list) or not wps:
            raise _err(source, f"{key}.waypoints", "expected a non-empty list of [x, y]")
        pts = tuple(_numbers(w, source, f"{key}.waypoints", (2,)) for w in wps)
        try:
            obstacles.append(
                DynamicObstacleSpec(
                    radius=o.get("radius", 0.2),
                    waypoints=tuple((p[0], p[1]) for p in pts),
                    speed=o.get("speed", 0.3),
                    loop=bool(o.get("loop", True)),
                )
            )
        except (ValueError, TypeError) as exc:
            raise _err(source, key, str(exc)) from None
    name = str(data.get("name") or Path(source).stem)
    return Scenario(
        name=name,
        description=str(data.get("description") or ""),
        map_path=map_path,
        map=loaded,
        start=start,
        goal=goal,
        params=params,
        obstacles=tuple(obstacles),
    )


def load_scenario(path: str | os.PathLike[str], *, base_params: Params | None = None) -> Scenario:
    """Load a scenario YAML; every problem raises :class:`ScenarioError` naming the key."""
    p = Path(path)
    source = str(p)
    try:
        size = p.stat().st_size
        if size > MAX_SCENARIO_BYTES:
            raise ScenarioError(f"{source}: file is {size} bytes, more than {MAX_SCENARIO_BYTES}")
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{source}: no such scenario file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{source}: cannot read the file ({exc})") from None
    data = load_yaml(text, source=source, error=ScenarioError)
    sc = parse_scenario(data, source=source, base_dir=p.resolve().parent, base_params=base_params)
    return replace(sc, path=p.resolve())


def scenario_for_map(map_path: str | os.PathLike[str], *, params: Params | None = None) -> Scenario:
    """A scenario on a bare map: start and goal at the two free cells farthest apart along
    the map's main diagonal direction (deterministic)."""
    import numpy as np

    from planner.world.costmap import inflate

    p = Path(map_path).resolve()
    try:
        loaded = load_map_yaml(p)
    except MapLoadError as exc:
        raise ScenarioError(str(exc)) from None
    prm = params or Params()
    cm = inflate(
        loaded.grid,
        inscribed_radius=prm.robot.robot_radius + prm.costmap.safety_margin,
        inflation_radius=prm.costmap.inflation_radius,
        cost_scaling_factor=prm.costmap.cost_scaling_factor,
        unknown_mode="lethal",
    )
    from scipy import ndimage

    # Candidates: cells in the largest region the planner can traverse, with some clearance.
    passable = cm.cost < 253
    labels, n = ndimage.label(passable, structure=np.ones((3, 3)))
    if n == 0:
        raise ScenarioError(f"{p}: the map has no free space for a robot of this size")
    biggest = int(np.argmax(np.bincount(labels.ravel())[1:])) + 1
    region = labels == biggest
    roomy = region & (cm.distance >= prm.robot.robot_radius + 0.3)
    iy, ix = np.nonzero(roomy if roomy.any() else region)
    score = ix + iy
    a, b = int(np.argmin(score)), int(np.argmax(score))
    sxy = loaded.grid.grid_to_world(ix[a], iy[a])
    gxy = loaded.grid.grid_to_world(ix[b], iy[b])
    return Scenario(
        name=p.stem,
        description=f"map {p.name}",
        map_path=p,
        map=loaded,
        start=Pose2D(float(sxy[0]), float(sxy[1]), 0.0),
        goal=(float(gxy[0]), float(gxy[1])),
        params=prm,
        obstacles=(),
    )


def save_scenario(scenario: Scenario, path: str | os.PathLike[str]) -> Path:
    """Write a scenario YAML atomically (temp file in the same folder, then rename)."""
    target = Path(path).resolve()
    text = scenario.to_yaml(relative_to=target.parent)
    write_text_atomic(target, text)
    return target

"""Scenario files: a map, a start, a goal, parameter overrides, simulation settings (seed,
time limit, laser), dynamic obstacles.

Format (YAML; ``map`` is relative to the scenario file)::

    name: u_trap
    description: pure APF is trapped by the U; the hybrid goes round it
    map: ../u_trap.yaml
    map_semantics: ros1             # optional: ros1 | nav2-humble | nav2-jazzy (default)
    map_strict: true                # optional: refuse a map YAML the real loaders refuse
    start: [1.2, 3.0, 0.0]          # x, y, yaw (m, m, rad)
    goal: [6.6, 3.0]                # x, y  or  x, y, yaw
    simulation:                     # the simulation block: simulation.* parameters
      seed: 0                       # the one RNG (laser noise)
      time_limit: 90.0
    params:                         # same layout as the robot's parameter YAML
      apf_local: {att_gain: 1.5}
    dynamic_obstacles:
      - {radius: 0.2, waypoints: [[5, 0.5], [5, 2.5]], speed: 0.3, loop: false}
    robot: jackal                   # optional robot preset (planner.config.robot_presets):
                                    # footprint, limits, laser mount and its laser preset
    sensor: ust_10                  # optional laser preset (planner.config.sensor_presets);
                                    # the simulation/params blocks override its values

World != map (what the robot knows versus what it drives in)::

    world: ../house_door_closed.yaml  # the ground truth (default: the same as map)
    map: ../house.yaml                # what the robot knows: the same map, a stale one, or
                                      # none (mapless: simulation.mapless_fill free/unknown)
    unmapped_obstacles:               # static shapes in the world only the laser sees (m)
      - {shape: disc, center: [1.0, 0.5], radius: 0.25}
      - {shape: box, center: [2.0, 1.0], size: [0.6, 0.4], yaw: 0.3}
      - {shape: polygon, points: [[0, 0], [0.5, 0], [0.2, 0.4]]}

The world and the map share their resolution and must overlap; a shape must lie inside the
world; start and goal must lie inside both.

Older files stay readable: top-level ``seed:`` and ``time_limit:`` are read as
``simulation.seed`` / ``simulation.time_limit``, and ``params: {sim_robot: ...}`` (or
``params: {simulation: ...}``) as the simulation block. One setting given twice with two
values is an error naming both places. Saving writes the form above.

Example::

    sc = load_scenario("maps/scenarios/house.yaml")
    sim = sc.make_simulator()
"""

from __future__ import annotations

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
from planner.config.robot_presets import robot_preset_values
from planner.config.sensor_presets import apply_sensor_preset
from planner.errors import MapLoadError, ParameterError, ScenarioError
from planner.fileio import load_yaml, read_bytes_limited, short_repr, write_text_atomic
from planner.types import Pose2D
from planner.world.grid import OccupancyGrid
from planner.world.maps import LoadedMap, load_map_yaml
from planner.world.maps.map_yaml import is_scenario_doc
from planner.world.maps.semantics import DEFAULT_SEMANTICS, resolve_semantics
from planner.world.obstacles import DynamicObstacleSpec
from planner.world.scenario_world import (
    MAPLESS,
    MAX_COORD,
    MAX_UNMAPPED,
    MAX_YAW,
    WorldAndMap,
    check_cell,
    check_inside,
    key_error,
    load_world_and_map,
    map_warnings,
    parse_flag,
    parse_numbers,
    parse_unmapped,
)
from planner.world.unmapped import UnmappedObstacle, mapless_grid, rasterise_world

__all__ = [
    "KEYS",
    "MAPLESS",
    "MAX_COORD",
    "MAX_SCENARIO_BYTES",
    "MAX_UNMAPPED",
    "MAX_YAW",
    "OLD_SIM_KEYS",
    "Scenario",
    "WorldAndMap",
    "load_scenario",
    "load_target",
    "parse_scenario",
    "save_scenario",
    "scenario_for_map",
    "scenario_on_map",
]

KEYS = (
    "name",
    "description",
    "map",
    "map_semantics",
    "map_strict",
    "start",
    "goal",
    "simulation",
    "params",
    "dynamic_obstacles",
    "sensor",
    "robot",
    "world",
    "unmapped_obstacles",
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
    #: the ground truth (None: the world is the map) and where it is
    world: LoadedMap | None = None
    world_path: Path | None = None
    #: static obstacles in the world but not on the map
    unmapped: tuple[UnmappedObstacle, ...] = ()
    #: ``map: none``: ``map`` is a generated grid of the world's size (``mapless_fill``)
    mapless: bool = False

    @property
    def world_map(self) -> LoadedMap:
        """The ground-truth map file (without the unmapped obstacles)."""
        return self.world if self.world is not None else self.map

    @property
    def differs(self) -> bool:
        """True when the world is not the robot's map."""
        return self.world is not None or bool(self.unmapped) or self.mapless

    def world_grid(self) -> OccupancyGrid:
        """The world the simulator drives in: the ground truth with the unmapped obstacles."""
        return rasterise_world(self.world_map.grid, self.unmapped)

    def known_grid(self, params: Params | None = None) -> OccupancyGrid:
        """The map the robot knows (``map: none``: free or unknown per ``mapless_fill``)."""
        if self.mapless:
            fill = (params or self.params).simulation.mapless_fill
            return mapless_grid(self.world_map.grid, fill=fill)
        return self.map.grid

    def make_simulator(self, *, params: Params | None = None, seed: int | None = None) -> Any:
        """A :class:`~planner.sim.simulator.Simulator` for this scenario (optionally other
        params/seed)."""
        from planner.sim.simulator import Simulator, with_seed

        p = params or self.params
        if seed is not None:
            p = with_seed(p, seed)
        return Simulator(
            self.known_grid(p),
            start=self.start,
            goal=self.goal,
            params=p,
            obstacles=self.obstacles,
            world=self.world_map.grid if self.differs else None,
            unmapped=self.unmapped,
            mapless=self.mapless,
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

        def ref(p: Path) -> str:
            try:
                return os.path.relpath(p, base)
            except ValueError:
                return str(p)

        out: dict[str, Any] = {
            "name": self.name,
            "description": self.description,
            "map": MAPLESS if self.mapless else map_ref,
            **(
                {"map_semantics": self.map.meta["semantics"]}
                if self.map.meta.get("semantics", DEFAULT_SEMANTICS) != DEFAULT_SEMANTICS
                else {}
            ),
            "start": [self.start.x, self.start.y, self.start.theta],
            "goal": [float(v) for v in self.goal],
            "simulation": simulation,
        }
        if self.world_path is not None and (self.world is not None or self.mapless):
            out["world"] = ref(self.world_path)
        if self.unmapped:
            out["unmapped_obstacles"] = [o.to_dict() for o in self.unmapped]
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


def _text(value: Any, source: str, key: str) -> str:
    if value is None:
        return ""
    if isinstance(value, bool) or not isinstance(value, str | int | float):
        raise key_error(source, key, f"expected a text, got {short_repr(value)}")
    text = str(value)
    if len(text) > 10_000:
        raise key_error(source, key, f"is {len(text):,} characters long, more than 10,000")
    return text


def _parameters(data: Mapping[str, Any], source: str, base: Params) -> Params:
    """``base`` with the scenario's ``params``, ``simulation`` block and old top-level
    ``seed``/``time_limit``; each problem names the scenario key it is under. A ``robot:``
    preset (:mod:`planner.config.robot_presets`, with its laser) applies first, then a
    ``sensor:`` preset (:mod:`planner.config.sensor_presets`); the blocks override them."""
    if data.get("robot") is not None:
        try:
            base = with_values(base, robot_preset_values(data["robot"]), check=False)
        except ParameterError as exc:
            raise key_error(source, "robot", str(exc)) from None
    if data.get("sensor") is not None:
        try:
            base = apply_sensor_preset(base, data["sensor"])
        except ParameterError as exc:
            raise key_error(source, "sensor", str(exc)) from None
    blocks: list[tuple[str, dict[str, Any]]] = []
    try:
        blocks.append(("params", overrides_from_nested(data.get("params"), source="")))
    except ParameterError as exc:
        raise key_error(source, "params", str(exc)) from None
    if data.get("simulation") is not None:
        sim = data["simulation"]
        if not isinstance(sim, Mapping):
            raise key_error(
                source, "simulation", "expected a mapping of simulation settings (seed, ...)"
            )
        try:
            blocks.append(("simulation", overrides_from_nested({NODE_SIM: sim}, source="")))
        except ParameterError as exc:
            raise key_error(source, "simulation", str(exc)) from None
    blocks += [(k, {f"{NODE_SIM}.{k}": data[k]}) for k in OLD_SIM_KEYS if k in data]
    values: dict[str, Any] = {}
    where: dict[str, str] = {}
    for key, overrides in blocks:
        for name, raw in overrides.items():
            try:
                info, value = resolve_value(name, raw)
            except ParameterError as exc:
                raise key_error(source, key, str(exc)) from None
            if info.path in values and values[info.path] != value:
                raise key_error(
                    source,
                    key,
                    f"{info.path} is given twice with different values: "
                    f"{short_repr(values[info.path])} under '{where[info.path]}' and "
                    f"{short_repr(value)} under '{key}'",
                )
            values[info.path] = value
            where[info.path] = key
    try:
        return with_values(base, values)
    except ParameterError as exc:  # a rule across fields: blame the blocks it names
        named = [where[p] for p in values if p in str(exc)]
        keys = list(dict.fromkeys(named)) or [k for k, overrides in blocks if overrides]
        raise key_error(source, "' / '".join(keys) if keys else "params", str(exc)) from None


def parse_scenario(
    data: Any,
    *,
    source: str,
    base_dir: Path,
    base_params: Params | None = None,
    loaded_maps: Mapping[str, LoadedMap] | None = None,
    map_semantics: str | None = None,
) -> Scenario:
    """Build a :class:`Scenario` from a parsed mapping (``base_dir`` resolves ``map`` and
    ``world``; ``loaded_maps``: maps already loaded, e.g. from a session zip, by the value of
    the key that names them, used instead of reading files; ``map_semantics`` overrides the
    file's ``map_semantics``)."""
    if not isinstance(data, Mapping):
        what = "an empty file" if data is None else type(data).__name__
        raise ScenarioError(f"{source}: a scenario must be a mapping, got {what}")
    for key in data:
        if key not in KEYS and key not in OLD_SIM_KEYS:
            if "image" in data and "resolution" in data:
                raise ScenarioError(
                    f"{source}: this is a map YAML (image, resolution), not a scenario YAML "
                    "(map, start, goal)"
                )
            shown = str(key) if isinstance(key, str) and len(key) <= 60 else short_repr(key)
            hint = did_you_mean(str(key), (*KEYS, *OLD_SIM_KEYS), n=1) if len(shown) < 60 else ""
            raise key_error(source, shown, f"unknown key{hint}; known keys: {', '.join(KEYS)}")
    for key in ("map", "start", "goal"):
        if key not in data:
            raise key_error(source, key, "missing")
    try:
        semantics = resolve_semantics(map_semantics or data.get("map_semantics", DEFAULT_SEMANTICS))
    except ValueError as exc:
        raise key_error(source, "map_semantics", str(exc)) from None
    strict = parse_flag(data.get("map_strict", False), source, "map_strict")
    wm = load_world_and_map(
        data,
        source=source,
        base_dir=base_dir,
        loaded_maps=loaded_maps,
        semantics=semantics,
        strict=strict,
    )
    map_path, loaded, world_loaded, mapless = wm.map_path, wm.map, wm.world, wm.mapless
    world_path = wm.world_path
    sx, sy, *rest = parse_numbers(data["start"], source, "start", (2, 3))
    start = Pose2D(sx, sy, rest[0] if rest else 0.0)
    goal = parse_numbers(data["goal"], source, "goal", (2, 3))
    for key, (x, y) in (("start", (sx, sy)), ("goal", goal[:2])):
        check_inside(wm, source, key, x, y)
    params = _parameters(data, source, base_params or Params())
    truth = wm.truth
    unmapped = parse_unmapped(data.get("unmapped_obstacles"), source, truth, wm.truth_path)
    if not mapless:
        for key, (x, y) in (("start", (sx, sy)), ("goal", goal[:2])):
            check_cell(loaded, params, source, key, x, y)
    if world_loaded is not None or unmapped:
        world_grid = rasterise_world(truth.grid, unmapped)
        world_view = replace(truth, grid=world_grid)
        for key, (x, y) in (("start", (sx, sy)), ("goal", goal[:2])):
            check_cell(world_view, params, source, key, x, y, what_map="the world")
    obstacles = []
    raw_obs = data.get("dynamic_obstacles") or []
    if not isinstance(raw_obs, list):
        raise key_error(source, "dynamic_obstacles", "expected a list of obstacles")
    if len(raw_obs) > 1000:
        raise key_error(source, "dynamic_obstacles", f"{len(raw_obs)} obstacles, more than 1000")
    for i, o in enumerate(raw_obs):
        key = f"dynamic_obstacles[{i}]"
        if not isinstance(o, Mapping):
            raise key_error(source, key, "expected a mapping with radius, waypoints, speed, loop")
        unknown = set(o) - {"radius", "waypoints", "speed", "loop"}
        if unknown:
            raise key_error(source, key, f"unknown keys {short_repr(sorted(map(str, unknown)))}")
        wps = o.get("waypoints")
        if not isinstance(wps, list) or not wps:
            raise key_error(source, f"{key}.waypoints", "expected a non-empty list of [x, y]")
        if len(wps) > 10_000:
            raise key_error(source, f"{key}.waypoints", f"{len(wps)} waypoints, more than 10000")
        pts = tuple(parse_numbers(w, source, f"{key}.waypoints", (2,)) for w in wps)
        loop = parse_flag(o.get("loop", True), source, f"{key}.loop")
        radius, speed = (
            parse_numbers([o.get(k, d)], source, f"{key}.{k}", (1,))[0]
            for k, d in (("radius", 0.2), ("speed", 0.3))
        )
        try:
            obstacles.append(
                DynamicObstacleSpec(
                    radius=radius,
                    waypoints=tuple((p[0], p[1]) for p in pts),
                    speed=speed,
                    loop=loop,
                )
            )
        except (ValueError, TypeError) as exc:
            raise key_error(source, key, str(exc)) from None
    name = _text(data.get("name"), source, "name") or Path(source).stem
    return Scenario(
        name=name,
        description=_text(data.get("description"), source, "description"),
        map_path=map_path,
        map=loaded,
        start=start,
        goal=goal,
        params=params,
        obstacles=tuple(obstacles),
        world=world_loaded if not mapless else None,
        world_path=world_path,
        unmapped=unmapped,
        mapless=mapless,
    )


def load_target(
    path: str | os.PathLike[str],
    *,
    params: Params | None = None,
    map_semantics: str | None = None,
) -> Scenario:
    """A scenario YAML, or a bare map YAML (automatic start and goal): told apart by the parsed
    keys (``map``/``start``/``goal`` make a scenario), never by searching the text.
    ``map_semantics`` (ros1 | nav2-humble | nav2-jazzy) overrides the scenario's."""
    p = Path(path)
    source = str(p)
    raw = read_bytes_limited(p, limit=MAX_SCENARIO_BYTES, what="scenario file", error=ScenarioError)
    data = load_yaml(raw, source=source, error=ScenarioError)
    if isinstance(data, Mapping) and "image" in data and not is_scenario_doc(data):
        return scenario_for_map(p, params=params, map_semantics=map_semantics)
    sc = parse_scenario(
        data,
        source=source,
        base_dir=p.resolve().parent,
        base_params=params,
        map_semantics=map_semantics,
    )
    return replace(sc, path=p.resolve())


def load_scenario(path: str | os.PathLike[str], *, base_params: Params | None = None) -> Scenario:
    """Load a scenario YAML; every problem raises :class:`ScenarioError` naming the key."""
    p = Path(path)
    source = str(p)
    raw = read_bytes_limited(p, limit=MAX_SCENARIO_BYTES, what="scenario file", error=ScenarioError)
    data = load_yaml(raw, source=source, error=ScenarioError)
    sc = parse_scenario(data, source=source, base_dir=p.resolve().parent, base_params=base_params)
    return replace(sc, path=p.resolve())


def scenario_for_map(
    map_path: str | os.PathLike[str],
    *,
    params: Params | None = None,
    map_semantics: str | None = None,
) -> Scenario:
    """A scenario on a bare map: start and goal at the two free cells farthest apart along
    the map's main diagonal direction (deterministic)."""
    p = Path(map_path).resolve()
    try:
        loaded = load_map_yaml(p, semantics=resolve_semantics(map_semantics or DEFAULT_SEMANTICS))
    except ValueError as exc:
        raise ScenarioError(f"{p}: {exc}") from None
    except MapLoadError as exc:
        raise ScenarioError(str(exc)) from None
    return scenario_on_map(loaded, p, params=params)


def scenario_on_map(
    loaded: LoadedMap, map_path: Path, *, params: Params | None = None, name: str | None = None
) -> Scenario:
    """:func:`scenario_for_map` on an already loaded map (``map_path`` is where it is, or
    will be, saved; messages name ``name``, default the path)."""
    import numpy as np

    from planner.navigation.setup import robot_footprint
    from planner.world.costmap import inflate

    p = Path(map_path)
    shown = name or str(p)
    prm = params or Params()
    fp = robot_footprint(prm)
    cm = inflate(
        loaded.grid,
        inscribed_radius=fp.inscribed_radius + prm.costmap.safety_margin,
        inflation_radius=prm.costmap.inflation_radius,
        cost_scaling_factor=prm.costmap.cost_scaling_factor,
        unknown_mode="lethal",
    )
    from scipy import ndimage

    # Candidates: cells in the largest region the planner can traverse, with some clearance.
    passable = cm.cost < 253
    labels, n = ndimage.label(passable, structure=np.ones((3, 3)))
    if n == 0:
        raise ScenarioError(
            f"{shown}: the map has no free space for a robot of this size{map_warnings(loaded)}"
        )
    biggest = int(np.argmax(np.bincount(labels.ravel())[1:])) + 1
    region = labels == biggest
    roomy = region & (cm.distance >= fp.circumscribed_radius + 0.3)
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

"""The world and the map a scenario names (world != map), read from a scenario mapping.

A scenario gives the robot a map (``map:``, what it knows: the same as the world, a stale
one, or ``none`` for a mapless robot) and the world it drives in (``world:``, the ground
truth, default the map) plus ``unmapped_obstacles:`` (static discs, boxes and polygons in
metres that only the laser sees). This module loads and checks those keys; every problem is a
one-line :class:`~planner.errors.ScenarioError` naming the scenario key:

* :func:`load_world_and_map`: ``map``/``world`` (resolution equal, extents overlapping;
  ``map: none`` needs a ``world:``);
* :func:`parse_unmapped`: ``unmapped_obstacles`` (each shape inside the world);
* :func:`check_inside` / :func:`check_cell`: a start or goal inside both grids and not on an
  occupied (or, where the parameters block unknown, unknown) cell;
* :func:`parse_numbers` / :func:`parse_flag`: the scenario's number lists and booleans.

The scenario file itself (parameters, dynamic obstacles, saving) is
:mod:`planner.sim.scenario`; the grids the simulator drives in and the robot knows are built
by :func:`planner.world.unmapped.rasterise_world` / :func:`~planner.world.unmapped.mapless_grid`.

Example::

    from pathlib import Path
    wm = load_world_and_map(
        {"map": "house.yaml", "world": "house_door_closed.yaml"},
        source="demo.yaml",
        base_dir=Path("maps"),
    )
    wm.world is not None and not wm.mapless     # True
    disc = {"shape": "disc", "center": [1.0, 1.0], "radius": 0.2}
    shapes = parse_unmapped([disc], "demo.yaml", wm.truth, wm.truth_path)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner.config.params import Params
from planner.errors import MapLoadError, ScenarioError
from planner.fileio import short_repr
from planner.world.grid import OCC_UNKNOWN, OccupancyGrid
from planner.world.maps import LoadedMap, load_map_yaml
from planner.world.maps.map_yaml import MAX_ORIGIN
from planner.world.maps.semantics import DEFAULT_SEMANTICS
from planner.world.unmapped import UnmappedObstacle

#: ``map: none``: the robot has no prior map.
MAPLESS = "none"
#: Coordinates (start, goal, waypoints) within this many metres of (0, 0); yaws within
#: +-MAX_YAW rad.
MAX_COORD = MAX_ORIGIN * 2
MAX_YAW = 100.0


def key_error(source: str, key: str, problem: str) -> ScenarioError:
    """The one-line error for ``key`` of the scenario ``source``."""
    return ScenarioError(f"{source}: key '{key}': {problem}")


@dataclass(frozen=True, eq=False)
class WorldAndMap:
    """The grids a scenario names.

    Attributes:
        map_path: where the known map is (mapless: the world's file).
        map: the known map (mapless: the world, whose size the mapless grid takes).
        world: the ground truth when ``world:`` is given and the robot has a map (else None:
            the world is ``map``).
        world_path: the ``world:`` file, if given.
        mapless: ``map: none``.
    """

    map_path: Path
    map: LoadedMap
    world: LoadedMap | None
    world_path: Path | None
    mapless: bool

    @property
    def truth(self) -> LoadedMap:
        """The ground-truth map file (without unmapped obstacles)."""
        return self.world or self.map

    @property
    def truth_path(self) -> Path:
        return self.world_path or self.map_path


def is_mapless(value: Any) -> bool:
    """True for ``map: none`` (any case, surrounding blanks ignored)."""
    return isinstance(value, str) and value.strip().lower() == MAPLESS


def load_world_and_map(
    data: Mapping[str, Any],
    *,
    source: str,
    base_dir: Path,
    loaded_maps: Mapping[str, LoadedMap] | None = None,
    semantics: str = DEFAULT_SEMANTICS,
    strict: bool = False,
) -> WorldAndMap:
    """Load ``data['map']`` and ``data.get('world')`` (paths relative to ``base_dir``, or
    looked up in ``loaded_maps`` by the key's value) and check they fit together."""
    mapless = is_mapless(data["map"])
    world_loaded: LoadedMap | None = None
    world_path: Path | None = None
    if data.get("world") is not None:
        world_path, world_loaded = _load_map_key(
            data, "world", source, base_dir, loaded_maps, semantics=semantics, strict=strict
        )
    elif mapless:
        raise key_error(source, "world", "map: none (mapless) needs a world: map YAML to drive in")
    if mapless:
        assert world_loaded is not None and world_path is not None
        return WorldAndMap(world_path, world_loaded, None, world_path, True)
    map_path, loaded = _load_map_key(
        data, "map", source, base_dir, loaded_maps, semantics=semantics, strict=strict
    )
    if world_loaded is not None:
        _check_overlap(source, loaded, world_loaded)
    return WorldAndMap(map_path, loaded, world_loaded, world_path, False)


def check_inside(wm: WorldAndMap, source: str, key: str, x: float, y: float) -> None:
    """Refuse a point (m) outside the known map or the world."""
    if not bool(wm.map.grid.geometry.contains_world((x, y))):
        raise key_error(source, key, f"({x:g}, {y:g}) is outside the map {wm.map_path.name}")
    if wm.world is not None and not bool(wm.world.grid.geometry.contains_world((x, y))):
        assert wm.world_path is not None
        raise key_error(source, key, f"({x:g}, {y:g}) is outside the world {wm.world_path.name}")


def parse_numbers(value: Any, source: str, key: str, sizes: tuple[int, ...]) -> tuple[float, ...]:
    """A list of ``sizes`` finite numbers, x and y within +-MAX_COORD m, a third (a yaw)
    within +-MAX_YAW rad."""
    shape = " or ".join(f"{n} numbers" for n in sizes)
    if not isinstance(value, list | tuple) or len(value) not in sizes:
        raise key_error(source, key, f"expected a list of {shape}, got {short_repr(value)}")
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, int | float | str):
            raise key_error(source, key, f"expected finite numbers, got {short_repr(value)}")
        try:  # a string too: YAML 1.1 reads 3.0e6 as one, ROS (yaml-cpp) as a number
            f = float(v.strip()) if isinstance(v, str) else float(v)
        except OverflowError:
            f = math.inf
        except ValueError:
            raise key_error(
                source, key, f"expected finite numbers, got {short_repr(value)}"
            ) from None
        if not math.isfinite(f):
            raise key_error(source, key, f"expected finite numbers, got {short_repr(value)}")
        bound = MAX_YAW if i == 2 else MAX_COORD
        if abs(f) > bound:
            unit = "rad" if i == 2 else "m"
            raise key_error(
                source,
                key,
                f"{short_repr(v)} is out of range (at most {bound:g} {unit} from 0), "
                f"got {short_repr(value)}",
            )
        out.append(f)
    return tuple(out)


def parse_flag(value: Any, source: str, key: str) -> bool:
    """A YAML boolean (true/false, or 0/1); a string such as ``'false'`` is refused, not read
    as true."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    raise key_error(source, key, f"expected true or false, got {short_repr(value)}")


def _load_map_key(
    data: Mapping[str, Any],
    key: str,
    source: str,
    base_dir: Path,
    loaded_maps: Mapping[str, LoadedMap] | None = None,
    *,
    semantics: str = DEFAULT_SEMANTICS,
    strict: bool = False,
) -> tuple[Path, LoadedMap]:
    value = data[key]
    if not isinstance(value, str) or not value.strip():
        raise key_error(source, key, f"expected a path to a map YAML, got {short_repr(value)}")
    if loaded_maps is not None:
        if value not in loaded_maps:
            raise key_error(source, key, f"{short_repr(value)} is not in the archive")
        return base_dir / value, loaded_maps[value]
    try:
        path = (base_dir / value).resolve()
    except (OSError, ValueError, RuntimeError) as exc:  # a NUL byte, a symlink loop
        raise key_error(source, key, f"bad path {short_repr(value)} ({exc})") from None
    try:
        return path, load_map_yaml(path, semantics=semantics, strict=strict)
    except MapLoadError as exc:
        raise key_error(source, key, str(exc)) from None


def _extent(grid: OccupancyGrid) -> tuple[float, float, float, float]:
    g = grid.geometry
    w, h = g.size_m
    return g.origin_x, g.origin_y, g.origin_x + w, g.origin_y + h


def _check_overlap(source: str, known: LoadedMap, world: LoadedMap) -> None:
    """The known map and the world share the resolution and overlap."""
    rk, rw = known.grid.resolution, world.grid.resolution
    if abs(rk - rw) > 1e-9 * max(rk, rw):
        raise key_error(
            source, "map", f"resolution {rk:g} m differs from the world's {rw:g} m (world:)"
        )
    a, b = _extent(known.grid), _extent(world.grid)
    if a[0] >= b[2] or b[0] >= a[2] or a[1] >= b[3] or b[1] >= a[3]:
        raise key_error(
            source,
            "map",
            f"the map (x {a[0]:g}..{a[2]:g}, y {a[1]:g}..{a[3]:g} m) does not overlap the "
            f"world (x {b[0]:g}..{b[2]:g}, y {b[1]:g}..{b[3]:g} m)",
        )


#: At most this many unmapped obstacles in one scenario.
MAX_UNMAPPED = 1000


def parse_unmapped(
    raw: Any, source: str, world: LoadedMap, world_path: Path
) -> tuple[UnmappedObstacle, ...]:
    """Parse ``unmapped_obstacles``; each shape must lie inside the world."""
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise key_error(
            source, "unmapped_obstacles", "expected a list of shapes (disc, box, polygon)"
        )
    if len(raw) > MAX_UNMAPPED:
        raise key_error(
            source, "unmapped_obstacles", f"{len(raw)} obstacles, more than {MAX_UNMAPPED}"
        )
    x0, y0, x1, y1 = _extent(world.grid)
    out = []
    for i, o in enumerate(raw):
        key = f"unmapped_obstacles[{i}]"
        if not isinstance(o, Mapping):
            raise key_error(
                source, key, "expected a mapping such as {shape: disc, center: [x, y], radius: r}"
            )
        shape = o.get("shape")
        allowed = {
            "disc": {"shape", "center", "radius"},
            "box": {"shape", "center", "size", "yaw"},
            "polygon": {"shape", "points"},
        }
        if shape not in allowed:
            raise key_error(
                source, f"{key}.shape", f"expected disc, box or polygon, got {short_repr(shape)}"
            )
        unknown = set(o) - allowed[shape]
        if unknown:
            raise key_error(source, key, f"unknown keys {short_repr(sorted(map(str, unknown)))}")
        for need in allowed[shape] - {"yaw"}:
            if need not in o:
                raise key_error(source, f"{key}.{need}", "missing")
        try:
            if shape == "disc":
                c = parse_numbers(o["center"], source, f"{key}.center", (2,))
                r = parse_numbers([o["radius"]], source, f"{key}.radius", (1,))[0]
                ob = UnmappedObstacle.disc(c, r)
            elif shape == "box":
                c = parse_numbers(o["center"], source, f"{key}.center", (2,))
                size = parse_numbers(o["size"], source, f"{key}.size", (2,))
                yaw = parse_numbers([o.get("yaw", 0.0)], source, f"{key}.yaw", (1,))[0]
                ob = UnmappedObstacle.box(c, size, yaw=yaw)
            else:
                pts = o["points"]
                if not isinstance(pts, list) or len(pts) > 1000:
                    raise key_error(
                        source, f"{key}.points", "expected a list of at most 1000 [x, y]"
                    )
                ob = UnmappedObstacle.polygon(
                    [parse_numbers(p, source, f"{key}.points", (2,)) for p in pts]
                )
        except ValueError as exc:
            if isinstance(exc, ScenarioError):
                raise
            raise key_error(source, key, str(exc)) from None
        bx0, by0, bx1, by1 = ob.bounds()
        if bx0 < x0 or by0 < y0 or bx1 > x1 or by1 > y1:
            raise key_error(
                source,
                key,
                f"the {shape} (x {bx0:g}..{bx1:g}, y {by0:g}..{by1:g} m) is outside the world "
                f"{world_path.name} (x {x0:g}..{x1:g}, y {y0:g}..{y1:g} m)",
            )
        out.append(ob)
    return tuple(out)


def map_warnings(loaded: LoadedMap) -> str:
    if not loaded.warnings:
        return ""
    return "; the map's warnings: " + "; ".join(w.message for w in loaded.warnings)


def check_cell(
    loaded: LoadedMap,
    params: Params,
    source: str,
    key: str,
    x: float,
    y: float,
    *,
    what_map: str | None = None,
) -> None:
    """Refuse a start or goal on a cell of the map that is occupied, or unknown where the
    parameters treat unknown as an obstacle (naming the map's warnings: an all-unknown map)."""
    grid = loaded.grid
    gx, gy = grid.world_to_grid((x, y))
    ix, iy = int(gx), int(gy)
    if not (0 <= iy < grid.data.shape[0] and 0 <= ix < grid.data.shape[1]):
        return
    v = int(grid.data[iy, ix])
    cm = params.costmap
    unknown_blocks = cm.unknown_mode == "lethal" or (
        cm.unknown_mode == "unknown" and not params.global_planner.allow_unknown
    )
    if v == OCC_UNKNOWN and unknown_blocks:
        what = "an unknown cell"
    elif v != OCC_UNKNOWN and v >= cm.lethal_threshold:
        what = "an occupied cell"
    else:
        return
    name = what_map or (Path(grid.source).name if grid.source else "map")
    raise key_error(source, key, f"({x:g}, {y:g}) is in {what} of {name}{map_warnings(loaded)}")

"""World != map: the scenario keys world / unmapped_obstacles / map: none, their errors, and
the simulator driving in the world while navigating on the map."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from planner.errors import ScenarioError
from planner.sim.scenario import load_scenario, save_scenario
from planner.world.grid import OCC_UNKNOWN, OccupancyGrid
from planner.world.maps import save_map
from planner.world.unmapped import (
    UnmappedObstacle,
    mapless_grid,
    obstacle_mask,
    rasterise_world,
    unmapped_cells,
)

ROOT = Path(__file__).resolve().parents[2]
MAPS = ROOT / "maps"
HOUSE = MAPS / "house.yaml"
CORRIDOR = MAPS / "corridor.yaml"


def write(tmp: Path, data: dict[str, Any], name: str = "sc.yaml") -> Path:
    p = tmp / name
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def corridor(**kw: Any) -> dict[str, Any]:
    d: dict[str, Any] = {"map": str(CORRIDOR), "start": [1.0, 1.2, 0.0], "goal": [6.0, 1.2]}
    d.update(kw)
    return d


def error_of(tmp: Path, data: dict[str, Any]) -> str:
    path = write(tmp, data)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(str(path)), msg
    return msg


# ------------------------------------------------------------------------------ shapes


def test_shapes_cover_the_cells_under_them() -> None:
    grid = OccupancyGrid(np.zeros((40, 40), np.int8), resolution=0.1)
    disc = UnmappedObstacle.disc((1.0, 1.0), 0.3)
    box = UnmappedObstacle.box((3.0, 1.0), (0.6, 0.2), yaw=np.pi / 2)  # 0.2 x 0.6 upright
    tri = UnmappedObstacle.polygon([[1.0, 3.0], [2.0, 3.0], [1.0, 3.9]])
    m = obstacle_mask(grid.geometry, [disc, box, tri])
    assert m[10, 10] and m[12, 10] and not m[14, 10]  # disc of 0.3 m around (1, 1)
    assert m[12, 30] and m[8, 30] and not m[10, 32]  # the box stands upright at x = 3
    assert m[31, 11] and not m[38, 18]  # inside / outside the triangle
    thin = obstacle_mask(grid.geometry, [UnmappedObstacle.disc((2.03, 2.07), 0.01)])
    assert thin.sum() == 1 and thin[20, 20]  # thinner than a cell: still one cell
    world = rasterise_world(grid, [disc])
    assert world.data[10, 10] == 100 and grid.data[10, 10] == 0  # a copy
    assert rasterise_world(grid, []) is grid


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: UnmappedObstacle.disc((0, 0), 0.0), "radius"),
        (lambda: UnmappedObstacle.box((0, 0), (0.0, 1.0)), "size"),
        (lambda: UnmappedObstacle.polygon([[0, 0], [1, 0]]), "at least 3"),
        (lambda: UnmappedObstacle.polygon([[0, 0], [1, 1], [1, 0], [0, 1]]), "not a simple"),
        (lambda: UnmappedObstacle.polygon([[0, 0], [1, 1], [2, 2]]), "no area"),
    ],
)
def test_bad_shapes(make: Any, words: str) -> None:
    with pytest.raises(ValueError, match=words):
        make()


def test_mapless_grid_and_unmapped_cells() -> None:
    world = OccupancyGrid(np.zeros((10, 12), np.int8), resolution=0.1, origin=(1.0, 2.0, 0.0))
    free, unknown = mapless_grid(world, fill="free"), mapless_grid(world, fill="unknown")
    assert free.data.shape == (10, 12) and not free.data.any()
    assert (unknown.data == OCC_UNKNOWN).all() and unknown.origin == world.origin
    with pytest.raises(ValueError, match="fill"):
        mapless_grid(world, fill="maybe")
    w = world.data.copy()
    w[3, 4] = 100
    truth = OccupancyGrid(w, resolution=0.1, origin=(1.0, 2.0, 0.0))
    extra = unmapped_cells(world, truth, threshold=65)
    assert extra.sum() == 1 and extra[3, 4]
    assert not unmapped_cells(truth, truth, threshold=65).any()


# ------------------------------------------------------------------------------ scenario keys


def test_unmapped_obstacles_load_and_round_trip(tmp_path: Path) -> None:
    obs = [
        {"shape": "disc", "center": [3.0, 1.0], "radius": 0.2},
        {"shape": "box", "center": [4.0, 1.4], "size": [0.4, 0.3], "yaw": 0.5},
        {"shape": "polygon", "points": [[5.0, 0.6], [5.4, 0.6], [5.2, 1.0]]},
    ]
    sc = load_scenario(write(tmp_path, corridor(unmapped_obstacles=obs)))
    assert [o.shape for o in sc.unmapped] == ["disc", "box", "polygon"]
    assert sc.differs and not sc.mapless and sc.world is None
    world = sc.world_grid()
    assert (world.data >= 65).sum() > (sc.map.grid.data >= 65).sum()
    assert sc.known_grid() is sc.map.grid
    again = load_scenario(save_scenario(sc, tmp_path / "again.yaml"))
    assert [o.to_dict() for o in again.unmapped] == [o.to_dict() for o in sc.unmapped]


def test_a_world_and_a_stale_map(tmp_path: Path) -> None:
    house = load_scenario(
        write(tmp_path, {"map": str(HOUSE), "start": [-3.8, -0.4], "goal": [3.3, -1.8]})
    )
    data = house.map.grid.data.copy()
    data[70:90, 79:83] = 100  # close the kitchen <-> living room door in the world
    closed = OccupancyGrid(data, resolution=0.05, origin=house.map.grid.origin)
    save_map(closed, tmp_path / "closed.yaml", image_name="closed.pgm")
    doc = {"world": "closed.yaml", "map": str(HOUSE), "start": [-3.8, -0.4], "goal": [3.3, -1.8]}
    sc = load_scenario(write(tmp_path, doc))
    assert sc.world is not None and sc.world_path == (tmp_path / "closed.yaml").resolve()
    assert (sc.world_grid().data == data).all()
    assert sc.known_grid() is sc.map.grid
    sim = sc.make_simulator()
    assert sim.world_differs and sim.static.occupied[80, 80] and not sim.known.occupied[80, 80]
    saved = yaml.safe_load(sc.to_yaml(relative_to=tmp_path))
    assert saved["world"] == "closed.yaml"


@pytest.mark.parametrize("fill", ["free", "unknown"])
def test_mapless(tmp_path: Path, fill: str) -> None:
    doc = corridor(
        map="none",
        world=str(CORRIDOR),
        simulation={"mapless_fill": fill},
        params={
            "inflation_layer": {"unknown_mode": "unknown"},
            "astar_global": {"allow_unknown": True},
        },
    )
    sc = load_scenario(write(tmp_path, doc))
    assert sc.mapless and sc.differs
    known = sc.known_grid()
    assert known.data.shape == sc.world_map.grid.data.shape
    assert (known.data == (0 if fill == "free" else OCC_UNKNOWN)).all()
    sim = sc.make_simulator()
    assert sim.mapless and sim.static.occupied.any() and not sim.known.occupied.any()
    assert yaml.safe_load(sc.to_yaml())["map"] == "none"


def test_mapless_fill_change_rebuilds_the_known_map(tmp_path: Path) -> None:
    from planner.config.params import with_values

    doc = corridor(map="none", world=str(CORRIDOR))
    sim = load_scenario(write(tmp_path, doc)).make_simulator()
    assert not (sim.grid.data == OCC_UNKNOWN).any()
    sim.set_params(with_values(sim.params, {"simulation.mapless_fill": "unknown"}))
    assert (sim.grid.data == OCC_UNKNOWN).all() and (sim.nav.grid.data == OCC_UNKNOWN).all()


# ------------------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    "obstacle, key, words",
    [
        (
            {"shape": "disc", "center": [30.0, 1.0], "radius": 0.2},
            "unmapped_obstacles[0]",
            "outside the world",
        ),
        (
            {"shape": "box", "center": [0.1, 1.0], "size": [0.6, 0.2]},
            "unmapped_obstacles[0]",
            "outside the world",
        ),
        (
            {"shape": "star", "center": [3, 1]},
            "unmapped_obstacles[0].shape",
            "disc, box or polygon",
        ),
        ({"shape": "disc", "center": [3, 1]}, "unmapped_obstacles[0].radius", "missing"),
        ({"shape": "disc", "center": [3, 1], "radius": -1}, "unmapped_obstacles[0]", "radius"),
        (
            {"shape": "disc", "center": [3, 1], "radius": 0.2, "r": 1},
            "unmapped_obstacles[0]",
            "unknown keys",
        ),
        (
            {"shape": "polygon", "points": [[3, 1], [4, 2], [4, 1], [3, 2]]},
            "unmapped_obstacles[0]",
            "simple",
        ),
        ("box", "unmapped_obstacles[0]", "mapping"),
    ],
)
def test_bad_unmapped_obstacles(tmp_path: Path, obstacle: Any, key: str, words: str) -> None:
    msg = error_of(tmp_path, corridor(unmapped_obstacles=[obstacle]))
    assert f"key '{key}'" in msg and words in msg, msg


def test_world_and_map_with_other_resolutions_or_apart(tmp_path: Path) -> None:
    grid = load_scenario(write(tmp_path, corridor())).map.grid
    coarse = OccupancyGrid(grid.data[::2, ::2].copy(), resolution=0.1, origin=grid.origin)
    save_map(coarse, tmp_path / "coarse.yaml", image_name="coarse.pgm")
    msg = error_of(tmp_path, corridor(world="coarse.yaml"))
    assert "key 'map'" in msg and "resolution 0.05 m differs from the world's 0.1 m" in msg
    far = OccupancyGrid(grid.data.copy(), resolution=0.05, origin=(100.0, 100.0, 0.0))
    save_map(far, tmp_path / "far.yaml", image_name="far.pgm")
    msg = error_of(tmp_path, corridor(world="far.yaml", start=[101, 101], goal=[102, 101]))
    assert "key 'map'" in msg and "does not overlap the world" in msg, msg


def test_mapless_needs_a_world_and_poses_inside_the_world(tmp_path: Path) -> None:
    msg = error_of(tmp_path, corridor(map="none"))
    assert "key 'world'" in msg and "mapless" in msg
    msg = error_of(tmp_path, corridor(world="nowhere.yaml"))
    assert "key 'world'" in msg
    # start on an unmapped obstacle: refused, naming the world
    obs = [{"shape": "disc", "center": [1.0, 1.2], "radius": 0.3}]
    msg = error_of(tmp_path, corridor(unmapped_obstacles=obs))
    assert "key 'start'" in msg and "the world" in msg


# ------------------------------------------------------------------------------ simulator


def test_the_laser_sees_an_unmapped_box_the_planner_does_not(tmp_path: Path) -> None:
    box = {"shape": "box", "center": [2.5, 1.2], "size": [0.3, 1.6]}  # closes the corridor
    sc = load_scenario(write(tmp_path, corridor(unmapped_obstacles=[box])))
    sim = sc.make_simulator()
    sim.step()
    assert sim.plan is not None  # planned straight through the box: the map has none
    ranges = sim.scan.ranges if sim.scan is not None else np.zeros(0)
    ahead = ranges[np.argmin(np.abs(sim.scan.angles()))] if sim.scan is not None else 0.0
    assert 1.2 < ahead < 1.45  # the beam straight ahead stops at the box (x = 2.35)
    assert sim.clearance_at(np.array([2.5, 1.2])) < 0  # and driving into it is a collision
    assert sim.known.at((2.5, 1.2), 0.5) > 0.4  # which the robot's map does not know
    sim.set_unmapped(())
    assert sim.clearance_at(np.array([2.5, 1.2])) > 0 and sim.world_version == 1


def test_world_and_map_loading_is_its_own_layer_2_module_and_scenario_names_still_import() -> None:
    """The split of planner/sim/scenario.py: the world/map loading lives in
    planner.world.scenario_world (usable by anything above layer 2, e.g. the ROS nodes); the
    old names stay importable from planner.sim.scenario."""
    from planner.sim import scenario
    from planner.world import scenario_world as sw

    for name in ("MAPLESS", "MAX_COORD", "MAX_YAW", "MAX_UNMAPPED", "WorldAndMap"):
        assert getattr(scenario, name) is getattr(sw, name)
    wm = sw.load_world_and_map({"map": "none", "world": str(HOUSE)}, source="x.yaml", base_dir=ROOT)
    assert wm.mapless and wm.world is None and wm.truth_path == HOUSE.resolve()
    with pytest.raises(ScenarioError, match=r"^x\.yaml: key 'world': map: none"):
        sw.load_world_and_map({"map": " None "}, source="x.yaml", base_dir=ROOT)
    wm = sw.load_world_and_map(
        {"map": str(HOUSE), "world": str(MAPS / "house_door_closed.yaml")},
        source="x.yaml",
        base_dir=ROOT,
    )
    assert wm.world is not None and wm.truth is wm.world
    with pytest.raises(ScenarioError, match=r"key 'start': \(99, 1\) is outside the map"):
        sw.check_inside(wm, "x.yaml", "start", 99.0, 1.0)

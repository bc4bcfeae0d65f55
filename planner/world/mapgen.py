"""Deterministic geometry of the bundled demo maps (``maps/*.yaml``).

Every map is drawn in world metres onto a grid (0.05 m/cell): a band of unknown (-1) space
0.25 m wide around the outside, 0.15 m outer walls (100), free (0) space inside, then interior
walls and furniture. No randomness is involved, so ``scripts/make_maps.py --check`` can compare
bytes.

Maps (keys of :func:`build_maps`):

* ``house``: 10 m x 8 m (200 x 160 cells), origin (-5, -4) so the house is centred on the world
  origin; five rooms (kitchen, bedroom, living room, office, bathroom) joined by 1.0 m doors,
  with furniture blocks, like the Gazebo house used with the TurtleBot3.
* ``u_trap``: 8 m x 6 m room with a U-shaped obstacle whose opening faces the start; a robot
  pulled straight at the goal behind the U gets stuck inside it (APF local minimum).
* ``wall_goal``: 6 m x 4 m room; the goal sits 0.3 m from the right wall next to an extra block
  (goal non-reachable with obstacles nearby, GNRON).
* ``corridor``: 20 m x 2.4 m map, a closed corridor with a 1.6 m wide interior.
* ``dynamic_corridor``: 12 m x 3.2 m map, a closed corridor with a 2.4 m wide interior for a
  crossing dynamic obstacle.
* ``narrow_gap``: 6 m x 4 m room split by a 0.2 m wall with one 0.5 m gap: a 0.5 m x 0.24 m
  rectangular robot passes it aligned with the gap's axis (not diagonally), the disc around
  it (0.55 m across) cannot.

* ``house_door_closed``: the house with the kitchen <-> living room door closed (the world of
  the ``door_closed`` scenario, whose robot still has the house map).
* ``clutter``: 12 m x 6 m walled field of random discs and boxes (7 % cover, seed 1, see
  :mod:`planner.world.clutter`): the world of the mapless scenario.

:data:`SUGGESTED_POSES` gives a start and goal (world metres) for each map.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.world.grid import OCC_FREE, OCC_OCCUPIED, OCC_UNKNOWN, GridGeometry, OccupancyGrid

RESOLUTION = 0.05
UNKNOWN_BAND = 0.25
WALL = 0.15
_INNER = UNKNOWN_BAND + WALL  # distance from the map edge to the free interior

#: Suggested (start_xy, goal_xy) in world metres for each bundled map; both are free cells.
SUGGESTED_POSES: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "house": ((-3.8, -0.4), (3.3, -1.8)),  # kitchen -> living room -> bathroom
    "u_trap": ((1.2, 3.0), (6.6, 3.0)),
    "wall_goal": ((0.9, 2.0), (5.3, 2.0)),
    "corridor": ((1.0, 1.2), (19.0, 1.2)),
    "dynamic_corridor": ((1.0, 1.6), (11.0, 1.6)),
    "narrow_gap": ((1.5, 1.0), (4.8, 3.0)),
    "house_door_closed": ((-3.8, -0.4), (3.3, -1.8)),
    "clutter": ((1.0, 3.0), (11.0, 3.0)),
}


def _rect(
    data: NDArray[np.int8],
    geom: GridGeometry,
    x0: float,
    y0: float,
    x1: float,
    y1: float,
    value: int,
) -> None:
    """Fill the world rectangle [x0, x1) x [y0, y1) (metres) of ``data[iy, ix]`` with ``value``.

    Edges snap to the nearest cell boundary (the half-cell offset keeps float noise such as
    0.15 / 0.05 = 2.9999... from moving an edge by a cell); the rectangle is clipped to the grid.
    """
    half = 0.5 * geom.resolution
    gx0, gy0 = geom.world_to_grid(np.array([x0 + half, y0 + half]))
    gx1, gy1 = geom.world_to_grid(np.array([x1 + half, y1 + half]))
    ix0, ix1 = (int(np.clip(v, 0, geom.width)) for v in (gx0, gx1))
    iy0, iy1 = (int(np.clip(v, 0, geom.height)) for v in (gy0, gy1))
    if ix1 > ix0 and iy1 > iy0:
        data[iy0:iy1, ix0:ix1] = value


class _Canvas:
    """A grid under construction: unknown band, outer walls, free interior; draw in metres."""

    def __init__(
        self, width_m: float, height_m: float, origin: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        w = round(width_m / RESOLUTION)
        h = round(height_m / RESOLUTION)
        self.geom = GridGeometry(w, h, RESOLUTION, origin[0], origin[1])
        self.x0, self.y0 = origin
        self.x1, self.y1 = origin[0] + width_m, origin[1] + height_m
        self.data = np.full((h, w), OCC_UNKNOWN, dtype=np.int8)
        b = UNKNOWN_BAND
        self.rect(self.x0 + b, self.y0 + b, self.x1 - b, self.y1 - b, OCC_OCCUPIED)
        i = _INNER
        self.rect(self.x0 + i, self.y0 + i, self.x1 - i, self.y1 - i, OCC_FREE)

    def rect(self, x0: float, y0: float, x1: float, y1: float, value: int = OCC_OCCUPIED) -> None:
        _rect(self.data, self.geom, x0, y0, x1, y1, value)

    def local(self, x0: float, y0: float, x1: float, y1: float, value: int = OCC_OCCUPIED) -> None:
        """Like :meth:`rect` with coordinates relative to the map's lower-left corner."""
        self.rect(self.x0 + x0, self.y0 + y0, self.x0 + x1, self.y0 + y1, value)

    def grid(self, name: str) -> OccupancyGrid:
        return OccupancyGrid(
            self.data.copy(),
            resolution=RESOLUTION,
            origin=(self.x0, self.y0, 0.0),
            source=f"mapgen:{name}",
        )


def _house(*, kitchen_door: bool = True) -> OccupancyGrid:
    # Local coordinates: the map spans 0..10 x 0..8 m, the free interior 0.4..9.6 x 0.4..7.6.
    c = _Canvas(10.0, 8.0, origin=(-5.0, -4.0))
    lo, hi_x, hi_y = _INNER, 10.0 - _INNER, 8.0 - _INNER
    # interior walls
    c.local(4.0, lo, 4.1, hi_y)  # west rooms | east rooms
    c.local(lo, 4.5, 4.0, 4.6)  # kitchen (south-west) | bedroom (north-west)
    c.local(4.1, 3.0, hi_x, 3.1)  # living room (north-east) | office + bathroom (south-east)
    c.local(7.0, lo, 7.1, 3.0)  # office | bathroom
    # doors, 1.0 m wide
    c.local(1.5, 4.5, 2.5, 4.6, OCC_FREE)  # kitchen <-> bedroom
    if kitchen_door:
        c.local(4.0, 3.4, 4.1, 4.4, OCC_FREE)  # kitchen <-> living room
    c.local(4.0, 6.0, 4.1, 7.0, OCC_FREE)  # bedroom <-> living room
    c.local(5.0, 3.0, 6.0, 3.1, OCC_FREE)  # living room <-> office
    c.local(8.0, 3.0, 9.0, 3.1, OCC_FREE)  # living room <-> bathroom
    # furniture
    c.local(lo, lo, 3.5, 0.9)  # kitchen counter along the south wall
    c.local(1.5, 1.8, 2.7, 2.8)  # kitchen table
    c.local(lo, 5.8, 2.0, hi_y)  # bed in the bedroom's north-west corner
    c.local(2.0, 7.1, 2.5, hi_y)  # nightstand
    c.local(5.0, 6.7, 7.0, 7.3)  # sofa near the living room's north wall
    c.local(5.5, 5.0, 6.5, 5.6)  # coffee table
    c.local(8.9, 4.4, 9.3, 6.2)  # TV stand
    c.local(4.5, lo, 6.5, 1.0)  # office desk
    c.local(7.8, lo, hi_x, 1.2)  # bathtub
    return c.grid("house" if kitchen_door else "house_door_closed")


def _u_trap() -> OccupancyGrid:
    c = _Canvas(8.0, 6.0)
    # U opening towards -x (the start at x = 1.2): two arms and a back bar, 0.2 m thick
    c.rect(3.4, 1.8, 5.2, 2.0)  # lower arm
    c.rect(3.4, 4.0, 5.2, 4.2)  # upper arm
    c.rect(5.0, 1.8, 5.2, 4.2)  # back bar
    return c.grid("u_trap")


def _wall_goal() -> OccupancyGrid:
    c = _Canvas(6.0, 4.0)
    # the goal (5.3, 2.0) is 0.3 m from the right wall's face (x = 5.6); a block sits beside it
    c.rect(4.6, 2.3, 4.9, 2.8)
    return c.grid("wall_goal")


def _corridor() -> OccupancyGrid:
    return _Canvas(20.0, 2.4).grid("corridor")


def _dynamic_corridor() -> OccupancyGrid:
    return _Canvas(12.0, 3.2).grid("dynamic_corridor")


def _narrow_gap() -> OccupancyGrid:
    c = _Canvas(6.0, 4.0)
    # the wall x in [3.0, 3.2) spans the room but for the gap y in [1.75, 2.25)
    c.rect(3.0, _INNER, 3.2, 1.75)
    c.rect(3.0, 2.25, 3.2, 4.0 - _INNER)
    return c.grid("narrow_gap")


def _clutter() -> OccupancyGrid:
    from planner.world.clutter import cluttered_field

    return cluttered_field(12.0, 6.0, density=0.07, seed=1).grid


def build_maps() -> dict[str, OccupancyGrid]:
    """Build every bundled map; returns name -> grid (int8, 0.05 m/cell). Deterministic."""
    return {
        "house": _house(),
        "house_door_closed": _house(kitchen_door=False),
        "clutter": _clutter(),
        "u_trap": _u_trap(),
        "wall_goal": _wall_goal(),
        "corridor": _corridor(),
        "dynamic_corridor": _dynamic_corridor(),
        "narrow_gap": _narrow_gap(),
    }


def tiled_house(nx: int = 4, ny: int = 4) -> OccupancyGrid:
    """A large map for benchmarks: ``nx`` x ``ny`` copies of the house side by side (40 x 32 m
    for 4 x 4, 800 x 640 cells), with 1.0 m passages cut through each shared outer wall.

    The start of :data:`SUGGESTED_POSES` ``house`` in the first tile and its goal in the last
    tile make a long route through many rooms and passages.
    """
    house = _house()
    th, tw = house.data.shape
    data = np.tile(house.data, (ny, nx))
    res = house.resolution
    half = int(round(0.5 / res))
    depth = int(round(0.6 / res))  # through unknown band + wall + furniture margin
    for j in range(ny):
        for i in range(nx):
            x0, y0 = i * tw, j * th
            if i + 1 < nx:  # passage east, through the middle of the kitchen/living wall side
                cy = y0 + int(round(3.7 / res))
                data[cy - half : cy + half, x0 + tw - depth : x0 + tw + depth] = OCC_FREE
            if j + 1 < ny:  # passage north, in the bedroom/kitchen column
                cx = x0 + int(round(3.3 / res))
                data[y0 + th - depth : y0 + th + depth, cx - half : cx + half] = OCC_FREE
                # the kitchen counter of the tile above would block the passage: cut through it
                data[y0 + th : y0 + th + int(round(1.0 / res)), cx - half : cx + half] = OCC_FREE
    return OccupancyGrid(
        data, resolution=res, origin=house.origin, source=f"mapgen:tiled_house_{nx}x{ny}"
    )

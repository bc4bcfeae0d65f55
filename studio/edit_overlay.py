"""The map editor's preview: only the edited part of the map is sent, as tiles.

Re-sending the whole map layer for every stroke message costs a full build + PNG encode (and,
on a big map, the overview reduction and a costmap re-send): ~0.4-0.7 s per message on a
2000 x 2000 map. Instead the map is cut into :data:`TILE` x :data:`TILE`-cell tiles; a tile
holding edited cells is drawn at full resolution as its own image node just above the map
(below the costmap overlay), and a stroke message re-encodes only the tiles its cells touch.
The map layer itself changes only when the edited map is saved and used (a map switch, which
drops the tiles: :meth:`EditOverlay.clear`).
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.world.grid import OccupancyGrid
from studio import layers as L

#: Side of a tile (cells).
TILE = 256
#: Texels per cell in a tile (crisp cells under linear filtering; 512 x 512 px per tile).
TILE_UPSAMPLE = 2
#: Height of the tiles: above the map and its detail patch, below the costmap overlay.
Z_EDIT = 0.0015

#: ``(iy0, iy1, ix0, ix1)``: a window of cells.
Region = tuple[int, int, int, int]


def tiles_of(region: Region, height: int, width: int) -> list[tuple[int, int]]:
    """The ``(ty, tx)`` tiles a cell window touches (clipped to the map).

    Example::

        assert tiles_of((0, 10, 250, 260), 1000, 1000) == [(0, 0), (0, 1)]
        assert tiles_of((-5, -1, 0, 3), 1000, 1000) == []
    """
    iy0, iy1, ix0, ix1 = (
        max(region[0], 0),
        min(region[1], height),
        max(region[2], 0),
        min(region[3], width),
    )
    if iy0 >= iy1 or ix0 >= ix1:
        return []
    return [
        (ty, tx)
        for ty in range(iy0 // TILE, (iy1 - 1) // TILE + 1)
        for tx in range(ix0 // TILE, (ix1 - 1) // TILE + 1)
    ]


class EditOverlay:
    """The edited tiles of one studio's scene (created on first use, reused afterwards).

    Args:
        server: the studio's viser server.
    """

    def __init__(self, server: Any) -> None:
        self.server = server
        self._lock = threading.Lock()
        self._nodes: dict[tuple[int, int], Any] = {}
        self.sent = 0  # tile images sent (for tests and the benchmark)

    def shown_tiles(self) -> list[tuple[int, int]]:
        """The tiles visible now, ``(ty, tx)``."""
        with self._lock:
            return sorted(k for k, h in self._nodes.items() if h.visible)

    def update(
        self, grid: OccupancyGrid, data: NDArray[np.int8], region: Region | None = None
    ) -> int:
        """Show ``data`` (H, W) int8 (the edited copy of ``grid.data``) over the map, redrawing
        the tiles of ``region`` (None: every tile, e.g. after an undo). A tile without edits is
        hidden. Returns the tiles sent."""
        h, w = data.shape
        if region is None:
            todo = tiles_of((0, h, 0, w), h, w)
        else:
            todo = tiles_of(region, h, w)
        g = grid.geometry
        n = 0
        with self._lock:
            for ty, tx in todo:
                y0, x0 = ty * TILE, tx * TILE
                y1, x1 = min(y0 + TILE, h), min(x0 + TILE, w)
                tile = data[y0:y1, x0:x1]
                node = self._nodes.get((ty, tx))
                if not np.any(tile != grid.data[y0:y1, x0:x1]):
                    if node is not None and node.visible:
                        node.visible = False
                    continue
                img = L.upsample(L.occupancy_rgb(tile), TILE_UPSAMPLE)
                wm, hm = (x1 - x0) * g.resolution, (y1 - y0) * g.resolution
                cx = g.origin_x + x0 * g.resolution + 0.5 * wm
                cy = g.origin_y + y0 * g.resolution + 0.5 * hm
                if node is None:
                    self._nodes[(ty, tx)] = self.server.scene.add_image(
                        f"/map/edits/t{ty}_{tx}",
                        img,
                        wm,
                        hm,
                        format="png",
                        position=(cx, cy, Z_EDIT),
                        cast_shadow=False,
                        receive_shadow=False,
                    )
                else:
                    with self.server.atomic():
                        node.image = img
                        node.visible = True
                n += 1
            self.sent += n
        return n

    def clear(self) -> None:
        """Drop every tile (the map changed: a switch, or the edits were saved and used)."""
        with self._lock:
            nodes, self._nodes = list(self._nodes.values()), {}
        for node in nodes:
            try:
                node.remove()
            except Exception:  # a stopped server
                pass

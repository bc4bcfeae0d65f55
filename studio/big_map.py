"""Big maps in the browser: a downsampled overview for the fitted view, full resolution where
the user zooms in.

A 2000 x 2000 map is 4 Mpx per layer: as PNG it takes long to encode, to send and, above all,
to decode and upload as a texture in the browser (software WebGL), so the first picture came
late. The scene shows instead:

* an **overview** of at most :data:`OVERVIEW_PX` texels on the long side for the map and the
  costmap layers, encoded once per change (every client that connects gets the same encoded
  message); a block keeps its most important cell (occupied over unknown over free; lethal
  over inscribed over decaying cost over unknown), so one-cell walls never vanish;
* a per-client **detail** patch of the map at full resolution (at most
  :data:`DETAIL_CELLS` cells square) around the point the camera looks at, once that client
  has zoomed in far enough that an overview texel covers more than
  :data:`DETAIL_TEXEL_PX` screen pixels; it is refreshed when the view leaves the patch and
  hidden when zoomed out again.

Maps with no side above :data:`OVERVIEW_PX` cells are shown as before (no overview, no
detail).
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.world.grid import GridGeometry, OccupancyGrid
from studio.layers import occupancy_rgb

log = logging.getLogger(__name__)

#: Longest side (texels) of a layer's overview image.
OVERVIEW_PX = 1024
#: Side (cells) of a detail patch at full resolution.
DETAIL_CELLS = 768
#: Zoomed in (detail shown) when one overview texel spans more than this many screen pixels.
DETAIL_TEXEL_PX = 1.5
#: Screen height (px) assumed for the zoom test (the camera message carries no size).
SCREEN_PX = 800
#: Height of the detail patch: above the map, below the costmap overlay.
Z_DETAIL = 0.001


def overview_factor(height: int, width: int, *, max_px: int = OVERVIEW_PX) -> int:
    """Cells per overview texel (1: the map is small enough to show as is)."""
    return max(1, math.ceil(max(int(height), int(width)) / max_px))


def _blocks(a: NDArray[np.int16], f: int, pad: int) -> NDArray[np.int16]:
    """``a`` (H, W) padded with ``pad`` to multiples of ``f`` and viewed as (h, w, f*f)."""
    h, w = a.shape
    hh, ww = -(-h // f), -(-w // f)
    p = np.full((hh * f, ww * f), pad, dtype=a.dtype)
    p[:h, :w] = a
    return p.reshape(hh, f, ww, f).transpose(0, 2, 1, 3).reshape(hh, ww, f * f)


def reduce_occupancy(data: NDArray[np.integer], f: int) -> NDArray[np.int16]:
    """Occupancy (H, W) (0..100, -1 unknown) -> (ceil(H/f), ceil(W/f)): per block the highest
    known occupancy, unknown only where the whole block is unknown (walls never vanish)."""
    a = np.asarray(data).astype(np.int16)
    if f <= 1:
        return a
    b = _blocks(a, f, -1)
    top = b.max(axis=2)
    return top


def reduce_cost(cost: NDArray[np.uint8], f: int) -> NDArray[np.uint8]:
    """Costmap (H, W) uint8 -> per block the highest cost, unknown (255) only where the whole
    block is unknown (lethal 254 and inscribed 253 win over it)."""
    c = np.asarray(cost)
    if f <= 1:
        return c
    a = c.astype(np.int16)
    a[a == 255] = -1
    top = _blocks(a, f, -1).max(axis=2)
    out = np.where(top < 0, 255, top).astype(np.uint8)
    return out


@dataclass(frozen=True)
class Patch:
    """A full-resolution window of the map: cells ``[iy0:iy1, ix0:ix1]``."""

    ix0: int
    iy0: int
    ix1: int
    iy1: int

    def contains(self, other: Patch) -> bool:
        return (
            self.ix0 <= other.ix0
            and self.iy0 <= other.iy0
            and other.ix1 <= self.ix1
            and other.iy1 <= self.iy1
        )

    def centre_m(self, g: GridGeometry) -> tuple[float, float, float, float]:
        """``(cx, cy, width_m, height_m)`` of the patch in the world."""
        r = g.resolution
        wm, hm = (self.ix1 - self.ix0) * r, (self.iy1 - self.iy0) * r
        return g.origin_x + self.ix0 * r + 0.5 * wm, g.origin_y + self.iy0 * r + 0.5 * hm, wm, hm


def zoomed_in(g: GridGeometry, f: int, height_m: float, fov: float) -> bool:
    """Whether a camera ``height_m`` above the map with vertical field of view ``fov`` (rad)
    sees an overview texel (``f`` cells) larger than :data:`DETAIL_TEXEL_PX` pixels."""
    if f <= 1 or not (math.isfinite(height_m) and height_m > 0):
        return False
    visible_m = 2.0 * height_m * math.tan(0.5 * fov)
    texel_px = SCREEN_PX * (f * g.resolution) / visible_m
    return texel_px > DETAIL_TEXEL_PX


def patch_around(g: GridGeometry, x: float, y: float, *, cells: int = DETAIL_CELLS) -> Patch | None:
    """The detail patch centred on world ``(x, y)`` (clipped to the map; None if the point is
    far outside it)."""
    ix = int(math.floor((x - g.origin_x) / g.resolution))
    iy = int(math.floor((y - g.origin_y) / g.resolution))
    half = cells // 2
    if ix < -half or iy < -half or ix > g.width + half or iy > g.height + half:
        return None
    ix0 = min(max(ix - half, 0), max(g.width - cells, 0))
    iy0 = min(max(iy - half, 0), max(g.height - cells, 0))
    return Patch(ix0, iy0, min(ix0 + cells, g.width), min(iy0 + cells, g.height))


def inner(p: Patch, margin: int) -> Patch:
    """``p`` shrunk by ``margin`` cells on each side (the view must stay inside it)."""
    return Patch(p.ix0 + margin, p.iy0 + margin, p.ix1 - margin, p.iy1 - margin)


def overview_rgba_max(img: NDArray[np.uint8], f: int) -> NDArray[np.uint8]:
    """An (H, W, C) overlay reduced by ``f`` (per block and channel the maximum: a cell shown
    anywhere in the block shows)."""
    if f <= 1:
        return img
    chans = [_blocks(img[..., c].astype(np.int16), f, 0).max(axis=2) for c in range(img.shape[2])]
    return np.stack(chans, axis=-1).astype(np.uint8)


class DetailViews:
    """The per-client full-resolution patch of a big map (see the module doc).

    ``grid()`` returns the map shown now; :meth:`forget` drops every patch (a map switch).
    Camera updates arrive on viser's callback threads; each client's patch is replaced under
    a lock, never from the render loop.
    """

    def __init__(self, server: Any, grid: Callable[[], OccupancyGrid | None]) -> None:
        self.server = server
        self._grid = grid
        self._lock = threading.Lock()
        self._patches: dict[int, tuple[int, Patch]] = {}  # client id -> (grid id, patch)
        self._handles: dict[int, Any] = {}
        self.sent = 0  # patches sent (for tests and the benchmark)

        @server.on_client_connect
        def _(client: Any) -> None:
            @client.camera.on_update
            def _(cam: Any) -> None:
                try:
                    self.update(client, cam.position, cam.look_at, cam.fov)
                except Exception:  # a closed client, a map switch in between
                    log.debug("detail patch update dropped", exc_info=True)

        @server.on_client_disconnect
        def _(client: Any) -> None:
            with self._lock:
                self._patches.pop(client.client_id, None)
                self._handles.pop(client.client_id, None)

    def forget(self) -> None:
        """A new map: hide every client's patch (the next camera move makes a new one)."""
        with self._lock:
            self._patches.clear()
            for h in self._handles.values():
                try:
                    h.visible = False
                except Exception:
                    log.debug("detail patch of a closed client")

    def update(self, client: Any, position: Any, look_at: Any, fov: float) -> Patch | None:
        """Show, move or hide ``client``'s patch for its camera (world metres, radians)."""
        grid = self._grid()
        if grid is None:
            return None
        g = grid.geometry
        f = overview_factor(g.height, g.width)
        height = float(position[2]) - 0.0
        cid = client.client_id
        with self._lock:
            handle = self._handles.get(cid)
            if not zoomed_in(g, f, height, float(fov)):
                if handle is not None and handle.visible:
                    handle.visible = False
                self._patches.pop(cid, None)
                return None
            want = patch_around(g, float(look_at[0]), float(look_at[1]))
            if want is None:
                return None
            have = self._patches.get(cid)
            view = patch_around(g, float(look_at[0]), float(look_at[1]), cells=DETAIL_CELLS // 2)
            if have is not None and have[0] == id(grid) and view is not None:
                if inner(have[1], 0).contains(view):
                    return have[1]
            rgb = occupancy_rgb(grid.data[want.iy0 : want.iy1, want.ix0 : want.ix1])
            cx, cy, wm, hm = want.centre_m(g)
            if handle is None:
                handle = client.scene.add_image(
                    "/map/detail",
                    rgb,
                    wm,
                    hm,
                    format="png",
                    position=(cx, cy, Z_DETAIL),
                    cast_shadow=False,
                    receive_shadow=False,
                )
                self._handles[cid] = handle
            else:
                with client.atomic():
                    handle.image = rgb
                    handle.render_width = wm
                    handle.render_height = hm
                    handle.position = (cx, cy, Z_DETAIL)
                    handle.visible = True
            self._patches[cid] = (id(grid), want)
            self.sent += 1
            return want

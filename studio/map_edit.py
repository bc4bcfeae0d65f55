"""Map editing in the studio: paint or erase occupied / free / unknown cells with a brush, add
rectangles, undo; save as a map_server PGM + YAML (atomically, map_saver's values:
:func:`planner.world.maps.saver.save_map`) and use it at once (the simulation switches to the
saved map, keeping the start, goal, parameters and obstacles).

The strokes come from the client script (:mod:`studio.client_js`) while *edit on the map* is
ticked: ``paint`` messages carry the stroke's points (world metres; ``end`` on the last one),
``rectangle`` its two corners. The edited cells are shown at once, as tiles over the map
(only the tiles a message touches are sent: :mod:`studio.edit_overlay`); the simulation uses
the edited map after *Save and use*.
"""

from __future__ import annotations

import io
import logging
import threading
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import viser
from numpy.typing import NDArray

from planner.errors import HybridPlannerError
from planner.world.grid import OccupancyGrid
from planner.world.maps.map_server import load_map_yaml
from planner.world.maps.saver import save_map
from studio.core import StudioCore
from studio.edit_overlay import EditOverlay, Region
from studio.targets import Entry

log = logging.getLogger(__name__)

VALUES = {"occupied": 100, "free": 0, "unknown": -1}
SHAPES = ("brush", "rectangle")
MAX_UNDO = 30
MAX_POINTS = 5000


def _finite_xy(p: Any) -> tuple[float, float] | None:
    try:
        x, y = float(p[0]), float(p[1])
    except (TypeError, ValueError, IndexError):
        return None
    return (x, y) if np.isfinite(x) and np.isfinite(y) else None


def paint_stroke(
    data: NDArray[np.int8],
    grid: OccupancyGrid,
    pts: list[tuple[float, float]],
    radius: float,
    value: int,
) -> int:
    """Set every cell whose centre is within ``radius`` [m] of the polyline ``pts`` (world
    metres) to ``value`` in ``data`` (H, W) int8 (in place). Returns the cells changed."""
    g = grid.geometry
    res = g.resolution
    r = max(float(radius), 0.5 * res)
    p = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    if p.shape[0] == 0:
        return 0
    # points at most r / 2 apart along the stroke
    dense = [p[0]]
    for a, b in zip(p[:-1], p[1:], strict=False):
        n = int(np.ceil(np.hypot(*(b - a)) / (0.5 * r)))
        for k in range(1, n + 1):
            dense.append(a + (b - a) * k / n)
    q = np.asarray(dense)
    rc = int(np.ceil(r / res))
    # only the stroke's window is compared (a whole 2000 x 2000 copy per message is not needed)
    wx0 = max(int(np.floor((q[:, 0].min() - g.origin_x) / res)) - rc, 0)
    wx1 = min(int(np.floor((q[:, 0].max() - g.origin_x) / res)) + rc + 1, g.width)
    wy0 = max(int(np.floor((q[:, 1].min() - g.origin_y) / res)) - rc, 0)
    wy1 = min(int(np.floor((q[:, 1].max() - g.origin_y) / res)) + rc + 1, g.height)
    if wx0 >= wx1 or wy0 >= wy1:
        return 0
    before = data[wy0:wy1, wx0:wx1].copy()
    for x, y in q:
        cx = int(np.floor((x - g.origin_x) / res))
        cy = int(np.floor((y - g.origin_y) / res))
        x0, x1 = max(cx - rc, 0), min(cx + rc + 1, g.width)
        y0, y1 = max(cy - rc, 0), min(cy + rc + 1, g.height)
        if x0 >= x1 or y0 >= y1:
            continue
        ix = np.arange(x0, x1)
        iy = np.arange(y0, y1)
        wx = g.origin_x + (ix + 0.5) * res
        wy = g.origin_y + (iy + 0.5) * res
        inside = (wx[None, :] - x) ** 2 + (wy[:, None] - y) ** 2 <= r * r
        block = data[y0:y1, x0:x1]
        block[inside] = value
    return int(np.count_nonzero(before != data[wy0:wy1, wx0:wx1]))


def paint_rectangle(
    data: NDArray[np.int8],
    grid: OccupancyGrid,
    a: tuple[float, float],
    b: tuple[float, float],
    value: int,
) -> int:
    """Set the cells whose centres lie in the axis-aligned rectangle with corners ``a``, ``b``
    (world metres) to ``value``. Returns the cells changed."""
    g = grid.geometry
    res = g.resolution
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    x0 = max(int(np.ceil((lo[0] - g.origin_x) / res - 0.5)), 0)
    x1 = min(int(np.floor((hi[0] - g.origin_x) / res - 0.5)) + 1, g.width)
    y0 = max(int(np.ceil((lo[1] - g.origin_y) / res - 0.5)), 0)
    y1 = min(int(np.floor((hi[1] - g.origin_y) / res - 0.5)) + 1, g.height)
    if x0 >= x1 or y0 >= y1:
        return 0
    block = data[y0:y1, x0:x1]
    changed = int(np.count_nonzero(block != value))
    block[...] = value
    return changed


class MapEditor:
    """The Map tab and the strokes of one studio."""

    def __init__(self, core: StudioCore, switch: Any) -> None:
        self.core = core
        self._switch = switch  # Scenarios.switch(sc, entry, client)
        self._lock = threading.Lock()
        self.data: NDArray[np.int8] | None = None
        self._grid: OccupancyGrid | None = None
        self._undo: list[NDArray[np.int8]] = []
        self._in_stroke = False
        self.changed = 0
        self.bridge: Any = None
        self.saved: tuple[Path, Path] | None = None
        self.overlay: EditOverlay | None = None

    # ------------------------------------------------------------------ GUI

    def build(self, server: viser.ViserServer, tabs: Any, bridge: Any) -> None:
        gui = server.gui
        self.bridge = bridge
        with tabs.add_tab("Map", viser.Icon.BRUSH):
            self.edit_on = gui.add_checkbox(
                "edit on the map",
                False,
                hint="drag on the map to paint (clicks then do not set the goal)",
            )
            self.value = gui.add_dropdown(
                "paint",
                tuple(VALUES),
                initial_value="occupied",
                hint="occupied (wall), free (erase walls) or unknown",
            )
            self.shape = gui.add_dropdown(
                "shape", SHAPES, initial_value="brush", hint="a brush stroke or a rectangle"
            )
            self.radius = gui.add_slider(
                "brush radius [m]", min=0.02, max=2.0, step=0.01, initial_value=0.15
            )
            self.undo_btn = gui.add_button("Undo edit", icon=viser.Icon.ARROW_BACK_UP)
            self.save_name = gui.add_text("map name", "edited_map", hint="file name stem")
            self.save_btn = gui.add_button(
                "Save and use",
                icon=viser.Icon.DEVICE_FLOPPY,
                color="green",
                hint="map_server PGM + YAML (map_saver values); the simulation switches to it",
            )
            self.status = gui.add_markdown("*no edits*")
        for h in (self.edit_on, self.shape):
            h.on_update(lambda e: self._sync_config())

        @self.undo_btn.on_click
        def _(event: Any) -> None:
            self.undo(event.client)

        @self.save_btn.on_click
        def _(event: Any) -> None:
            self.save_and_use(str(self.save_name.value), event.client)

        bridge.on("paint", self._on_paint)
        bridge.on("rectangle", self._on_rectangle)

    def _sync_config(self) -> None:
        if self.bridge is not None:
            self.bridge.set_config(
                edit={"on": bool(self.edit_on.value), "shape": str(self.shape.value)}
            )

    # ------------------------------------------------------------------ editing

    def _base(self) -> OccupancyGrid:
        return self.core.scenario.map.grid

    def _ensure(self) -> tuple[OccupancyGrid, NDArray[np.int8]]:
        grid = self._base()
        if self._grid is not grid or self.data is None:
            self._grid = grid
            self.data = np.array(grid.data, dtype=np.int8, copy=True)
            self._undo.clear()
            self.changed = 0
        return grid, self.data

    def _region(self, grid: OccupancyGrid, pts: list[tuple[float, float]], r: float) -> Region:
        """The cells within ``r`` [m] of the points' bounding box (one cell of margin)."""
        g = grid.geometry
        p = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        lo = np.floor((p.min(axis=0) - r - np.array([g.origin_x, g.origin_y])) / g.resolution)
        hi = np.ceil((p.max(axis=0) + r - np.array([g.origin_x, g.origin_y])) / g.resolution)
        return int(lo[1]) - 1, int(hi[1]) + 2, int(lo[0]) - 1, int(hi[0]) + 2

    def _show(self, region: Region | None = None) -> None:
        """Draw the edits: only the tiles of ``region`` (None: all) are sent
        (:mod:`studio.edit_overlay`); the map layer stays as it is until *Save and use*."""
        server = self.core.server
        with self._lock:
            grid, data = self._ensure()
            if server is not None:
                if self.overlay is None:
                    self.overlay = EditOverlay(server)
                self.overlay.update(grid, data, region)
            n = int(np.count_nonzero(data != grid.data))
        self.status.content = (
            f"**{n} cells edited** (shown; the simulation uses them after *Save and use*); "
            f"{len(self._undo)} edit(s) to undo"
            if n
            else "*no edits*"
        )

    def _begin(self, data: NDArray[np.int8]) -> None:
        if not self._in_stroke:
            self._undo.append(data.copy())
            del self._undo[:-MAX_UNDO]
            self._in_stroke = True

    def _value(self) -> int:
        return VALUES.get(str(self.value.value), 100)

    def _on_paint(self, client: Any, msg: dict[str, Any]) -> None:
        raw = msg.get("pts")
        pts = [p for p in (_finite_xy(q) for q in (raw if isinstance(raw, list) else [])) if p]
        pts = pts[:MAX_POINTS]
        with self._lock:
            grid, data = self._ensure()
            if pts:
                self._begin(data)
                self.changed += paint_stroke(
                    data, grid, pts, float(self.radius.value), self._value()
                )
            if msg.get("end"):
                self._in_stroke = False
        if pts:
            self._show(self._region(grid, pts, float(self.radius.value)))

    def _on_rectangle(self, client: Any, msg: dict[str, Any]) -> None:
        a, b = _finite_xy(msg.get("a")), _finite_xy(msg.get("b"))
        if a is None or b is None:
            return
        with self._lock:
            grid, data = self._ensure()
            self._in_stroke = False
            self._begin(data)
            self._in_stroke = False
            paint_rectangle(data, grid, a, b, self._value())
        self._show(self._region(grid, [a, b], 0.0))

    def paint(self, pts: list[tuple[float, float]], client: Any = None) -> None:
        """One whole brush stroke (as the page sends it)."""
        self._on_paint(client, {"pts": [list(p) for p in pts], "end": True})

    def rectangle(self, a: tuple[float, float], b: tuple[float, float], client: Any = None) -> None:
        self._on_rectangle(client, {"a": list(a), "b": list(b)})

    def undo(self, client: Any = None) -> bool:
        with self._lock:
            self._ensure()
            if not self._undo:
                self.core.notify(client, "Undo edit", "nothing to undo")
                return False
            self.data = self._undo.pop()
            self._in_stroke = False
        self._show()
        return True

    # ------------------------------------------------------------------ save and use

    def save_and_use(self, name: str, client: Any = None) -> bool:
        """Save the edited map (PGM + YAML) and switch the simulation to it."""
        core = self.core
        stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in name.strip())[:64]
        stem = stem or "edited_map"
        with self._lock:
            grid, data = self._ensure()
            edited = OccupancyGrid(data.copy(), grid.resolution, grid.origin, source=f"{stem}.yaml")
        folder = core.export_dir or (core.tmpdir / "maps" if core.tmpdir else None)
        if folder is None:
            return False
        try:
            folder.mkdir(parents=True, exist_ok=True)
            yaml_path, image_path = save_map(edited, folder / f"{stem}.yaml")
            loaded = load_map_yaml(yaml_path)
        except (HybridPlannerError, OSError) as exc:
            core.notify(client, "Map not saved", str(exc), error=True)
            return False
        self.saved = (yaml_path, image_path)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.write(yaml_path, yaml_path.name)
            zf.write(image_path, image_path.name)
        from studio import clients

        core.last_download = (f"{stem}.zip", buf.getvalue())
        clients.send_download(client, f"{stem}.zip", buf.getvalue())
        try:
            sc = core.current_scenario().with_changes(map=loaded, map_path=yaml_path)
        except HybridPlannerError as exc:
            core.notify(client, "Map saved, not used", str(exc), error=True)
            return False
        if not self._switch(sc, Entry(f"map: {stem} (edited)", yaml_path, "upload"), client):
            return False
        with self._lock:
            self._undo.clear()
            self._grid = None
            self.data = None
        self.status.content = f"saved **{yaml_path.name}** + {image_path.name} and in use"
        core.notify(client, "Map saved", f"{yaml_path} (and {image_path.name}); in use now")
        return True

    def forget_overlay(self) -> None:
        """A map switch: the new map layer holds what the tiles showed (or another map)."""
        if self.overlay is not None:
            self.overlay.clear()

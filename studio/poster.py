"""The page's first picture: a server-rendered image of the map, shown until viser's own
client has drawn the scene.

viser's client (one 0.8 MB page: a zstd-packed React + three.js bundle) needs 3-5 s on a
2-core machine with software WebGL before its canvas shows anything, whatever the scene holds
(``python -m studio.bench --size 2000``: the bare-viser floor). So the studio's page carries,
in front of that canvas, a **poster**: one PNG of the current state, drawn by the video
export's renderer (:class:`studio.video.FrameRenderer`: map and costmap with the big-map
block reduction, path, trajectory, start, goal, robot, laser, caption) and put into the page
itself (a ``data:`` URL), so that it is there when the HTML is parsed, before viser's bundle
takes the browser's main thread. It fits the canvas once the canvas exists, says that the
interactive view is loading, takes no pointer events and goes once the scene shows the
map (its texture in the scene, the canvas at full opacity: the same test as
``studio.bench``'s "map visible"). The same PNG is served at :data:`POSTER_PATH`.

* :func:`inject` puts the poster's markup into viser's page;
* :class:`PosterPage` answers the two requests (the page with the poster, the poster PNG) for
  :func:`studio.server.origin_guard`, behind its origin checks, drawing off the event loop;
* :class:`PosterRenderer` draws the PNG, keeping the map layer of the last map and costmap
  and the PNG while nothing changed;
* :class:`LivePoster` serves the simulator studio's live state through both.
"""

from __future__ import annotations

import asyncio
import base64
import concurrent.futures
import gzip
import http
import io
import logging
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image
from websockets.datastructures import Headers
from websockets.http11 import Response

from planner.world.grid import OccupancyGrid
from studio.video import FrameRenderer

if TYPE_CHECKING:
    from studio.core import StudioCore
    from studio.render import RenderLoop

log = logging.getLogger(__name__)

#: Where the page fetches the poster PNG.
POSTER_PATH = "/hp-poster.png"
#: Longest side of the poster's map (px): the big-map overview's size.
POSTER_PX = 1024
#: A poster not drawn within this is left out (the page is not held back for it; the drawing
#: goes on and the next page has it).
RENDER_TIMEOUT_S = 1.0

#: The markup put before ``</body>`` (``{src}``: the poster's ``data:`` URL): the poster over
#: the whole window, fitted to viser's canvas once it exists, removed once the scene shows the
#: map (or after 120 s, or when the image cannot be shown).
POSTER_HTML = (
    '<div id="hp-poster" style="position:fixed;left:0;top:0;width:100vw;height:100vh;'
    "z-index:5;background:#ffffff;pointer-events:none;"
    'display:flex;align-items:center;justify-content:center;">'
    '<img id="hp-poster-img" src="{src}" alt="the map" '
    'style="max-width:100%;max-height:100%;object-fit:contain;" '
    "onerror=\"document.getElementById('hp-poster').remove()\">"
    '<div id="hp-poster-note" style="position:absolute;left:10px;bottom:8px;'
    'font:13px sans-serif;color:#333;background:rgba(255,255,255,.8);padding:2px 6px;">'
    "loading the interactive view&hellip;</div></div>"
    "<script>(function(){"
    "var el=document.getElementById('hp-poster'),t0=performance.now(),seen=null;"
    # never a forced style or layout: the canvas is measured by a ResizeObserver (after
    # layout), the opacity read from its inline style (viser's fade-in sets it there)
    "function fit(c){var r=c.getBoundingClientRect();if(r.width>0&&r.height>0){"
    "el.style.left=r.left+'px';el.style.top=r.top+'px';el.style.width=r.width+'px';"
    "el.style.height=r.height+'px';}}"
    "function shown(m){var n=m.nodeRefFromName&&m.nodeRefFromName['/map/grid'],t=false;"
    "if(n&&n.traverse)n.traverse(function(o){var i=o.material&&o.material.map&&"
    "o.material.map.image;if(i&&i.width>2)t=true;});"
    "return t&&parseFloat(m.canvas.style.opacity||'1')>=0.99;}"
    "function tick(){if(!el.isConnected)return;var m=window.__viserMutable,c=m&&m.canvas;"
    "if(c&&c!==seen&&window.ResizeObserver){seen=c;"
    "new ResizeObserver(function(){if(el.isConnected)fit(c);}).observe(c);}"
    "if((c&&shown(m))||performance.now()-t0>120000){el.remove();return;}"
    "setTimeout(tick,100);}tick();})();</script>"
)


def poster_html(png: bytes) -> str:
    """:data:`POSTER_HTML` showing ``png``."""
    return POSTER_HTML.replace("{src}", "data:image/png;base64," + base64.b64encode(png).decode())


def inject(page: str, png: bytes) -> str:
    """viser's page with the poster of ``png`` (:func:`poster_html`) before its ``</body>``
    (unchanged without one)."""
    at = page.rfind("</body>")
    if at < 0:
        return page
    return page[:at] + poster_html(png) + page[at:]


def png_bytes(rgb: NDArray[np.uint8]) -> bytes:
    """(H, W, 3) uint8 -> PNG (fast zlib level: a 1000 x 1000 poster in ~30 ms)."""
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb)).save(buf, format="PNG", compress_level=1)
    return buf.getvalue()


class PosterRenderer:
    """Draws posters, keeping the map layer (:class:`studio.video.FrameRenderer`) of the last
    grid and costmap and the last PNG while its ``state`` key is the same. Thread-safe.

    A new grid costs one layer build (~0.2-0.4 s for 2000 x 2000 cells); a new costmap
    version on the same grid rebuilds the layer at most every :attr:`layer_every_s` seconds
    (an obstacle layer changes the costmap all the time; meanwhile the last layer is drawn);
    a moved robot costs only the drawing and the PNG (~40-100 ms)."""

    def __init__(self, *, max_side: int = POSTER_PX, layer_every_s: float = 2.0) -> None:
        self.max_side = max_side
        self.layer_every_s = layer_every_s
        self._lock = threading.Lock()
        # (grid, costmap key, monotonic time of the build): the grid itself is kept, so its
        # identity cannot be taken by another grid
        self._key: tuple[OccupancyGrid, object, float] | None = None
        self._frames: FrameRenderer | None = None
        self._png: tuple[object, bytes] | None = None

    def render(
        self,
        grid: OccupancyGrid,
        snapshot: Any,
        *,
        cost: NDArray[np.uint8] | None = None,
        cost_key: object = None,
        robot_radius: float,
        goal_tolerance: float,
        state: object = None,
    ) -> bytes:
        """The poster of ``snapshot`` (a ``planner.sim.simulator.Snapshot``) on ``grid``
        with the costmap ``cost`` (H, W) uint8 (or none) as PNG bytes. ``cost_key`` names the
        costmap's version; ``state`` names the whole drawn state (the same state and layer,
        not None: the kept PNG is returned)."""
        ck = cost_key if cost is not None else None
        with self._lock:
            now = time.monotonic()
            kept = self._key
            stale = (
                self._frames is None
                or kept is None
                or kept[0] is not grid
                or (kept[1] != ck and now - kept[2] >= self.layer_every_s)
            )
            if stale:
                self._frames = FrameRenderer(grid, cost, max_side=self.max_side)
                self._key = (grid, ck, now)
                self._png = None
            frames = self._frames
            assert frames is not None
            if state is not None and self._png is not None and self._png[0] == state:
                return self._png[1]
            png = png_bytes(frames.render(snapshot, robot_radius, goal_tolerance))
            self._png = (state, png) if state is not None else None
            return png


class PosterPage:
    """Serves the page with the poster and the poster PNG (:meth:`respond`), for the HTTP
    handler of :func:`studio.server.origin_guard`.

    ``poster`` (set once the studio's scene exists; None: no poster, viser's page as it is)
    returns the PNG bytes or None; it runs on a worker thread, never on the server's event
    loop, and is given :data:`RENDER_TIMEOUT_S` (past that, or if it fails, the page is
    served without a poster)."""

    def __init__(self) -> None:
        self.poster: Callable[[], bytes | None] | None = None
        self._viser_page: tuple[bytes, str] | None = None
        #: the last page built: (viser's body, poster PNG, gzipped) -> its bytes
        self._built: tuple[bytes, bytes, bool, bytes] | None = None
        # one drawing at a time, on a worker of its own: requests during a drawing share it
        self._pool = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="studio-poster")
        self._inflight: concurrent.futures.Future[bytes | None] | None = None
        self._inflight_lock = threading.Lock()

    def close(self) -> None:
        """No more posters; waits for a drawing under way (at most a few tenths of a
        second)."""
        self.poster = None
        self._pool.shutdown(wait=True, cancel_futures=True)

    def respond(
        self, connection: Any, request: Any, inner: Callable[[Any, Any], Any] | None
    ) -> Any:
        """The response to ``request`` (after the origin checks): for ``/``, viser's page with
        the poster in it, and at :data:`POSTER_PATH` the poster PNG (both coroutines: drawn
        off the event loop); anything else as ``inner`` (viser's handler) answers."""
        path = request.path.partition("?")[0]
        if self.poster is not None and request.headers.get("Upgrade") != "websocket":
            if path == POSTER_PATH:
                return self._poster_response()
            if path in ("/", "/index.html"):
                response = inner(connection, request) if inner is not None else None
                return self._page_response(response)
        return inner(connection, request) if inner is not None else None

    async def _png(self) -> bytes | None:
        fn = self.poster
        if fn is None:
            return None
        try:
            with self._inflight_lock:
                fut = self._inflight
                if fut is None or fut.done():
                    fut = self._inflight = self._pool.submit(fn)
            # shielded: a request that gives up does not cancel the drawing others wait for
            return await asyncio.wait_for(
                asyncio.shield(asyncio.wrap_future(fut)), RENDER_TIMEOUT_S
            )
        except Exception as exc:  # no poster then: the page shows viser's own loading
            log.warning("no poster: %s", exc or type(exc).__name__)
            return None

    def _html_of(self, body: bytes, gzipped: bool) -> str:
        """viser's page, decoded (kept: it does not change while the server runs)."""
        kept = self._viser_page
        if kept is not None and kept[0] is body:
            return kept[1]
        html = (gzip.decompress(body) if gzipped else body).decode("utf-8")
        self._viser_page = (body, html)
        return html

    async def _page_response(self, response: Any) -> Any:
        if not isinstance(response, Response) or response.status_code != 200:
            return response
        ctype = response.headers.get("Content-Type", "")
        if not ctype.startswith("text/html"):
            return response
        gzipped = response.headers.get("Content-Encoding") == "gzip"
        png = await self._png()
        if not png:
            return response

        def build() -> bytes:
            body = bytes(response.body)
            kept = self._built
            if kept is not None and kept[0] is body and kept[1] is png and kept[2] == gzipped:
                return kept[3]  # nothing changed since the last page: the same bytes
            page = inject(self._html_of(body, gzipped), png).encode("utf-8")
            out = gzip.compress(page, compresslevel=1, mtime=0) if gzipped else page
            self._built = (body, png, gzipped, out)
            return out

        try:
            body = await asyncio.to_thread(build)
        except Exception as exc:  # never a broken page: viser's own, with one line logged
            log.warning("page served without its poster: %s", exc or type(exc).__name__)
            return response
        headers = Headers(
            [
                ("Content-Type", ctype),
                ("Content-Length", str(len(body))),
                ("Content-Encoding", "gzip" if gzipped else "identity"),
            ]
        )
        return Response(200, "OK", headers, body)

    async def _poster_response(self) -> Response:
        data = await self._png()
        if not data:
            return Response(
                http.HTTPStatus.NOT_FOUND, "NOT FOUND", Headers([("Content-Length", "0")]), b""
            )
        headers = Headers(
            [
                ("Content-Type", "image/png"),
                ("Content-Length", str(len(data))),
                ("Cache-Control", "no-store"),
            ]
        )
        return Response(200, "OK", headers, data)


class LivePoster:
    """The simulator studio's poster: :attr:`page` (give it to
    :func:`studio.server.create_server`) draws the live map, costmap and run with
    :attr:`renderer` once :meth:`start` was called; :meth:`start` also draws the first
    poster in the background, once the render loop has the costmap, so that the first page
    does not wait for the map layer's build."""

    def __init__(self, core: StudioCore, render: RenderLoop) -> None:
        self.core = core
        self.render = render
        self.page = PosterPage()
        self.renderer = PosterRenderer()
        self._warm: threading.Thread | None = None

    def png(self) -> bytes | None:
        """The poster PNG of the live state (on a server worker thread); None before the
        studio runs or after it stopped."""
        core = self.core
        runner = core.runner
        if runner is None or core.scene is None or core.stopped:
            return None
        params = runner.params
        version = runner.version  # before the snapshot: a newer picture, never an older one
        cm = self.render.live_costmap()
        if cm is not None and cm[0][0] != core.generation:  # the map before a switch
            cm = None
        radius = float(params.robot.robot_radius)
        tolerance = float(params.local_planner.xy_goal_tolerance)
        return self.renderer.render(
            core.scenario.map.grid,
            runner.latest(),
            cost=cm[1] if cm is not None else None,
            cost_key=cm[0] if cm is not None else None,
            robot_radius=radius,
            goal_tolerance=tolerance,
            state=(version, radius, tolerance),
        )

    def start(self) -> None:
        """Serve posters (the studio's runner and scene exist) and draw the first one."""
        self.page.poster = self.png
        self._warm = threading.Thread(target=self._first, name="studio-poster-warm", daemon=True)
        self._warm.start()

    def close(self) -> None:
        """No more posters; a drawing under way is waited for."""
        self.page.close()
        if self._warm is not None:
            self._warm.join(timeout=5.0)

    def _first(self) -> None:
        deadline = time.monotonic() + 10.0
        while self.render.live_costmap() is None and time.monotonic() < deadline:
            if self.core.stopped:
                return
            time.sleep(0.05)
        if self.core.stopped:
            return
        try:
            self.png()
        except Exception:  # the page's own request draws it (or serves no poster)
            log.debug("poster warm-up failed", exc_info=True)

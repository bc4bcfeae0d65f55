"""Studio responsiveness benchmark (a command, not a test).

Measures, server side, on a ~1000 x 1000 cell map (5 x 6 tiled houses, 50 x 48 m):

* goal drag: a gizmo "update" is simulated every 50 ms (20 Hz, like viser's drag events)
  through :meth:`studio.app.Studio.request_goal`; latency = posting the request -> the path
  handle assigned with the new plan (A* on the simulation thread included);
* render loop: frames per second and frame times while the simulation runs at 10x.

* with ``--size N`` (e.g. 2000): on an N x N cell map instead (tiled houses cropped to N x N,
  deterministic), and the **first picture**: headless Chromium (Debian's, via Playwright)
  opens the page and the time from navigation start until the map is visible is measured:
  its texture is in the scene and viser's canvas has faded in to full opacity (viser keeps the
  canvas at 5 % opacity until its environment map is ready; the studio has none). Also when
  viser's client connected, when the texture arrived, and the websocket bytes received by then;
  with the big-map overview (:mod:`studio.big_map`), without it (the full-resolution layers)
  and, as the floor, for a bare viser page with one small image (with viser's default
  environment map, and without one as the studio), all in the same process; and, to tell
  the GUI's share from the scene's, two copies of the studio's page on servers configured as
  the studio's: its scene messages alone (no GUI) and its GUI messages alone (with one small
  image as the map); per page also the CPU seconds Chromium used until the map was visible
  (all its processes: a figure the machine's load inflates much less than wall time);
  plus the server-side build + PNG encode time of each layer. Also when the studio's
  **poster** (:mod:`studio.poster`: a server-rendered picture of the map in the page itself,
  shown until viser's scene has the map) was on screen, and what it costs viser's scene: warm
  pages with and without it, alternated in one browser.

Usage::

    python -m studio.bench [--seconds 10] [--size 2000] [--pages 3]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planner.world.grid import OccupancyGrid
from planner.world.mapgen import tiled_house
from planner.world.maps import save_map
from studio.app import Studio


def _pct(values: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(values), q)) if values else float("nan")


def _drag(st: Studio, points: list[tuple[float, float]], period: float) -> list[float]:
    """Post drag updates every ``period`` s; latencies (s) of the updates that were planned
    (superseded ones are skipped, as in the studio: latest wins). Also prints A* times."""
    futs = []
    for i, p in enumerate(points):
        futs.append(st.request_goal(p, final=i == len(points) - 1))
        time.sleep(period)
    futs[-1].result(120)
    done = [f.result() for f in futs if f.done() and f.result().ok]
    if done:
        plan = [r.planning_time for r in done]
        print(
            f"  A* planning time median {1e3 * statistics.median(plan):.1f} ms, "
            f"max {1e3 * max(plan):.1f} ms; {len(futs) - len(done)} of {len(futs)} updates "
            "superseded or refused"
        )
    return [r.latency for r in done]


def square_map(n: int) -> OccupancyGrid:
    """An ``n`` x ``n`` cell map (5 cm cells): tiled houses cropped to size (deterministic)."""
    tile_h, tile_w = tiled_house(1, 1).data.shape
    big = tiled_house(-(-n // tile_w), -(-n // tile_h))
    return OccupancyGrid(
        np.ascontiguousarray(big.data[:n, :n]),
        resolution=big.resolution,
        origin=big.origin,
        source=f"studio.bench:square_{n}",
    )


FIRST_PICTURE_JS = """
() => new Promise((resolve) => {
  const marks = {};
  const poll = () => {
    const now = performance.now();
    const m = window.__viserMutable;
    if (m && marks.connected === undefined) marks.connected = now;
    // the studio's poster (studio.poster): its PNG decoded and in the page
    const img = document.getElementById('hp-poster-img');
    if (marks.poster === undefined && img?.complete && img.naturalWidth > 0) marks.poster = now;
    const node = m?.nodeRefFromName?.['/map/grid'];
    let tex = null;
    node?.traverse?.((o) => { if (o.material?.map?.image?.width > 2) tex = o.material.map; });
    if (tex !== null && marks.texture === undefined) {
      marks.texture = now;
      marks.html = performance.getEntriesByType('navigation')[0]?.domContentLoadedEventEnd ?? -1;
    }
    // what the user sees: viser fades its canvas in from 5 % opacity once its environment
    // map is ready; the picture is there when the texture is and the canvas is opaque
    const c = m?.canvas;
    if (tex !== null && c && parseFloat(getComputedStyle(c).opacity) >= 0.99) {
      marks.visible = now;
      resolve(marks);
      return;
    }
    if (now > 120000) { resolve(marks); return; }
    setTimeout(poll, 5);
  };
  poll();
})
"""


@dataclass(frozen=True)
class PageOpen:
    """One fresh page: seconds from navigation start to the page's HTML parsed, viser's client
    running (``window.__viserMutable``), the map texture in the scene, and the map visible
    (texture in the scene and viser's canvas faded in to full opacity: the first picture);
    websocket bytes the page received until then; CPU seconds all Chromium processes used
    from navigation until the map was visible (NaN without psutil)."""

    html: float
    connected: float
    texture: float
    visible: float
    ws_bytes: int
    cpu: float = float("nan")
    poster: float = float("inf")


def chromium_cpu_seconds() -> float:
    """CPU seconds (user + system) used so far by the Chromium processes this process started
    (through Playwright's driver); NaN when psutil is not installed."""
    try:
        import psutil
    except ImportError:
        return float("nan")
    total = 0.0
    for proc in psutil.Process().children(recursive=True):
        try:
            if "chrom" in proc.name():
                t = proc.cpu_times()
                total += t.user + t.system
        except psutil.Error:  # a process that ended meanwhile
            continue
    return total


def first_picture_pages(
    url: str, runs: int = 3, before: Callable[[int], None] | None = None
) -> list[PageOpen]:
    """Open ``url`` in ``runs`` fresh pages of one headless Chromium (the first page of a
    browser is cold: its caches and GPU process start with it); ``before(i)`` is called
    before page ``i`` is opened."""
    from playwright.sync_api import sync_playwright

    out = []
    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path="/usr/bin/chromium",
            headless=True,
            args=[
                "--no-sandbox",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--disable-dev-shm-usage",
            ],
        )
        try:
            for i in range(runs):
                if before is not None:
                    before(i)
                page = browser.new_page(viewport={"width": 1280, "height": 800})
                got: list[int] = []

                def on_ws(ws: Any, got: list[int] = got) -> None:
                    ws.on("framereceived", lambda d: got.append(len(d)))

                page.on("websocket", on_ws)
                cpu0 = chromium_cpu_seconds()
                page.goto(url, wait_until="commit")
                m = page.evaluate(FIRST_PICTURE_JS)
                cpu = chromium_cpu_seconds() - cpu0
                nbytes = sum(got)
                out.append(
                    PageOpen(
                        html=float(m.get("html", -1)) / 1e3,
                        connected=float(m.get("connected", -1)) / 1e3,
                        texture=float(m["texture"]) / 1e3 if "texture" in m else float("inf"),
                        visible=float(m["visible"]) / 1e3 if "visible" in m else float("inf"),
                        ws_bytes=nbytes,
                        cpu=cpu,
                        poster=float(m["poster"]) / 1e3 if "poster" in m else float("inf"),
                    )
                )
                page.close()
        finally:
            browser.close()
    return out


def _poster_ab(st: Studio, *, pages: int) -> tuple[list[PageOpen], list[PageOpen]]:
    """(pages with the poster, pages without it) of ``st``, alternated in one browser after a
    discarded warm-up page: what the poster costs viser's scene."""
    page = st._poster.page
    poster = page.poster

    def before(i: int) -> None:
        page.poster = poster if i % 2 == 0 else None

    try:
        opened = first_picture_pages(st.url, runs=1 + 2 * pages, before=before)
    finally:
        page.poster = poster
    return opened[2::2], opened[1::2]


def _first_picture(
    ypath: Path, *, overview: bool, pages: int
) -> tuple[float, list[PageOpen], dict[str, list[PageOpen]]]:
    """(studio start s, pages, the split pages of :func:`_split_pages` and the poster A/B of
    :func:`_poster_ab`: only with the overview) with or without the big-map overview."""
    from studio import big_map

    saved = big_map.OVERVIEW_PX
    big_map.OVERVIEW_PX = saved if overview else 10**9
    try:
        t0 = time.perf_counter()
        st = Studio(ypath, port=0, real_time_factor=1.0)
        st.start()
        started = time.perf_counter() - t0
        try:
            st.pause().result(10)
            opened = first_picture_pages(st.url, runs=pages)
            split = _split_pages(st, pages=pages) if overview else {}
            if overview:
                split["poster"], split["no poster"] = _poster_ab(st, pages=pages)
            return started, opened, split
        finally:
            st.stop()
    finally:
        big_map.OVERVIEW_PX = saved


def _split_pages(st: Studio, *, pages: int) -> dict[str, list[PageOpen]]:
    """The studio's page taken apart: pages of a server configured as the studio's
    (:func:`studio.server.create_server`) that holds a copy of the messages a new client of
    ``st`` is sent, either its scene messages alone ("scene") or its GUI messages alone plus
    one 64 x 64 image at ``/map/grid`` as the map ("gui"). Copied from viser's message
    buffer (internal, viser 1.1); the copies do not answer the page's studio script."""
    from studio.server import create_server, stop_server

    server = st.server
    assert server is not None
    buffer = server._websock_server._broadcast_buffer
    with buffer.buffer_lock:
        messages = list(buffer.message_from_id.values())
    out: dict[str, list[PageOpen]] = {}
    for part in ("scene", "gui"):
        copy = create_server("127.0.0.1", 0, label="studio.bench copy")
        try:
            for msg in messages:
                if type(msg).__name__.startswith("Gui") == (part == "gui"):
                    copy._websock_server.queue_message(msg)
            if part == "gui":
                img = np.full((64, 64, 3), 200, np.uint8)
                copy.scene.add_image("/map/grid", img, 10.0, 10.0, format="png")
            out[part] = first_picture_pages(f"http://127.0.0.1:{copy.get_port()}", runs=pages)
        finally:
            stop_server(copy)
    return out


def _bare_viser_pages(*, environment_map: bool = True, pages: int = 3) -> list[PageOpen]:
    """The floor: a bare viser server whose scene holds one small image at ``/map/grid``
    (viser's own client load, no studio GUI, no big layers), with viser's default
    environment map or, as the studio, without one and without shadows."""
    import viser

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        if not environment_map:
            server.scene.configure_environment_map(None)
            server.scene.configure_default_lights(enabled=True, cast_shadow=False)
        img = np.full((64, 64, 3), 200, np.uint8)
        server.scene.add_image("/map/grid", img, 10.0, 10.0, format="png")
        return first_picture_pages(f"http://127.0.0.1:{server.get_port()}", runs=pages)
    finally:
        server.stop()


def _pages_line(what: str, pages: list[PageOpen]) -> str:
    more = pages[1:] or pages
    c = pages[0]

    def med(xs: list[float]) -> float:
        return statistics.median(xs)

    poster = ""
    if any(math.isfinite(p.poster) for p in pages):
        poster = (
            f"the studio's poster (server-rendered map) shown {c.poster:.2f} s on a fresh "
            f"browser, {med([p.poster for p in more]):.2f} s median of {len(more)} more pages "
            f"(range {min(p.poster for p in more):.2f}-{max(p.poster for p in more):.2f} s); "
            "viser's scene: "
        )
    return (
        f"first picture, {what}: {poster}"
        f"page open -> map visible {c.visible:.2f} s on a fresh browser "
        f"(html {c.html:.2f} s, viser client connected {c.connected:.2f} s, map texture "
        f"{c.texture:.2f} s), {med([p.visible for p in more]):.2f} s median of {len(more)} more "
        f"pages (range {min(p.visible for p in more):.2f}-{max(p.visible for p in more):.2f} s; "
        f"connected {med([p.connected for p in more]):.2f} s, texture "
        f"{med([p.texture for p in more]):.2f} s); Chromium CPU until visible "
        f"{c.cpu:.2f} s fresh, {med([p.cpu for p in more]):.2f} s median warm; "
        f"{pages[0].ws_bytes / 1e3:.0f} kB over the websocket by then"
    )


def first_picture_figures(ypath: Path, *, pages: int = 3) -> None:
    """Print page open -> map visible for the overview (and the studio's page split into its
    scene and its GUI), the full-resolution reference and the bare-viser floors (all in this
    process, one after the other)."""
    for overview in (True, False):
        started, opened, split = _first_picture(ypath, overview=overview, pages=pages)
        what = "overview + detail" if overview else "full resolution (reference)"
        print(f"studio start ({what}) {started:.2f} s")
        print(_pages_line(what, opened))
        for part, label in (
            ("scene", "a copy of the studio's scene alone (no GUI)"),
            ("gui", "a copy of the studio's GUI alone (one 64 x 64 image as the map)"),
        ):
            if part in split:
                print(_pages_line(label, split[part]))
        if "poster" in split:
            on, off = split["poster"], split["no poster"]

            def med(xs: list[PageOpen]) -> float:
                return statistics.median(p.visible for p in xs)

            print(
                f"poster A/B ({len(on)} + {len(off)} warm pages alternated, one browser): "
                f"viser's scene shows the map {med(on):.2f} s with the poster "
                f"({', '.join(f'{p.visible:.2f}' for p in on)}), {med(off):.2f} s without "
                f"({', '.join(f'{p.visible:.2f}' for p in off)}); the poster itself "
                f"{statistics.median(p.poster for p in on):.2f} s median"
            )
    floor = _bare_viser_pages(pages=pages)
    print(_pages_line("bare viser page, one 64 x 64 image (floor)", floor))
    floor = _bare_viser_pages(environment_map=False, pages=pages)
    print(
        _pages_line(
            "bare viser page without environment map and shadows, as the studio (floor)", floor
        )
    )


def layer_figures(grid: OccupancyGrid) -> None:
    """Print, per map layer, what one client is sent: texels, PNG bytes and encode time, for
    the overview (studio.big_map) and the full-resolution reference, in this process."""
    from viser._scene_api import _encode_image_binary  # internal (viser 1.1): viser's encoder

    from planner.config.params import Params
    from planner.navigation.setup import build_costmap
    from studio import big_map as BM
    from studio import layers as L

    cost = build_costmap(grid, Params()).cost
    f = BM.overview_factor(*grid.data.shape)
    for label, k in (("overview", f), ("full resolution (reference)", 1)):
        t0 = time.perf_counter()
        occ = L.occupancy_rgb(BM.reduce_occupancy(grid.data, k))
        _, occ_png = _encode_image_binary(occ, "png")
        t1 = time.perf_counter()
        cm = L.costmap_rgba(BM.reduce_cost(cost, k))
        _, cm_png = _encode_image_binary(cm, "png")
        t2 = time.perf_counter()
        print(
            f"layers, {label}: map {occ.shape[1]} x {occ.shape[0]} texels, "
            f"{len(occ_png) / 1e3:.0f} kB PNG, built + encoded in {1e3 * (t1 - t0):.0f} ms; "
            f"costmap {len(cm_png) / 1e3:.0f} kB PNG in {1e3 * (t2 - t1):.0f} ms"
        )


def _edit_figures(st: Studio, at: tuple[float, float], messages: int = 20) -> None:
    """Map editing: server time per brush-stroke message (24 points, as the page sends them),
    tiles sent (studio.edit_overlay), against re-sending the whole edited map layer (what a
    message cost before), in this process."""
    from planner.world.grid import OccupancyGrid as Grid

    ed = st.map_editor
    scene = st.scene
    assert scene is not None
    x, y = at
    per: list[float] = []
    sent0 = ed.overlay.sent if ed.overlay is not None else 0
    for m in range(messages):
        pts = [(x + 0.05 * (24 * m + k) * 0.2, y + 0.05 * k * 0.1) for k in range(24)]
        t0 = time.perf_counter()
        ed._on_paint(None, {"pts": [list(q) for q in pts], "end": m == messages - 1})
        per.append(time.perf_counter() - t0)
    sent = (ed.overlay.sent if ed.overlay is not None else 0) - sent0
    grid, data = ed._ensure()
    full: list[float] = []
    for _ in range(3):
        t0 = time.perf_counter()
        scene.set_map(Grid(data.copy(), grid.resolution, grid.origin, source=grid.source))
        full.append(time.perf_counter() - t0)
    scene.set_map(grid)
    ed.undo()
    print(
        f"map edit: {messages} stroke messages of 24 points, {1e3 * statistics.median(per):.1f} ms"
        f" median per message (max {1e3 * max(per):.1f} ms), {sent} tiles sent; re-sending the "
        f"whole map layer instead (the old way, same process): {1e3 * statistics.median(full):.0f}"
        " ms per message, plus the costmap re-send it triggered"
    )


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=10.0, help="render-loop measuring time")
    ap.add_argument(
        "--size", type=int, default=0, help="an N x N cell map (e.g. 2000) and the first picture"
    )
    ap.add_argument(
        "--pages",
        type=int,
        default=3,
        help="with --size: pages opened per case (the first in a fresh browser; default 3)",
    )
    args = ap.parse_args(argv)
    if args.size and not 50 <= args.size <= 4000:
        print("error: --size must be 50 to 4000 cells", file=sys.stderr)
        return 2
    if not 1 <= args.pages <= 50:
        print("error: --pages must be 1 to 50", file=sys.stderr)
        return 2
    grid = square_map(args.size) if args.size else tiled_house(5, 6)
    with tempfile.TemporaryDirectory() as tmp:
        ypath, _ = save_map(grid, Path(tmp) / "big.yaml")
        if args.size:
            layer_figures(grid)
            try:
                import playwright  # noqa: F401
            except ImportError:
                print("first picture: skipped (no playwright)")
            else:
                if Path("/usr/bin/chromium").exists():
                    first_picture_figures(ypath, pages=args.pages)
        st = Studio(ypath, port=0, real_time_factor=10.0)
        st.start()
        runner = st.runner
        assert runner is not None
        try:
            g = grid.geometry
            print(f"map {g.width} x {g.height} cells, {g.size_m[0]:.0f} x {g.size_m[1]:.0f} m")
            runner.call(lambda s: s.plan_now()).result(120)  # JIT warm-up, first plan
            snap = runner.latest()
            sx, sy = snap.pose.x, snap.pose.y
            free = runner.call(lambda s: s.planner.is_traversable).result(120)

            def free_points(cx: float, cy: float, r: float, n: int) -> list[tuple[float, float]]:
                out = []
                for k in range(n * 4):
                    a = 2 * np.pi * k / (n * 4)
                    p = (cx + r * np.cos(a) * (1 + 0.3 * np.sin(5 * a)), cy + r * np.sin(a))
                    if bool(free(np.array(p))):
                        out.append(p)
                return out[:n]

            _drag(st, free_points(sx, sy, 3.0, 6), 0.05)  # warm-up: the previews' first compile
            for label, radius in (
                ("local drag (goal ~2 m from the robot)", 2.0),
                ("room drag (goal ~6 m from the robot)", 6.0),
            ):
                pts = free_points(sx, sy, radius, 60)
                lat = _drag(st, pts, 0.05)
                print(
                    f"{label}: {len(lat)} updates, latency median "
                    f"{1e3 * statistics.median(lat):.1f} ms, p95 {1e3 * _pct(lat, 95):.1f} ms, "
                    f"max {1e3 * max(lat):.1f} ms"
                )
            far = (g.origin_x + g.size_m[0] - 3.0, g.origin_y + g.size_m[1] - 3.0)
            pts = free_points(*far, 1.5, 30)
            lat = _drag(st, pts, 0.05)
            if lat:
                far_m = float(np.hypot(far[0] - sx, far[1] - sy))
                print(
                    f"whole-map drag (goal ~{far_m:.0f} m away): {len(lat)} updates, "
                    f"latency median "
                    f"{1e3 * statistics.median(lat):.1f} ms, p95 {1e3 * _pct(lat, 95):.1f} ms"
                )
            _edit_figures(st, free_points(sx, sy, 6.0, 1)[0])
            st.reset().result(120)
            st.play().result(120)
            time.sleep(1.0)
            st.stats.frame_times.clear()
            f0, t0 = st.stats.frames, time.perf_counter()
            time.sleep(args.seconds)
            frames, dt = st.stats.frames - f0, time.perf_counter() - t0
            ft = list(st.stats.frame_times)
            slow = sum(1 for x in ft if x > 1.0 / 30.0)
            print(
                f"render loop with the sim at {runner.real_time_factor:g}x "
                f"({runner.steps_per_second:.0f} sim steps/s): {frames / dt:.1f} frames/s, "
                f"frame time median {1e3 * statistics.median(ft):.2f} ms, "
                f"p95 {1e3 * _pct(ft, 95):.2f} ms, max {1e3 * max(ft):.2f} ms, "
                f"{slow} of {len(ft)} frames over 33 ms"
            )
        finally:
            st.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

"""Studio responsiveness benchmark (a command, not a test).

Measures, server side, on a ~1000 x 1000 cell map (5 x 6 tiled houses, 50 x 48 m):

* goal drag: a gizmo "update" is simulated every 50 ms (20 Hz, like viser's drag events)
  through :meth:`studio.app.Studio.request_goal`; latency = posting the request -> the path
  handle assigned with the new plan (A* on the simulation thread included);
* render loop: frames per second and frame times while the simulation runs at 10x.

* with ``--size N`` (e.g. 2000): on an N x N cell map instead (tiled houses cropped to N x N,
  deterministic), and the **first picture**: headless Chromium (Debian's, via Playwright)
  opens the page and the time from navigation start until the map's texture is in the scene
  is measured, with the big-map overview (:mod:`studio.big_map`) and, as the reference in the
  same process, without it (the full-resolution layers).

Usage::

    python -m studio.bench [--seconds 10] [--size 2000]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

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
  const t0 = performance.now();
  const poll = () => {
    const m = window.__viserMutable;
    const node = m?.nodeRefFromName?.['/map/grid'];
    let tex = null;
    node?.traverse?.((o) => { if (o.material?.map?.image?.width > 2) tex = o.material.map; });
    if (tex !== null) { resolve(performance.now()); return; }
    if (performance.now() - t0 > 120000) { resolve(-1); return; }
    requestAnimationFrame(poll);
  };
  poll();
})
"""


def first_picture_seconds(url: str, runs: int = 2) -> list[float]:
    """Seconds from navigation start to the map's texture in the scene, per fresh page."""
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
            for _ in range(runs):
                page = browser.new_page(viewport={"width": 1280, "height": 800})
                page.goto(url, wait_until="commit")
                t = float(page.evaluate(FIRST_PICTURE_JS))
                out.append(t / 1e3 if t >= 0 else float("inf"))
                page.close()
        finally:
            browser.close()
    return out


def _first_picture(ypath: Path, *, overview: bool) -> tuple[float, list[float]]:
    """(studio start s, first-picture s per page) with or without the big-map overview."""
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
            return started, first_picture_seconds(st.url)
        finally:
            st.stop()
    finally:
        big_map.OVERVIEW_PX = saved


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


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=10.0, help="render-loop measuring time")
    ap.add_argument(
        "--size", type=int, default=0, help="an N x N cell map (e.g. 2000) and the first picture"
    )
    args = ap.parse_args(argv)
    if args.size and not 50 <= args.size <= 4000:
        print("error: --size must be 50 to 4000 cells", file=sys.stderr)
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
                    for overview in (True, False):
                        started, shots = _first_picture(ypath, overview=overview)
                        what = "overview + detail" if overview else "full resolution (reference)"
                        print(
                            f"first picture, {what}: studio start {started:.2f} s; page open -> "
                            f"map texture in the scene {', '.join(f'{s:.2f}' for s in shots)} s"
                        )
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
                print(
                    f"whole-map drag (goal ~60 m away): {len(lat)} updates, latency median "
                    f"{1e3 * statistics.median(lat):.1f} ms, p95 {1e3 * _pct(lat, 95):.1f} ms"
                )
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

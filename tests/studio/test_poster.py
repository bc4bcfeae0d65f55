"""The page's first picture (studio.poster): the poster markup in viser's page, the poster PNG
(drawn by the video renderer with the big-map block reduction), and the studio's HTTP handler
that serves both behind the origin checks."""

from __future__ import annotations

import base64
import concurrent.futures
import gzip
import io
import math
import re
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from planner.world.costmap import LETHAL_OBSTACLE
from planner.world.grid import OccupancyGrid
from planner.world.maps import save_map
from studio import layers as L
from studio import poster as poster_module
from studio.app import Studio
from studio.poster import POSTER_PATH, PosterRenderer, inject
from studio.server import create_server, stop_server
from studio.video import CAPTION_H, FrameRenderer
from tests.studio.conftest import wait_until


def get(url: str, **headers: str) -> tuple[int, dict[str, str], bytes]:
    req = urllib.request.Request(url, headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, dict(r.headers), r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, dict(exc.headers), exc.read()


def test_inject_puts_the_poster_before_the_body_end() -> None:
    page = "<html><head></head><body><div id=root></div></body></html>"
    out = inject(page, b"PNG!")
    at = out.index('<div id="hp-poster"')
    assert at > out.index("<div id=root>")
    assert 'src="data:image/png;base64,UE5HIQ=="' in out[at:]
    assert out.endswith("</body></html>")
    assert inject("<p>no body</p>", b"PNG!") == "<p>no body</p>"


def poster_of(html: str) -> bytes:
    """The PNG a page's poster shows."""
    m = re.search(r'id="hp-poster-img" src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert m is not None, "no poster in the page"
    return base64.b64decode(m.group(1))


def one_cell_walls(n: int) -> OccupancyGrid:
    data = np.zeros((n, n), np.int8)
    data[:, 1001] = 100  # a wall one cell wide (x = 50.05 m)
    data[1501, :] = 100  # and one across (y = 75.05 m)
    return OccupancyGrid(data, resolution=0.05, origin=(0.0, 0.0, 0.0))


def test_a_big_map_keeps_its_one_cell_walls_and_its_geometry() -> None:
    """A 2050 x 2050 map drawn at most 1024 px wide: reduced 3 x 3 cells to a pixel, each
    pixel keeping its block's most important cell (a one-cell wall stays black), then scaled
    back up to the frame (nearest); world points land on the pixel of their block (the
    bottom row is the map's row 0)."""
    grid = one_cell_walls(2050)
    fr = FrameRenderer(grid, max_side=1024)
    assert 1000 <= fr.w <= 1024 and fr.map_h <= 1024
    assert fr.px_per_m == pytest.approx(1024 / (684 * 3 * 0.05), rel=2e-3)
    img = np.asarray(fr.base)
    wall = L.occupancy_rgb(np.array([[100]]))[0, 0]
    free = L.occupancy_rgb(np.array([[0]]))[0, 0]
    u, v = fr.px(50.05 + 0.025, 20.0)  # on the vertical wall
    assert (img[int(v), int(u)] == wall).all()
    u, v = fr.px(40.0, 75.05 + 0.025)  # on the horizontal wall
    assert (img[int(v), int(u)] == wall).all()
    u, v = fr.px(40.0, 20.0)  # free space
    assert (img[int(v), int(u)] == free).all()
    # the same map shrunk without the reduction would have lost most of the wall's pixels
    column = img[CAPTION_H:, int(fr.px(50.075, 0.0)[0])]
    assert (column == wall).all(axis=1).mean() > 0.99


def test_the_poster_draws_the_robot_and_goal_and_keeps_the_map_layer(
    tmp_path: Path,
) -> None:
    from planner.sim.scenario import load_scenario

    sc = load_scenario(Path(__file__).resolve().parents[2] / "maps/scenarios/house.yaml")
    sim = sc.make_simulator()
    snap = sim.snapshot
    posters = PosterRenderer(max_side=600)
    cost = sim.costmap.cost
    png = posters.render(
        sc.map.grid, snap, cost=cost, cost_key=1, robot_radius=0.2, goal_tolerance=0.2
    )
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    frames = posters._frames
    assert frames is not None and img.shape == (frames.h, frames.w, 3)
    gx, gy = snap.goal
    u, v = frames.px(gx, gy)
    assert (img[int(v), int(u)] == L.GOAL_RGB).all()
    kept = posters._frames
    posters.render(sc.map.grid, snap, cost=cost, cost_key=1, robot_radius=0.2, goal_tolerance=0.2)
    assert posters._frames is kept  # same map and costmap: the layer is reused
    posters.render(sc.map.grid, snap, cost=cost, cost_key=2, robot_radius=0.2, goal_tolerance=0.2)
    assert posters._frames is kept  # a new costmap version within 2 s: the last layer drawn
    posters.layer_every_s = 0.0
    posters.render(sc.map.grid, snap, cost=cost, cost_key=3, robot_radius=0.2, goal_tolerance=0.2)
    assert posters._frames is not kept  # and after that: the layer built again
    kept = posters._frames
    other = OccupancyGrid(sc.map.grid.data.copy(), resolution=0.05, origin=(0.0, 0.0, 0.0))
    posters.layer_every_s = 60.0
    posters.render(other, snap, cost=None, robot_radius=0.2, goal_tolerance=0.2)
    assert posters._frames is not kept  # another grid: at once, whatever the rate


@pytest.fixture(autouse=True)
def patient_poster(monkeypatch: pytest.MonkeyPatch) -> None:
    """A loaded 2-core machine can take longer than the page's 1 s for a drawing: these tests
    are about what is drawn and served, not about that deadline."""
    monkeypatch.setattr(poster_module, "RENDER_TIMEOUT_S", 30.0)


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Studio]:
    st = Studio(port=0)
    st.start()
    st.pause().result(30)
    yield st
    st.stop()


def test_the_studio_serves_its_page_with_the_poster_and_the_poster_png(studio: Studio) -> None:
    status, headers, body = get(studio.url + "/", **{"Accept-Encoding": "gzip"})
    assert status == 200 and headers["Content-Encoding"] == "gzip"
    assert int(headers["Content-Length"]) == len(body)
    html = gzip.decompress(body).decode()
    assert '<div id="root"></div>' in html  # viser's page, with the poster
    assert get(studio.url + "/", **{"Accept-Encoding": "gzip"})[2] == body  # kept: paused
    png = poster_of(html)
    status, headers, body = get(studio.url + "/index.html")
    assert status == 200 and poster_of(body.decode()) == png  # nothing moved: the same PNG
    status, headers, served = get(studio.url + POSTER_PATH + "?t=1")
    assert status == 200 and headers["Content-Type"] == "image/png"
    assert headers["Cache-Control"] == "no-store"
    assert served == png
    img = Image.open(io.BytesIO(png))
    grid = studio.scenario.map.grid
    assert img.size[0] == grid.geometry.width * min(8, 1024 // grid.geometry.width)
    # the robot where the simulator has it
    frames = studio._poster.renderer._frames
    assert frames is not None
    pose = studio.runner.latest().pose
    u, v = frames.px(pose.x, pose.y)
    patch = np.asarray(img.convert("RGB"))[int(v) - 4 : int(v) + 5, int(u) - 4 : int(u) + 5]
    assert (patch == (90, 140, 230)).all(axis=2).sum() >= 10  # the robot's disc


def test_the_poster_follows_the_robot(studio: Studio, wait: Any) -> None:
    """A step moves the robot: the next page's poster is drawn again, the robot moved."""
    before = poster_of(get(studio.url + "/")[2].decode())
    runner = studio.runner
    p0 = runner.latest().pose
    runner.step(40).result(60)
    wait(lambda: math.hypot(runner.latest().pose.x - p0.x, runner.latest().pose.y - p0.y) > 0.1)
    after = poster_of(get(studio.url + "/")[2].decode())
    assert after != before


def test_the_poster_is_behind_the_origin_checks(studio: Studio) -> None:
    for path in ("/", POSTER_PATH):
        status, _, _ = get(studio.url + path, Origin="http://evil.example")
        assert status == 403
    status, _, _ = get(studio.url + POSTER_PATH, Origin="http://127.0.0.1:9")
    assert status == 200


def test_a_failing_poster_is_a_404_and_the_page_still_loads(
    studio: Studio, caplog: pytest.LogCaptureFixture
) -> None:
    page = studio._poster.page
    saved = page.poster

    def broken() -> bytes:
        raise RuntimeError("renderer broke")

    page.poster = broken
    try:
        status, _, _ = get(studio.url + POSTER_PATH)
        assert status == 404
        assert "no poster: renderer broke" in caplog.text
        status, _, body = get(studio.url + "/")  # viser's page as it is
        assert status == 200 and b'id="root"' in body and b"hp-poster" not in body
    finally:
        page.poster = saved
    assert get(studio.url + POSTER_PATH)[0] == 200


def test_requests_during_a_drawing_share_it(studio: Studio) -> None:
    """Four pages opened while a (slow) poster is drawn: one drawing, every page gets it."""
    page = studio._poster.page
    saved = page.poster
    calls: list[float] = []

    def slow() -> bytes | None:
        calls.append(time.monotonic())
        time.sleep(1.0)
        return saved() if saved is not None else None

    page.poster = slow
    try:
        with concurrent.futures.ThreadPoolExecutor(4) as pool:
            got = list(pool.map(lambda _: get(studio.url + POSTER_PATH), range(4)))
    finally:
        page.poster = saved
    assert [g[0] for g in got] == [200] * 4
    assert len({g[2] for g in got}) == 1
    assert len(calls) == 1


def test_a_server_without_a_poster_serves_viser_page_as_is(tmp_path: Path) -> None:
    """The ROS studio's server (no page handler): viser's own page, no poster markup."""
    server = create_server("127.0.0.1", 0, label="test")
    try:
        url = f"http://127.0.0.1:{server.get_port()}"
        status, _, body = get(url + "/")
        assert status == 200 and b"hp-poster" not in body
        assert get(url + POSTER_PATH)[0] == 404
    finally:
        stop_server(server)


def test_a_users_map_from_disk_gets_its_poster(tmp_path: Path) -> None:
    """A map loaded from a map_server YAML, as users' maps are: its walls in the poster."""
    data = np.zeros((300, 300), np.int8)
    data[0:200, 100] = 100  # a wall one cell wide at x = 5.0 m, y = 0..10 m
    ypath, _ = save_map(
        OccupancyGrid(data, resolution=0.05, origin=(0.0, 0.0, 0.0)), tmp_path / "w.yaml"
    )
    st = Studio(ypath, port=0)
    st.start()
    try:
        st.pause().result(30)
        # the poster draws the costmap once the render loop has it: waited for, so the
        # picture is the one a page gets from then on (before, it raced the first costmap)
        wait_until(lambda: st._poster.render.live_costmap() is not None, 30.0, 0.05)
        status, _, png = get(st.url + POSTER_PATH)
        assert status == 200
        img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
        frames = st._poster.renderer._frames
        assert frames is not None
        # the wall cell under the costmap's translucent lethal overlay, composited as drawn
        occ = L.occupancy_rgb(np.array([[100]]))[0, 0].astype(np.float64)
        over = L.costmap_rgba(np.array([[LETHAL_OBSTACLE]], np.uint8))[0, 0].astype(np.float64)
        a = over[3] / 255.0
        wall = np.rint(occ * (1.0 - a) + over[:3] * a).astype(np.uint8)
        u, v = frames.px(5.025, 5.0)
        assert (img[int(v), int(u)] == wall).all()
        u, v = frames.px(5.025, 12.5)  # above the wall's end: no wall drawn
        assert not (img[int(v), int(u)] == wall).all()
    finally:
        st.stop()


def test_after_a_map_switch_the_poster_shows_the_new_map(wait: Any) -> None:
    st = Studio(port=0)
    st.start()
    try:
        st.pause().result(30)
        before = poster_of(get(st.url + "/")[2].decode())
        other = next(e for e in st._core.entries if e.label != st._core.entry.label)
        assert st.load_entry(other.label)
        grid = st._core.scenario.map.grid

        def shows_new_map() -> bool:
            img = Image.open(io.BytesIO(poster_of(get(st.url + "/")[2].decode())))
            frames = st._poster.renderer._frames
            return (
                frames is not None
                and frames.geometry == grid.geometry
                and img.size
                == (
                    frames.w,
                    frames.h,
                )
            )

        wait(shows_new_map, timeout=30)
        assert poster_of(get(st.url + "/")[2].decode()) != before
    finally:
        st.stop()

"""End-to-end in Debian's headless Chromium: a 2000 x 2000 map (issue 13: 9). The page shows
the map from the overview (1000 x 1000 texels); zooming in brings the full-resolution patch
into that browser's scene; a goal drag on the big map replans. The first-picture time is
measured (not asserted: the machine is shared) by ``python -m studio.bench --size 2000``."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from planner.world.maps import save_map
from studio.app import Studio
from studio.bench import FIRST_PICTURE_JS, square_map

sync_api = pytest.importorskip("playwright.sync_api")
CHROMIUM = Path("/usr/bin/chromium")
pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium"),
]
LAUNCH_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-dev-shm-usage",
]
TEXTURE_WIDTH_JS = """
(name) => {
  const node = window.__viserMutable?.nodeRefFromName?.[name];
  let w = 0;
  node?.traverse?.((o) => { const i = o.material?.map?.image; if (i?.width > w) w = i.width; });
  return w;
}
"""


@pytest.fixture(autouse=True)
def patient_poster(monkeypatch: pytest.MonkeyPatch) -> None:
    """The page's 1 s deadline for the poster is not what these tests are about (a loaded
    2-core machine can miss it): the poster waits for its drawing here."""
    import studio.poster

    monkeypatch.setattr(studio.poster, "RENDER_TIMEOUT_S", 30.0)


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Studio]:
    ypath, _ = save_map(square_map(2000), tmp_path_factory.mktemp("big") / "big.yaml")
    st = Studio(ypath, port=0)
    st.start()
    st.pause().result(30)
    yield st
    st.stop()


def test_big_map_overview_then_full_resolution_when_zoomed(studio: Studio, wait: Any) -> None:
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1024, "height": 680})
            page.goto(studio.url, wait_until="commit")
            t = float(page.evaluate(FIRST_PICTURE_JS)["texture"]) / 1e3
            print(f"first picture of the 2000 x 2000 map {t:.2f} s after the page opened")
            assert 0 < t < 120
            assert page.evaluate(TEXTURE_WIDTH_JS, "/map/grid") == 1000  # the overview
            page.wait_for_function(
                "() => !document.body.innerText.includes('Connecting...')", timeout=60_000
            )
            # zoom in over (30, 40) as a user's wheel would: the camera comes close
            wait(lambda: len(studio._core.server.get_clients()) == 1, timeout=30)
            client = next(iter(studio._core.server.get_clients().values()))
            client.camera.position = (30.0, 40.0, 8.0)
            client.camera.look_at = (30.0, 40.0, 0.0)
            deadline = time.monotonic() + 60
            while page.evaluate(TEXTURE_WIDTH_JS, "/map/detail") != 768:
                assert time.monotonic() < deadline, "no full-resolution patch in the browser"
                page.wait_for_timeout(250)
            # and back out: the patch is hidden
            client.camera.position = (50.0, 50.0, 140.0)
            client.camera.look_at = (50.0, 50.0, 0.0)
            page.wait_for_function(
                "() => window.__viserMutable.nodeRefFromName['/map/detail']?.visible === false",
                timeout=60_000,
            )
            assert math.isfinite(t)
        finally:
            browser.close()


def screenshot_rgb(page: Any, clip: dict[str, float] | None = None) -> Any:
    import io

    import numpy as np
    from PIL import Image

    png = page.screenshot(clip=clip) if clip else page.screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int64)


def test_the_page_shows_the_poster_of_the_map_until_the_scene_draws_it(studio: Studio) -> None:
    """What a user opening the page sees first: the studio's poster of the 2000 x 2000 map
    (studio.poster), in the page before viser's client runs; once the scene shows the map
    the poster is gone and the canvas shows the map itself."""
    import io
    import re

    import numpy as np
    from PIL import Image

    from studio.poster import POSTER_PATH

    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
        try:
            # the studio's page with viser's client script taken out: the poster alone, as the
            # user sees it while the client loads
            page = browser.new_page(viewport={"width": 1024, "height": 680})

            def without_viser(route: Any) -> None:
                response = route.fetch()
                html = response.text()
                assert 'id="hp-poster"' in html  # the poster comes with the studio's page
                bare = re.sub(r"<script data-p=.*?</script>", "", html, count=1, flags=re.S)
                assert len(bare) < len(html) - 100_000  # viser's bundle went
                route.fulfill(response=response, body=bare)

            page.route(studio.url + "/", without_viser)
            page.goto(studio.url + "/", wait_until="commit")
            page.wait_for_function(
                "() => document.getElementById('hp-poster-img')?.complete", timeout=60_000
            )
            assert "loading the interactive view" in page.inner_text("#hp-poster-note")
            box = page.locator("#hp-poster-img").bounding_box()
            assert box is not None and box["width"] > 300 and box["height"] > 300
            seen = screenshot_rgb(page, clip=box)
            png = page.evaluate(
                "() => fetch(document.getElementById('hp-poster-img').src)"
                ".then(r => r.arrayBuffer()).then(b => Array.from(new Uint8Array(b)))"
            )
            poster = Image.open(io.BytesIO(bytes(png))).convert("RGB")
            want = np.asarray(poster.resize((64, 64), Image.Resampling.BOX)).astype(np.int64)
            got = np.asarray(
                Image.fromarray(seen.astype(np.uint8)).resize((64, 64), Image.Resampling.BOX)
            ).astype(np.int64)
            assert np.abs(got - want).mean() < 12  # the screen shows the poster
            walls = np.asarray(poster).astype(np.int64).sum(axis=2) < 250
            assert walls.mean() > 0.05  # and the poster shows the map's walls
            # the studio serves the same picture, drawn from its live state
            served = page.evaluate(
                f"() => fetch('{POSTER_PATH}').then(r => r.arrayBuffer())"
                ".then(b => Array.from(new Uint8Array(b)))"
            )
            assert bytes(served) == bytes(png)
            page.close()

            # a normal page: the poster comes before viser's scene has the map, and goes
            page = browser.new_page(viewport={"width": 1024, "height": 680})
            page.goto(studio.url, wait_until="commit")
            m = page.evaluate(FIRST_PICTURE_JS)
            assert "poster" in m, f"no poster on the page: {m}"
            print(
                f"poster {m['poster'] / 1e3:.2f} s, map texture {m['texture'] / 1e3:.2f} s, "
                f"map visible {m['visible'] / 1e3:.2f} s after the page opened"
            )
            assert m["poster"] < m["texture"] <= m["visible"]
            page.wait_for_function("() => !document.getElementById('hp-poster')", timeout=10_000)
            rect = page.locator("canvas").first.bounding_box()
            assert rect is not None
            canvas = screenshot_rgb(page, clip=rect)
            assert (canvas.sum(axis=2) < 250).mean() > 0.02  # the scene's map: its walls
        finally:
            browser.close()


PROJECT_JS = """
([name, dx, dy]) => {
  const m = window.__viserMutable;
  const obj = m.nodeRefFromName[name];
  const v = new obj.position.constructor(dx, dy, 0.0);
  obj.updateWorldMatrix(true, false);
  obj.localToWorld(v);
  v.project(m.camera);
  const r = m.canvas.getBoundingClientRect();
  return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
}
"""


def test_whole_map_goal_drag_shows_previews_and_plans_exactly_on_release(
    studio: Studio, wait: Any
) -> None:
    """Dragging the goal ~40 m across the 2000 x 2000 map: while the mouse is held the page says
    the path is an approximate preview and the drawn path ends at the held goal (the preview
    no longer runs out of budget); on release the goal is planned with the real weight."""
    import numpy as np

    from tests.studio.browser_page import open_page

    runner = studio.runner
    g = runner.call(lambda s: s.grid.geometry).result(60)
    free = runner.call(lambda s: s.planner.is_traversable).result(60)

    def free_x(x0: float, y: float) -> float:  # the first free cell at or right of (x0, y)
        return next(
            float(x) for x in np.arange(x0, x0 + 10.0, 0.25) if bool(free(np.array([x, y])))
        )

    # the goal top left (in view, left of the panel); drag it ~40 m to the right
    y = g.origin_y + 92.0
    x_start = free_x(g.origin_x + 8.0, y)
    assert runner_ok(studio.request_goal((x_start, y), final=True))
    g0 = np.array(runner.latest().goal)
    dx = free_x(x_start + 40.0, y) - x_start
    scale = float(studio.scene.goal_gizmo.scale)
    shows_preview = "() => document.body.innerText.includes('approximate path (A* weight')"
    with open_page(studio.url) as page:
        page.wait_for_function(
            "() => window.__viserMutable.nodeRefFromName['/goal_gizmo'] !== undefined"
        )
        for attempt in range(3):  # a busy page can miss the grab: let go and grab again
            sx, sy = page.evaluate(PROJECT_JS, ["/goal_gizmo", 0.7 * scale, 0.0])
            ex, ey = page.evaluate(PROJECT_JS, ["/goal_gizmo", 0.7 * scale + dx, 0.0])
            page.mouse.move(sx, sy)
            page.wait_for_timeout(300)  # hovered: the gizmo's axis is under the pointer
            page.mouse.down()
            for i in range(1, 21):
                page.mouse.move(sx + (ex - sx) * i / 20, sy + (ey - sy) * i / 20)
                page.wait_for_timeout(50)
            try:
                page.wait_for_function(shows_preview, timeout=45_000)
                break
            except Exception:
                page.mouse.up()
                if attempt == 2:
                    raise
                # back to the start of the drag: the goal as it was, then grab again
                assert runner_ok(studio.request_goal((x_start, y), final=True))
                page.wait_for_timeout(1000)

        def preview_at_gizmo() -> bool:
            gp = np.array(studio.scene.goal_gizmo.position[:2])
            pts = studio.scene.path.points
            return (
                len(pts) > 0
                and abs(gp[0] - g0[0]) > 20.0
                and float(np.hypot(*(pts[-1, 1, :2] - gp))) < 0.5
            )

        wait(preview_at_gizmo, timeout=90)
        page.mouse.up()
        wait(lambda: abs(runner.latest().goal[0] - g0[0]) > 20.0, timeout=90)
        page.wait_for_function(
            "() => !document.body.innerText.includes('approximate path (A* weight')",
            timeout=90_000,
        )
        last = studio._goals.last_goal
        assert last is not None and not last.approximate


def runner_ok(fut: Any) -> bool:
    res = fut.result(120)
    assert res.ok, res.message
    return True


def test_painting_on_the_big_map_sends_tiles_not_the_map(studio: Studio, wait: Any) -> None:
    """Map tab on the 2000 x 2000 map: a brush drag paints a wall; the page gets small tile
    images (/map/edits/...) and shows the wall there, while the map layer is not re-sent."""
    import numpy as np

    from tests.studio.browser_page import canvas_pixels, number_box, open_page, screen_of, tab

    runner = studio.runner
    g = runner.call(lambda s: s.grid.geometry).result(60)
    free = runner.call(lambda s: s.planner.is_traversable).result(60)
    # a free 3 m stretch in view (left of the panel)
    x0, y = next(
        (float(x), float(yy))
        for yy in np.arange(g.origin_y + 30.0, g.origin_y + 70.0, 0.5)
        for x in np.arange(g.origin_x + 10.0, g.origin_x + 40.0, 0.5)
        if all(bool(free(np.array([x + d, yy]))) for d in np.arange(0.0, 3.01, 0.25))
    )
    layer = studio.scene.map_image.image
    with open_page(studio.url) as page:

        def dark_at(x: float, yy: float) -> bool:
            rect = page.locator("canvas").first.bounding_box()
            u, v = screen_of(page, x, yy)
            c = canvas_pixels(page)[int(v - rect["y"]), int(u - rect["x"])]
            return bool(c.sum() < 200)

        assert not dark_at(x0 + 1.5, y)
        tab(page, "Map")
        box = number_box(page, "brush radius [m]")
        box.fill("0.8")
        box.press("Enter")
        wait(lambda: studio.map_editor.radius.value == 0.8, timeout=60)
        page.locator("label", has_text="edit on the map").first.click()
        wait(lambda: studio.tools.bridge.config().get("edit", {}).get("on"), timeout=60)
        page.wait_for_timeout(500)  # the page reads the new configuration
        page.mouse.move(*screen_of(page, x0, y))
        page.mouse.down()
        for k in range(1, 13):
            page.mouse.move(*screen_of(page, x0 + 3.0 * k / 12, y))
        page.mouse.up()
        wait(lambda: studio.map_editor.overlay is not None, timeout=60)
        wait(lambda: studio.map_editor.overlay.shown_tiles(), timeout=60)
        page.wait_for_function(
            "() => Object.keys(window.__viserMutable.nodeRefFromName)"
            ".some((k) => k.startsWith('/map/edits/'))",
            timeout=90_000,
        )
        wait(lambda: dark_at(x0 + 1.5, y), timeout=90)  # drawn as a wall
        assert studio.scene.map_image.image is layer  # the map layer was not re-sent
        assert page.evaluate(TEXTURE_WIDTH_JS, "/map/grid") == 1000
        page.locator("label", has_text="edit on the map").first.click()
    studio.map_editor.undo()

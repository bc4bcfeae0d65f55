"""End-to-end: the studio in Debian's headless Chromium, driven by Playwright.

One studio and one page for the whole module (page load + connect takes seconds). Skipped
when Playwright or /usr/bin/chromium is missing (tests/run.sh installs both).
"""

from __future__ import annotations

import io
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from studio import layers as L
from studio.app import Studio

sync_api = pytest.importorskip("playwright.sync_api")
CHROMIUM = Path("/usr/bin/chromium")
pytestmark = pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium")

LAUNCH_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-dev-shm-usage",
]
VIEWPORT = {"width": 1024, "height": 680}

PROJECT_JS = """
([name, dx, dy]) => {
  const m = window.__viserMutable;
  const obj = m.nodeRefFromName[name];
  const V = obj.position.constructor;
  const v = new V(dx, dy, 0.0);
  obj.updateWorldMatrix(true, false);
  obj.localToWorld(v);
  v.project(m.camera);
  const r = m.canvas.getBoundingClientRect();
  return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
}
"""


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(port=0, real_time_factor=1.0)
    st.start()
    yield st
    st.stop()


@pytest.fixture(scope="module")
def page(studio: Studio) -> Iterator[Any]:
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
        context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
        pg = context.new_page()
        pg.goto(studio.url)
        pg.wait_for_function(
            "() => !document.body.innerText.includes('Connecting...')", timeout=60_000
        )
        pg.wait_for_function(
            "() => !!window.__viserMutable?.nodeRefFromName?.['/robot']", timeout=60_000
        )
        # the studio's poster (studio.poster) is gone once the scene shows the map
        pg.wait_for_function("() => !document.getElementById('hp-poster')", timeout=60_000)
        pg.evaluate(
            "() => document.querySelectorAll('.mantine-Notification-closeButton')"
            ".forEach((b) => b.click())"
        )
        yield pg
        context.close()
        browser.close()


def _canvas_pixels(page: Any) -> np.ndarray:
    from PIL import Image

    png = page.locator("canvas").first.screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int64)


def _wait(pred: Any, timeout: float = 20.0, interval: float = 0.25) -> Any:
    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() > deadline:
            raise AssertionError(f"not within {timeout} s")
        time.sleep(interval)


def _tab(page: Any, name: str) -> None:
    page.get_by_role("tab", name=name).click()
    page.wait_for_timeout(300)


def test_page_shows_the_map(page: Any) -> None:
    wall = np.array(L.OCCUPIED_RGB)
    lethal = np.array(L.LETHAL_RGBA[:3])
    a = L.LETHAL_RGBA[3] / 255.0
    # walls under the (default-on) translucent lethal overlay
    wall_seen = np.rint(wall * (1 - a) + lethal * a)

    def looks_right() -> bool:
        px = _canvas_pixels(page)
        if px.reshape(-1, 3).std(axis=0).mean() < 20:  # blank canvas
            return False
        d = np.abs(px - wall_seen).sum(axis=2)
        return bool((d < 25).mean() > 0.02)  # plenty of dark wall pixels

    _wait(looks_right, timeout=30)


def test_slider_number_input_changes_the_simulator(page: Any, studio: Studio) -> None:
    _tab(page, "Parameters")
    label = page.locator("label", has_text="att_gain").first
    row = label.locator("xpath=ancestor::div[3]")
    box = row.locator("input:not([type=hidden])").first
    box.fill("3.3")
    box.press("Enter")
    _wait(lambda: studio.runner.params.local_planner.att_gain == 3.3)
    # an out-of-range entry is refused and the control shows the valid value again
    box.fill("999")
    box.press("Enter")
    _wait(lambda: page.locator("text=Invalid parameter").count() > 0, timeout=10)
    assert studio.runner.params.local_planner.att_gain == 3.3
    _wait(lambda: box.input_value() in ("3.3", "3.30"), timeout=10)


def test_dragging_the_goal_replans(page: Any, studio: Studio) -> None:
    _tab(page, "Run")
    snap0 = studio.runner.latest()
    g0 = np.array(snap0.goal)
    scale = float(studio.scene.goal_gizmo.scale)
    pv0 = snap0.plan_version
    # grab the gizmo's x arrow and pull it towards -x by ~1.2 m
    sx, sy = page.evaluate(PROJECT_JS, ["/goal_gizmo", 0.7 * scale, 0.0])
    ex, ey = page.evaluate(PROJECT_JS, ["/goal_gizmo", 0.7 * scale - 1.2, 0.0])
    page.mouse.move(sx, sy)
    page.mouse.down()
    for i in range(1, 16):
        f = i / 15
        page.mouse.move(sx + (ex - sx) * f, sy + (ey - sy) * f)
        page.wait_for_timeout(60)
    page.mouse.up()
    _wait(lambda: np.linalg.norm(np.array(studio.runner.latest().goal) - g0) > 0.5)
    _wait(lambda: studio.runner.latest().plan_version > pv0)
    tol = studio.runner.params.global_planner.tolerance + 0.05

    def settled() -> bool:  # the drag's last update has been planned (goal cell or near it)
        s = studio.runner.latest()
        return s.path.shape[0] > 1 and bool(np.allclose(s.path[-1], s.goal, atol=tol))

    _wait(settled)
    snap = studio.runner.latest()
    assert snap.goal[0] < g0[0] - 0.5
    assert abs(snap.goal[1] - g0[1]) < 0.1  # along the x arrow only


def test_export_downloads_yaml_with_new_value(page: Any, studio: Studio) -> None:
    _tab(page, "Files")
    with page.expect_download(timeout=20_000) as info:
        page.get_by_role("button", name="Parameters (ROS 1 YAML)").click()
    path = info.value.path()
    doc = yaml.safe_load(Path(path).read_text())
    assert doc["apf_local"]["att_gain"] == pytest.approx(3.3)
    assert info.value.suggested_filename.endswith("_params_ros1.yaml")


def test_broken_upload_shows_error_and_studio_keeps_working(
    page: Any, studio: Studio, tmp_path: Path
) -> None:
    _tab(page, "Files")
    bad = tmp_path / "broken.pgm"
    bad.write_bytes(b"P5\n200 160\n255\n" + b"\0" * 10)
    yml = tmp_path / "broken.yaml"
    yml.write_text(
        "image: broken.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    scenario_before = studio.scenario
    upload = page.locator("input[type='file']").first
    upload.set_input_files(str(yml))
    _wait(lambda: page.locator("text=Map YAML received").count() > 0, timeout=15)
    upload.set_input_files(str(bad))
    _wait(lambda: page.locator("text=Map not loaded").count() > 0, timeout=15)
    assert "broken.pgm" in page.locator(".mantine-Notification-root").all_inner_texts()[-1]
    assert studio.scenario is scenario_before
    # an upload over the cap is refused when its size is announced
    big = tmp_path / "big.zip"
    big.write_bytes(b"\0" * 50_000)
    cap = studio.max_upload_bytes
    studio.max_upload_bytes = 10_000
    try:
        upload.set_input_files(str(big))
        _wait(lambda: page.locator("text=Upload refused").count() > 0, timeout=15)
    finally:
        studio.max_upload_bytes = cap
    assert studio.scenario is scenario_before
    # the status keeps updating (the simulation and render loop are alive)
    _tab(page, "Run")
    studio.play().result(5)
    status = page.locator("text=/t = [0-9.]+ s/").first
    first = status.inner_text()
    _wait(lambda: status.inner_text() != first, timeout=15)

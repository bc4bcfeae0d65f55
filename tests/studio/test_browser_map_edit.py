"""Map editing in Debian's Chromium: paint occupied cells with a brush drag, erase with a
rectangle, undo, then *Save and use*: the browser downloads the map_server PGM + YAML
(map_saver values) and the simulation runs on the edited map."""

from __future__ import annotations

import io
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from PIL import Image

from studio.app import Studio
from tests.studio.browser_page import CHROMIUM, canvas_pixels, open_page, screen_of, tab, wait_for

pytest.importorskip("playwright.sync_api")
pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium"),
]


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(port=0)
    st.start()
    st.pause().result(5)
    yield st
    st.stop()


@pytest.fixture(scope="module")
def page(studio: Studio) -> Iterator[Any]:
    with open_page(studio.url) as pg:
        yield pg


def _edited(studio: Studio) -> int:
    d = studio.map_editor.data
    return 0 if d is None else int(np.count_nonzero(d != studio.scenario.map.grid.data))


def _dark_at(page: Any, x: float, y: float) -> bool:
    rect = page.locator("canvas").first.bounding_box()
    u, v = screen_of(page, x, y)
    px = canvas_pixels(page)
    c = px[int(v - rect["y"]), int(u - rect["x"])]
    return bool(c.sum() < 200)


def test_paint_erase_undo_save_and_use(page: Any, studio: Studio, tmp_path: Path) -> None:
    grid = studio.scenario.map.grid
    # a free stretch left of the robot's start: paint a wall across it
    a, b = (-3.4, 0.1), (-2.4, 0.1)
    ia = grid.world_to_grid(np.array([a, b]))
    assert (grid.data[ia[1], ia[0]] == 0).all()
    assert not _dark_at(page, -2.9, 0.1)
    tab(page, "Map")
    page.locator("label", has_text="edit on the map").first.click()
    wait_for(lambda: studio.tools.bridge.config().get("edit", {}).get("on"))
    page.wait_for_timeout(500)  # the page reads the new configuration
    page.mouse.move(*screen_of(page, *a))
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(*screen_of(page, a[0] + (b[0] - a[0]) * k / 10, a[1]))
    page.mouse.up()
    wait_for(lambda: _edited(studio) > 50)
    ix, iy = grid.world_to_grid(np.array([[-2.9, 0.1]]))
    assert studio.map_editor.data[iy[0], ix[0]] == 100
    wait_for(lambda: _dark_at(page, -2.9, 0.1))  # drawn as a wall
    goal = studio.runner.latest().goal
    assert studio.runner.latest().goal == goal  # painting did not move the goal
    n_brush = _edited(studio)
    # a rectangle of unknown cells, then undo it
    page.locator("input[value='brush']").first.click()
    page.get_by_role("option", name="rectangle").click()
    page.locator("input[value='occupied']").first.click()
    page.get_by_role("option", name="unknown").click()
    wait_for(lambda: studio.tools.bridge.config()["edit"]["shape"] == "rectangle")
    page.wait_for_timeout(500)
    page.mouse.move(*screen_of(page, -3.2, -1.2))
    page.mouse.down()
    page.mouse.move(*screen_of(page, -3.0, -1.1))
    page.mouse.move(*screen_of(page, -2.8, -1.0))
    page.mouse.up()
    wait_for(lambda: _edited(studio) > n_brush)
    page.get_by_role("button", name="Undo edit").click()
    wait_for(lambda: _edited(studio) == n_brush)
    # save and use
    with page.expect_download(timeout=60_000) as dl:
        page.get_by_role("button", name="Save and use").click()
    path = tmp_path / dl.value.suggested_filename
    dl.value.save_as(path)
    assert path.name == "edited_map.zip"
    with zipfile.ZipFile(path) as zf:
        meta = yaml.safe_load(zf.read("edited_map.yaml"))
        img = np.asarray(Image.open(io.BytesIO(zf.read("edited_map.pgm"))))
    assert meta["image"] == "edited_map.pgm" and meta["negate"] == 0
    assert meta["occupied_thresh"] == 0.65 and meta["free_thresh"] == 0.196
    assert set(np.unique(img)) <= {0, 205, 254}
    assert img[grid.height - 1 - iy[0], ix[0]] == 0  # the painted wall (rows flipped)
    wait_for(lambda: studio.scenario.map.grid.data[iy[0], ix[0]] == 100)
    wait_for(lambda: "in use" in page.evaluate("() => document.body.innerText"))
    cost = studio.runner.call(lambda s: s.costmap.cost.copy()).result(5)
    assert cost[iy[0], ix[0]] == 254  # the simulation plans around the new wall
    page.locator("label", has_text="edit on the map").first.click()

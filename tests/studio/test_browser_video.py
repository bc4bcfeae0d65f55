"""Video export in Debian's Chromium: the Replay tab's *Export video* renders the run on the
server, the progress bar fills, and the browser downloads an MP4 (or GIF) whose frames show the
map and the robot where the run had it."""

from __future__ import annotations

import io
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from studio.app import Studio
from studio.video import CAPTION_H, FrameRenderer
from tests.studio.browser_page import CHROMIUM, open_page, tab, wait_for

pytest.importorskip("playwright.sync_api")
pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium"),
]
REPO = Path(__file__).resolve().parents[2]
ROBOT_RGB = np.array([90, 140, 230])


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(REPO / "maps" / "scenarios" / "house.yaml", port=0)
    st.start()
    st.pause().result(5)
    for _ in range(80):  # a 4 s run
        st.step().result(5)
    yield st
    st.stop()


@pytest.fixture(scope="module")
def page(studio: Studio) -> Iterator[Any]:
    with open_page(studio.url) as pg:
        yield pg


def _choose(page: Any, current: str, option: str) -> None:
    """Open the dropdown showing ``current`` and pick ``option``; a menu that did not open
    (the click landed during a re-render on a loaded machine) is opened again."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    opt = page.get_by_role("option", name=option)
    for _ in range(3):
        page.locator(f"input[value='{current}']").first.click()
        try:
            opt.wait_for(state="visible", timeout=10_000)
            break
        except PlaywrightTimeout:
            page.keyboard.press("Escape")
    opt.click()


def _robot_px(studio: Studio, frame: np.ndarray) -> tuple[int, int]:
    r = FrameRenderer(studio.scenario.map.grid, max_side=10_000)
    sx = frame.shape[1] / r.w
    p = studio.runs.current.last.pose
    u, v = r.px(p.x, p.y)
    v_map = (v - CAPTION_H) * sx + CAPTION_H
    return int(round(u * sx)), int(round(v_map))


def test_mp4_download_shows_the_run(page: Any, studio: Studio, tmp_path: Path) -> None:
    import imageio_ffmpeg

    tab(page, "Replay")
    with page.expect_download(timeout=180_000) as dl:
        page.get_by_role("button", name="Export video").click()
    path = tmp_path / dl.value.suggested_filename
    dl.value.save_as(path)
    assert path.name == "run.mp4"
    wait_for(lambda: "run.mp4" in page.evaluate("() => document.body.innerText"))
    bar = page.locator(".mantine-Progress-section").first
    assert float(bar.get_attribute("aria-valuenow") or 0) == pytest.approx(100.0)
    out = tmp_path / "frames"
    out.mkdir()
    subprocess.run(  # decode with the wheel's ffmpeg into PNG frames
        [imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(path), str(out / "f%05d.png")],
        check=True,
        timeout=120,
    )
    pngs = sorted(out.glob("f*.png"))
    frames = [np.asarray(Image.open(pngs[-1]).convert("RGB"))]
    n_frames = len(pngs)
    times = studio.runs.current.times
    want = round((times[-1] - times[0]) * 20) + 1  # 20 frames per simulated second
    assert abs(n_frames - want) <= 1, (n_frames, want)
    last = frames[-1].astype(np.int64)
    # walls (dark) and the robot's blue disc where the run ended
    assert (np.abs(last - [34, 34, 40]).sum(axis=2) < 60).mean() > 0.05
    u, v = _robot_px(studio, last)
    win = last[max(0, v - 3) : v + 4, max(0, u - 3) : u + 4].reshape(-1, 3)
    assert (np.abs(win - ROBOT_RGB).sum(axis=1) < 60).any()


def test_gif_of_the_previous_run(page: Any, studio: Studio, tmp_path: Path) -> None:
    studio.reset().result(5)
    for _ in range(30):
        studio.step().result(5)
    wait_for(lambda: studio.runs.previous is not None)
    tab(page, "Replay")
    _choose(page, "current run", "previous run")
    _choose(page, "MP4", "GIF")
    with page.expect_download(timeout=180_000) as dl:
        page.get_by_role("button", name="Export video").click()
    path = tmp_path / dl.value.suggested_filename
    dl.value.save_as(path)
    assert path.name == "previous_run.gif"
    im = Image.open(io.BytesIO(path.read_bytes()))
    assert im.format == "GIF" and im.n_frames >= 30

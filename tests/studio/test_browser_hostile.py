"""Hostile pass (issue 16) in Debian's headless Chromium: what the page shows after a refused
upload, typed numbers, several tabs and a refused goal drop agrees with what the studio uses.

One loopback studio for the module; pages are opened by the tests (bounded: at most 3 tabs).
Skipped when Playwright or /usr/bin/chromium is missing.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from studio.app import Studio

sync_api = pytest.importorskip("playwright.sync_api")
CHROMIUM = Path("/usr/bin/chromium")
pytestmark = [
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium"),
    pytest.mark.browser,
    pytest.mark.slow,
]
LAUNCH_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-dev-shm-usage",
]
VIEWPORT = {"width": 1024, "height": 680}


#: The commit delay these tests type against (the studio's is 0.4 s). Typed key by key at
#: 40-60 ms a key, a CI machine busy with other jobs was seen pausing longer than 0.4 s between
#: two keys, so a partial value ("0" of "0.18") was committed: right for a user who pauses that
#: long, but not what these tests are about.
TEST_COMMIT_DELAY = 1.2


@pytest.fixture(scope="module", autouse=True)
def _patient_commits() -> Iterator[None]:
    import studio.panels
    import studio.param_controls

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(studio.param_controls, "COMMIT_DELAY", TEST_COMMIT_DELAY)
        mp.setattr(studio.panels, "COMMIT_DELAY", TEST_COMMIT_DELAY)
        yield


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(port=0, real_time_factor=1.0)
    st.start()
    yield st
    st.stop()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
        yield b
        b.close()


def open_page(browser: Any, studio: Studio) -> Any:
    context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    pg = context.new_page()
    pg.set_default_timeout(120_000)  # three pages on a busy 2-core machine: clicks can take long
    pg.goto(studio.url)
    pg.wait_for_function("() => !document.body.innerText.includes('Connecting...')")
    pg.wait_for_function("() => !!window.__viserMutable?.nodeRefFromName?.['/robot']")
    pg.wait_for_function("() => !document.getElementById('hp-poster')")  # scene shows the map
    close_notifications(pg)
    return pg


def close_notifications(pg: Any) -> None:
    pg.evaluate(
        "() => document.querySelectorAll('.mantine-Notification-closeButton')"
        ".forEach((b) => b.click())"
    )


@pytest.fixture(scope="module")
def page(browser: Any, studio: Studio) -> Iterator[Any]:
    pg = open_page(browser, studio)
    yield pg
    pg.context.close()


def wait_for(pred: Any, timeout: float = 60.0, interval: float = 0.1) -> Any:
    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() > deadline:
            raise AssertionError(f"not within {timeout} s")
        time.sleep(interval)


def tab(pg: Any, name: str) -> None:
    pg.get_by_role("tab", name=name).click()
    pg.wait_for_timeout(300)


def param_box(pg: Any, key: str) -> Any:
    """The number box of parameter ``key``'s control (a slider's companion box too)."""
    label = pg.locator("label", has_text=key).first
    row = label.locator("xpath=ancestor::div[3]")
    return row.locator("input:not([type=hidden])").first


# ------------------------------------------------------------------ 5: refused upload


def test_a_refused_upload_gives_the_button_back(page: Any, studio: Studio, tmp_path: Path) -> None:
    tab(page, "Files")
    big = tmp_path / "big.zip"
    big.write_bytes(b"\0" * 50_000)
    cap = studio.max_upload_bytes
    studio.max_upload_bytes = 10_000
    try:
        page.locator("input[type='file']").first.set_input_files(str(big))
        wait_for(lambda: page.locator("text=Upload refused").count() > 0, timeout=15)
    finally:
        studio.max_upload_bytes = cap
    button = page.get_by_role("button", name="Upload map")
    # before: "Uploading big.zip" spun on and the button stayed disabled until a reload
    wait_for(lambda: button.is_enabled(), timeout=5)
    wait_for(lambda: page.locator("text=Uploading big.zip").count() == 0, timeout=5)
    close_notifications(page)


# ------------------------------------------------------------------ 2: typed numbers


def _type(box: Any, text: str, delay: float = 60) -> None:
    box.click()
    box.press("Control+A")
    box.press_sequentially(text, delay=delay)
    box.press("Enter")


def _invalid_count(pg: Any) -> int:
    return int(pg.locator("text=Invalid parameter").count())


def test_typing_a_number_commits_the_final_value(page: Any, studio: Studio) -> None:
    tab(page, "Parameters")
    close_notifications(page)
    box = param_box(page, "rho0")
    # 0.18 passes through 0 (below rho0's minimum 0.05): before, 0 was refused and its revert
    # arrived after 0.18 was accepted, so the box showed the old value
    _type(box, "0.18")
    wait_for(lambda: studio.runner.params.local_planner.rho0 == pytest.approx(0.18))
    page.wait_for_timeout(1500)
    assert box.input_value() == "0.18"
    assert studio.runner.params.local_planner.rho0 == pytest.approx(0.18)
    assert _invalid_count(page) == 0


def test_a_refused_number_shows_the_value_in_force(page: Any, studio: Studio) -> None:
    tab(page, "Parameters")
    close_notifications(page)
    box = param_box(page, "rho0")
    _type(box, "0.25")
    wait_for(lambda: studio.runner.params.local_planner.rho0 == pytest.approx(0.25))
    page.wait_for_timeout(1000)
    # 1308 is out of range: refused with a message, and the box shows the value in force
    # again. Filled in one input event: typed key by key, a busy machine can pause longer than
    # the commit delay after the valid prefix "1", which would then (rightly) be applied
    box.click()
    box.fill("1308")
    box.press("Enter")
    wait_for(lambda: _invalid_count(page) > 0, timeout=30)
    wait_for(lambda: box.input_value() == "0.25", timeout=30)
    assert studio.runner.params.local_planner.rho0 == pytest.approx(0.25)
    close_notifications(page)
    # text and NaN are not numbers: the box never takes them, nothing changes
    for junk in ("nan", "abc"):
        _type(box, junk)
        page.wait_for_timeout(1200)
        assert studio.runner.params.local_planner.rho0 == pytest.approx(0.25)
        assert box.input_value() in ("0.25", ""), box.input_value()
        if box.input_value() == "":
            _type(box, "0.25")
        wait_for(lambda: box.input_value() == "0.25", timeout=30)


# ------------------------------------------------------------------ 3: several tabs


def test_tabs_converge_to_the_value_in_force(browser: Any, studio: Studio) -> None:
    pages = [open_page(browser, studio) for _ in range(3)]
    try:
        boxes = []
        for pg in pages:
            tab(pg, "Parameters")
            boxes.append(param_box(pg, "rho0"))
        rng = np.random.default_rng(3)
        deadline = time.monotonic() + 8.0
        while time.monotonic() < deadline:  # three tabs changing the same slider at once
            for box in boxes:
                box.fill(f"{rng.uniform(0.3, 1.0):.2f}")
        wait_for(lambda: not studio.panels.params_busy())
        pages[0].wait_for_timeout(2500)  # the commits' echoes (ECHO_DELAY) have gone out
        want = f"{studio.runner.params.local_planner.rho0:g}"
        shown = [b.input_value() for b in boxes]
        assert shown == [want] * 3, (shown, want)
    finally:
        for pg in pages:
            pg.context.close()


def test_typing_a_speed_commits_the_final_value(page: Any, studio: Studio) -> None:
    tab(page, "Run")
    close_notifications(page)
    box = param_box(page, "speed [x real time]")
    # 0.5 passes through 0 (below 0.5x): before, 0 was refused and snapped the box back
    _type(box, "0.5")
    wait_for(lambda: studio.runner_rtf() == pytest.approx(0.5))
    page.wait_for_timeout(1500)
    assert box.input_value() == "0.5"
    assert studio.runner_rtf() == pytest.approx(0.5)
    assert page.locator("text=Invalid speed").count() == 0
    _type(box, "1")
    wait_for(lambda: studio.runner_rtf() == pytest.approx(1.0))

"""A studio page in Debian's headless Chromium (Playwright), shared by the browser tests of the
tools, replay, map editing and video export (tests/studio/test_browser_*.py)."""

from __future__ import annotations

import io
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

CHROMIUM = Path("/usr/bin/chromium")
LAUNCH_ARGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-dev-shm-usage",
]
VIEWPORT = {"width": 1024, "height": 680}


@contextmanager
def open_page(url: str) -> Iterator[Any]:
    """A connected page of the studio at ``url`` with its client script loaded."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
        context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
        pg = context.new_page()
        pg.set_default_timeout(120_000)  # a shared, busy machine: clicks can take seconds
        pg.goto(url)
        pg.wait_for_function(
            "() => !document.body.innerText.includes('Connecting...')", timeout=60_000
        )
        pg.wait_for_function(
            "() => !!window.__viserMutable?.nodeRefFromName?.['/robot']", timeout=60_000
        )
        # the studio's poster (studio.poster) is gone once the scene shows the map
        pg.wait_for_function("() => !document.getElementById('hp-poster')", timeout=60_000)
        pg.wait_for_function("() => !!(window.__hp && window.__hp.ready)", timeout=30_000)
        close_notifications(pg)
        try:
            yield pg
        finally:
            context.close()
            browser.close()


def close_notifications(page: Any) -> None:
    page.evaluate(
        "() => document.querySelectorAll('.mantine-Notification-closeButton')"
        ".forEach((b) => b.click())"
    )


def wait_for(pred: Any, timeout: float = 45.0, interval: float = 0.2) -> Any:
    deadline = time.monotonic() + timeout
    while True:
        v = pred()
        if v:
            return v
        if time.monotonic() > deadline:
            raise AssertionError(f"not within {timeout} s")
        time.sleep(interval)


def tab(page: Any, name: str) -> None:
    page.get_by_role("tab", name=name).click()
    page.wait_for_timeout(300)


def screen_of(page: Any, x: float, y: float) -> tuple[float, float]:
    """Client pixel of the world point (x, y) on the ground."""
    p = page.evaluate(f"() => window.__hp.screenOf({float(x)}, {float(y)}, 0)")
    return float(p[0]), float(p[1])


def canvas_pixels(page: Any) -> np.ndarray:
    from PIL import Image

    png = page.locator("canvas").first.screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int64)


def number_box(page: Any, label: str) -> Any:
    """The number box of the control labelled ``label`` (a slider's or a number's)."""
    lab = page.locator("label", has_text=label).first
    row = lab.locator("xpath=ancestor::div[3]")
    return row.locator("input:not([type=hidden])").last


def notification_texts(page: Any) -> str:
    return page.evaluate(
        "() => [...document.querySelectorAll('.mantine-Notification-root')]"
        ".map((n) => n.innerText).join('\\n')"
    )

"""End-to-end in Debian's headless Chromium: a new page's first picture (issue 13: 9).

The map is visible the moment its texture is in the scene (the studio has no environment map,
so viser does not hold its canvas at 5 % opacity while one loads), and the nodes that start
empty (trajectory, laser hits, forces at the robot, the predicted trail) are hidden on the
first frame and appear in the browser once the run gives them something to draw.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from studio.app import Studio
from studio.bench import FIRST_PICTURE_JS
from tests.studio.browser_page import CHROMIUM, LAUNCH_ARGS, VIEWPORT, close_notifications, tab

sync_api = pytest.importorskip("playwright.sync_api")
pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium"),
]

#: what three.js draws of a node: its effective visibility and how many items (line segments,
#: points, instances) its geometry holds
DRAWN_JS = """
(name) => {
  const o = window.__viserMutable?.nodeRefFromName?.[name];
  if (!o) return null;
  let vis = true;
  for (let p = o; p; p = p.parent) vis = vis && p.visible;
  let n = 0;
  o.traverse((c) => {
    const g = c.geometry;
    if (!g) return;
    const k = c.isInstancedMesh ? c.count
      : (g.attributes?.instanceStart?.count ?? g.attributes?.position?.count ?? 0);
    if (k > n) n = k;
  });
  return {vis, n};
}
"""
#: empty while paused at t = 0: no step driven, no scan taken, no force computed
EMPTY_AT_START = ("/trajectory", "/laser/hits", "/forces/robot", "/safety/trail")


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(port=0, real_time_factor=1.0)
    st.start()
    st.reset().result(60)  # paused at t = 0, the path shown
    yield st
    st.stop()


def _drawn(page: Any, name: str) -> dict[str, Any]:
    d = page.evaluate(DRAWN_JS, name)
    assert d is not None, f"{name} is not in the browser's scene"
    return dict(d)


def test_first_picture_is_opaque_and_empty_nodes_appear_with_content(
    studio: Studio, wait: Any
) -> None:
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
        try:
            page = browser.new_page(viewport=VIEWPORT)
            page.set_default_timeout(120_000)
            page.goto(studio.url, wait_until="commit")
            marks = page.evaluate(FIRST_PICTURE_JS)
            # the canvas is already opaque when the map's texture arrives: the first picture
            assert "texture" in marks and marks.get("visible") == marks["texture"]
            assert float(
                page.evaluate("() => getComputedStyle(window.__viserMutable.canvas).opacity")
            ) == pytest.approx(1.0)
            page.wait_for_function(
                "() => !!window.__viserMutable?.nodeRefFromName?.['/robot']", timeout=60_000
            )
            page.wait_for_function(
                "() => !document.body.innerText.includes('Connecting...')", timeout=60_000
            )
            close_notifications(page)
            # nothing to draw yet: hidden in the browser; the path (and its lookahead) is shown
            for name in EMPTY_AT_START:
                assert _drawn(page, name)["vis"] is False, name
            wait(lambda: _drawn(page, "/plan/path")["vis"], timeout=60)
            assert _drawn(page, "/plan/path")["n"] > 0
            assert _drawn(page, "/lookahead")["vis"]
            assert _drawn(page, "/robot")["vis"]

            studio.play().result(60)
            # each appears once it has content, drawn with that content
            for name in EMPTY_AT_START:
                wait(lambda name=name: _drawn(page, name)["vis"], timeout=90)
                assert _drawn(page, name)["n"] > 0, name
            studio.pause().result(60)
            # no moving obstacles: nothing tracked, the tracks stay hidden
            assert _drawn(page, "/safety/tracks")["vis"] is False

            # the View tab's toggle still hides and shows the trajectory
            tab(page, "View")
            box = page.locator("label", has_text="trajectory").first
            box.click()
            wait(lambda: _drawn(page, "/trajectory")["vis"] is False, timeout=60)
            box.click()
            wait(lambda: _drawn(page, "/trajectory")["vis"], timeout=60)
        finally:
            browser.close()

"""End-to-end in Debian's headless Chromium: tuning sessions as a user runs them (issue 13,
items 1 and 2 and the status / reset / click-mode / upload defects).

Switching scenario keeps the tuned parameters (or takes the scenario's own, on request), the
session zip downloads and opens again by upload, a scenario YAML upload says what to do,
Reset pauses at t = 0 with the path drawn and the scenario's goal, the status shows the goal's
clock and limit, and Add obstacle returns the click mode to what it was.
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from planner.sim.session import load_session
from planner.world.polyline_check import first_blocked
from studio import layers as L
from studio.app import Studio
from studio.clients import fit_camera
from tests.studio.browser_page import notification_texts, screen_of
from tests.studio.conftest import wait_until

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
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def wait() -> Any:
    """``wait(pred, timeout=45)``: a busy shared machine renders slowly."""
    from tests.studio.conftest import wait_until

    return lambda pred, timeout=45.0: wait_until(pred, timeout, 0.2)


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(ROOT / "maps/scenarios/house.yaml", port=0, real_time_factor=2.0)
    st.start()
    yield st
    st.stop()


@pytest.fixture(scope="module")
def page(studio: Studio) -> Iterator[Any]:
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=LAUNCH_ARGS)
        context = browser.new_context(
            viewport={"width": 1024, "height": 680}, accept_downloads=True
        )
        pg = context.new_page()
        pg.set_default_timeout(120_000)  # a shared, busy machine: clicks can take seconds
        pg.goto(studio.url)
        pg.wait_for_function(
            "() => !document.body.innerText.includes('Connecting...')", timeout=60_000
        )
        pg.wait_for_function(
            "() => !!window.__viserMutable?.nodeRefFromName?.['/robot']", timeout=60_000
        )
        # the studio's poster (studio.poster) is gone once the scene shows the map
        pg.wait_for_function("() => !document.getElementById('hp-poster')", timeout=60_000)
        pg.wait_for_function("() => !!(window.__hp && window.__hp.ready)", timeout=60_000)
        _close_notifications(pg)
        yield pg
        context.close()
        browser.close()


def _close_notifications(page: Any) -> None:
    page.evaluate(
        "() => document.querySelectorAll('.mantine-Notification-closeButton')"
        ".forEach((b) => b.click())"
    )


def _tab(page: Any, name: str) -> None:
    page.get_by_role("tab", name=name).click(force=True)
    page.wait_for_timeout(300)


def _choose(page: Any, label: str, option: str) -> None:
    """Pick ``option`` in the dropdown labelled ``label`` as a user does: a dropdown that did
    not open (the click came while the panel re-rendered; it failed once) is opened again."""
    row = page.locator("label:visible", has_text=label).first.locator("xpath=ancestor::div[3]")
    opt = page.get_by_role("option", name=option, exact=True)
    for attempt in range(3):
        row.locator("input:not([type=hidden])").first.click(force=True)
        try:
            opt.wait_for(state="visible", timeout=15_000)
            break
        except sync_api.TimeoutError:
            if attempt == 2:
                raise
            page.keyboard.press("Escape")
    opt.click(force=True)


def _number_box(page: Any, label: str) -> Any:
    row = page.locator("label:visible", has_text=label).first.locator("xpath=ancestor::div[3]")
    return row.locator("input:not([type=hidden])").first


STATUS_JS = """
() => {
  const cells = [...document.querySelectorAll('td')];
  const td = cells.find((c) => c.innerText.includes('robot surface to obstacle'));
  const table = td?.closest('table');
  return table?.parentElement?.innerText ?? '';
}
"""


def _status(page: Any) -> str:
    """The status panel's text (the markdown block around the table with the clearance row)."""
    return str(page.evaluate(STATUS_JS))


def _notified(page: Any, text: str) -> bool:
    return page.locator(".mantine-Notification-root", has_text=text).count() > 0


def _on_canvas(page: Any, p: tuple[float, float]) -> bool:
    """Whether the client pixel ``p`` is the scene's canvas (not a panel over it)."""
    js = f"() => document.elementFromPoint({p[0]}, {p[1]})?.tagName === 'CANVAS'"
    return bool(page.evaluate(js))


def _top_down(page: Any, studio: Studio) -> None:
    """The studio's own top-down camera on the map, settled (two reads 0.3 s apart agree)."""
    g = studio.scenario.map.grid.geometry
    assert studio.server is not None
    fit_camera(studio.server, g)
    probe = (g.origin_x + 0.5 * g.size_m[0], g.origin_y + 0.5 * g.size_m[1])

    def settled() -> bool:
        p = screen_of(page, *probe)
        page.wait_for_timeout(300)
        q = screen_of(page, *probe)
        return abs(p[0] - q[0]) + abs(p[1] - q[1]) < 0.5

    wait_until(settled, 20.0, 0.1)


def _drag_until(
    page: Any,
    studio: Studio,
    pa: tuple[float, float],
    pb: tuple[float, float],
    steps: int,
    done: Any,
) -> None:
    """Drag the mouse from the map point ``pa`` to ``pb`` (world m) in ``steps`` moves until
    ``done()``. A drag whose press did not reach the map (it failed in CI) moved the camera
    instead: each try first puts the top-down camera back, up to three tries, 10 s apart."""
    for attempt in range(3):
        _top_down(page, studio)
        a, b = screen_of(page, *pa), screen_of(page, *pb)
        page.mouse.move(*a)
        page.mouse.down()
        for i in range(1, steps + 1):
            page.mouse.move(a[0] + (b[0] - a[0]) * i / steps, a[1] + (b[1] - a[1]) * i / steps)
            page.wait_for_timeout(60)
        page.mouse.up()
        try:
            wait_until(done, 10.0, 0.2)
            return
        except AssertionError as exc:
            if attempt == 2:
                cams = [
                    (c.camera.position, c.camera.look_at)
                    for c in studio.server.get_clients().values()
                ]
                raise AssertionError(
                    f"{exc} after 3 drags {pa} -> {pb} (pixels {a} -> {b}); the studio said "
                    f"{list(studio.messages)[-3:]}; cameras {cams}; "
                    f"the page shows {notification_texts(page)!r}"
                ) from None


def _canvas_pixels(page: Any) -> np.ndarray:
    from PIL import Image

    png = page.locator("canvas").first.screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int64)


def test_switch_keeps_tuned_parameters_unless_asked(page: Any, studio: Studio, wait: Any) -> None:
    _tab(page, "Parameters")
    box = _number_box(page, "att_gain")
    box.fill("2.7")
    box.press("Enter")
    wait(lambda: studio.runner.params.local_planner.att_gain == 2.7)
    _tab(page, "Files")
    _choose(page, "map / scenario", "scenario: u_trap")
    wait(lambda: studio.scenario.name == "u_trap")
    wait(lambda: "scenario: u_trap" in _status(page))
    assert studio.runner.params.local_planner.att_gain == 2.7  # kept
    u_trap_own = studio._sessions.own_params.local_planner.att_gain
    assert u_trap_own != 2.7
    page.get_by_role("button", name="Use this scenario's parameters").click(force=True)
    wait(lambda: studio.runner.params.local_planner.att_gain == u_trap_own)
    _tab(page, "Parameters")
    wait(lambda: float(_number_box(page, "att_gain").input_value()) == u_trap_own)
    # the other choice: switching takes the scenario's own parameters
    _tab(page, "Parameters")
    box = _number_box(page, "att_gain")
    box.fill("2.9")
    box.press("Enter")
    wait(lambda: studio.runner.params.local_planner.att_gain == 2.9)
    _tab(page, "Files")
    _choose(page, "on switching scenario", "use the scenario's own parameters")
    wait(lambda: not studio._sessions.keep_params)
    _choose(page, "map / scenario", "scenario: house")
    wait(lambda: studio.scenario.name == "house")
    wait(
        lambda: (
            studio.runner.params.local_planner.att_gain
            == studio._sessions.own_params.local_planner.att_gain
        )
    )
    assert studio.runner.params.local_planner.att_gain != 2.9
    _choose(page, "on switching scenario", "keep my tuned parameters")
    wait(lambda: studio._sessions.keep_params)


def test_session_zip_downloads_and_opens_again(
    page: Any, studio: Studio, wait: Any, tmp_path: Path
) -> None:
    _tab(page, "Files")
    _choose(page, "map / scenario", "scenario: u_trap")
    wait(lambda: studio.scenario.name == "u_trap")
    studio.set_param("apf_local.rep_gain", 9.5).result(10)
    with page.expect_download(timeout=30_000) as info:
        page.get_by_role("button", name="Session (zip: map + scenario + parameters)").click(
            force=True
        )
    assert info.value.suggested_filename == "u_trap_session.zip"
    z = tmp_path / "moved" / "u_trap_session.zip"
    z.parent.mkdir()
    info.value.save_as(str(z))
    names = zipfile.ZipFile(z).namelist()
    assert {"scenario.yaml", "params.yaml", "u_trap.yaml", "u_trap.pgm"} <= set(names)
    params_doc = yaml.safe_load(zipfile.ZipFile(z).read("params.yaml"))
    assert params_doc["apf_local"]["rep_gain"] == 9.5
    # the moved file runs headless with the same scenario and parameters
    sc = load_session(z)
    assert sc.params.local_planner.rep_gain == 9.5 and sc.goal == studio.scenario.goal
    # open it again in the studio from another scenario, parameters and all
    _choose(page, "map / scenario", "scenario: house")
    wait(lambda: studio.scenario.name == "house")
    studio.set_param("apf_local.rep_gain", 4.0).result(10)
    _close_notifications(page)
    page.locator("input[type='file']").first.set_input_files(str(z))
    wait(lambda: studio.scenario.name == "u_trap", timeout=30)
    wait(lambda: studio.runner.params.local_planner.rep_gain == 9.5)
    wait(lambda: "session: u_trap_session" in _status(page))
    # the undo key puts back the parameters in force before the session was opened (on the
    # session's map: undo covers parameters); redo applies the session's again
    page.evaluate("() => document.activeElement?.blur?.()")
    page.keyboard.press("z")
    wait(lambda: studio.runner.params.local_planner.rep_gain == 4.0, timeout=30)
    assert studio.scenario.name == "u_trap"
    page.keyboard.press("y")
    wait(lambda: studio.runner.params.local_planner.rep_gain == 9.5, timeout=30)
    # a scenario YAML alone is refused with what to do instead
    _close_notifications(page)
    page.locator("input[type='file']").first.set_input_files(
        str(ROOT / "maps/scenarios/house.yaml")
    )
    wait(lambda: _notified(page, "upload a session zip instead"), timeout=15)
    assert studio.scenario.name == "u_trap"


def test_status_shows_the_goal_clock_and_reset_pauses_with_the_path(
    page: Any, studio: Studio, wait: Any
) -> None:
    _tab(page, "Run")
    studio.play().result(5)
    wait(lambda: studio.runner.latest().t > 1.0)
    wait(lambda: " s of " in _status(page) and "clock" in _status(page))
    limit = studio.runner.latest().time_limit
    assert f"of {limit:.0f} s" in _status(page)
    # a goal somewhere else (dropped by the user), then Reset
    g0 = studio.scenario.goal
    studio.request_goal((g0[0] - 1.0, g0[1])).result(10)
    wait(lambda: abs(studio.runner.latest().goal[0] - (g0[0] - 1.0)) < 1e-6)
    page.get_by_role("button", name="Reset").click(force=True)
    wait(lambda: studio.runner.paused and studio.runner.latest().t == 0.0)
    snap = studio.runner.latest()
    assert snap.goal == (g0[0], g0[1])  # the scenario's goal again
    wait(lambda: "paused" in _status(page).split("t = ")[0] and "t = 0.00 s" in _status(page))
    page.wait_for_timeout(1500)
    assert studio.runner.latest().t == 0.0  # no auto-play
    # the path is drawn while paused at t = 0
    want = np.array(L.PATH_RGB)
    wait(lambda: (np.abs(_canvas_pixels(page) - want).sum(axis=2) < 40).sum() > 50, timeout=20)


def test_add_obstacle_returns_the_click_mode(page: Any, studio: Studio, wait: Any) -> None:
    _tab(page, "Run")
    mode = _number_box(page, "click sets")
    assert mode.input_value() == "goal"
    n0 = len(studio.runner.latest().obstacles_r)
    _close_notifications(page)
    page.get_by_role("button", name="Add obstacle").click(force=True)
    wait(lambda: mode.input_value() == "obstacle")
    # a free spot near the start
    s = studio.runner.latest().start
    x, y = screen_of(page, s.x + 0.6, s.y)
    page.mouse.click(x, y)
    wait(lambda: len(studio.runner.latest().obstacles_r) == n0 + 1)
    wait(lambda: mode.input_value() == "goal")


def test_drag_draws_a_moving_obstacle_and_a_wall_crossing_is_refused(
    page: Any, studio: Studio, wait: Any
) -> None:
    _tab(page, "Run")
    studio.clear_obstacles().result(5)
    # the previous test's disc sat where the drag starts: a press on its stale mesh (the
    # render loop removes it a frame later) would not reach the map and start no drag
    wait(lambda: page.evaluate("() => !window.__viserMutable.nodeRefFromName['/obstacles']"))
    _choose(page, "click sets", "obstacle")
    wait(lambda: studio._obstacle_drag is not None and studio._obstacle_drag.armed)
    _close_notifications(page)
    s = studio.runner.latest().start
    line = [(s.x + 0.4, s.y), (s.x + 1.2, s.y)]
    _drag_until(page, studio, *line, 10, lambda: len(studio.runner.latest().obstacles_r) >= 1)
    assert len(studio.runner.latest().obstacles_r) == 1
    wait(lambda: _notified(page, "Moving obstacle added"))
    wps = studio.runner.call(lambda sim: sim.obstacles.specs[0].waypoints).result(5)
    assert len(wps) >= 2 and wps[-1][0] - wps[0][0] > 0.4
    # across the map: through walls, refused. The line is the part of the map's width on
    # the uncovered canvas: the camera's framing varies (the map's left edge was once off
    # screen) and its far side lies under the control panel, where a release lands on a
    # panel button ("Clear obstacles"), not on the canvas
    g = studio.scenario.map.grid.geometry
    _top_down(page, studio)
    xs = np.arange(g.origin_x + 0.2, g.origin_x + g.size_m[0] - 0.2, 0.1)
    seen = [float(x) for x in xs if _on_canvas(page, screen_of(page, float(x), s.y))]
    line = [(seen[0], s.y), (seen[-1], s.y)]
    assert studio.runner.call(
        lambda sim: first_blocked(sim.static.occupied, sim.world.geometry, line)
    ).result(5), f"{line} crosses no wall"
    _drag_until(page, studio, *line, 15, lambda: _notified(page, "crosses a wall"))
    assert len(studio.runner.latest().obstacles_r) == 1
    _choose(page, "click sets", "goal")
    wait(lambda: not studio._obstacle_drag.armed)
    studio.clear_obstacles().result(5)


def test_tune_any_parameter_ranked_by_clearance(page: Any, studio: Studio, wait: Any) -> None:
    studio.sweep_workers = 1
    _tab(page, "Tune")
    for h in studio.panels.tune_params.values():
        if h.value:
            row = page.locator("label:visible", has_text=h.label).first
            row.click(force=True)
    wait(lambda: not any(h.value for h in studio.panels.tune_params.values()))
    _choose(page, "any parameter", "apf_local.max_speed")
    page.get_by_role("button", name="Add to the sweep").click(force=True)
    wait(lambda: "apf_local.max_speed" in studio.panels.tune_params)
    _choose(page, "rank by", "success, then clearance")
    box = _number_box(page, "repeats")
    box.fill("1")
    box.press("Enter")
    wait(lambda: studio.panels.tune_repeats.value == 1)
    page.get_by_role("button", name="Run sweep").click(force=True)
    wait(lambda: page.locator("text=ranked by success").count() > 0, timeout=240)
    text = page.locator("p:visible", has_text="(rank 1)").first.inner_text()
    assert "rank 1" in text and "max_speed" in text and "combination" not in text
    header = page.locator("th", has_text="rank").count()
    assert header >= 1 and page.locator("th", has_text="clear m").count() >= 1

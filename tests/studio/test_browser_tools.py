"""The tools RViz / Foxglove users reach for, in Debian's Chromium: cursor readout (x, y, cell,
cost), scale bar and grid, keyboard shortcuts and the help overlay, the measuring tool,
centre-on-robot and follow, markers that keep a minimum size on screen, units on the controls,
undo / redo / reset to defaults, and number boxes holding text that is not a number."""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from studio.app import Studio
from tests.studio.browser_page import (
    CHROMIUM,
    close_notifications,
    notification_texts,
    number_box,
    open_page,
    screen_of,
    tab,
    wait_for,
)

pytest.importorskip("playwright.sync_api")
pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium"),
]


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(port=0, real_time_factor=1.0)
    st.start()
    st.pause().result(5)
    yield st
    st.stop()


@pytest.fixture(scope="module")
def page(studio: Studio) -> Iterator[Any]:
    with open_page(studio.url) as pg:
        yield pg


def _readout(page: Any) -> str:
    return page.locator("#hp-cursor").inner_text()


def test_cursor_shows_world_position_cell_and_cost(page: Any, studio: Studio) -> None:
    grid = studio.scenario.map.grid
    pose = studio.runner.latest().pose
    # the robot's position, then a wall cell
    wait_for(lambda: page.evaluate("() => !!window.__hp.cost"))
    sx, sy = screen_of(page, pose.x, pose.y)
    page.mouse.move(sx, sy)
    text = wait_for(lambda: (t := _readout(page)).startswith("x ") and t)
    m = re.match(r"x (-?[\d.]+) m, y (-?[\d.]+) m · cell \((\d+), (\d+)\) · cost (\d+)", text)
    assert m, text
    x, y = float(m[1]), float(m[2])
    assert abs(x - pose.x) < 0.05 and abs(y - pose.y) < 0.05
    ix, iy = grid.world_to_grid(np.array([[x, y]]))
    assert (int(m[3]), int(m[4])) == (int(ix[0]), int(iy[0]))
    cost = studio.runner.call(lambda s: s.costmap.cost.copy()).result(5)
    assert int(m[5]) == int(cost[int(m[4]), int(m[3])])
    # a lethal cell (a wall) reads "254 lethal"
    cells = np.argwhere(cost == 254)  # (iy, ix), the one nearest the robot (on screen)
    centres = grid.grid_to_world(cells[:, 1], cells[:, 0])
    c = centres[np.argmin(np.hypot(centres[:, 0] - pose.x, centres[:, 1] - pose.y))]
    page.mouse.move(*screen_of(page, c[0], c[1]))
    wait_for(lambda: "cost 254 lethal" in _readout(page))


def test_scale_bar_and_grid(page: Any, studio: Studio) -> None:
    bar = page.locator("#hp-scalebar")
    wait_for(lambda: bar.is_visible())
    metres = float(bar.get_attribute("data-metres"))
    pixels = float(bar.get_attribute("data-pixels"))
    assert bar.inner_text().strip() in (f"{metres:g} m", f"{round(metres * 100)} cm")
    # the bar's length on screen is that many metres on the map
    a = screen_of(page, 0.0, 0.0)
    b = screen_of(page, metres, 0.0)
    assert abs(abs(b[0] - a[0]) - pixels) <= 2.0
    grid = page.evaluate("() => !!window.__viserMutable.nodeRefFromName['/tools/grid']?.visible")
    assert grid and studio.tools.grid_step == 1.0


def test_keys_play_pause_step_reset_and_help(page: Any, studio: Studio) -> None:
    r = studio.runner
    page.mouse.click(5, 5)  # focus the page, not a box (top-left corner is outside the map)
    assert r.paused
    page.keyboard.press(" ")
    wait_for(lambda: not r.paused)
    wait_for(lambda: r.latest().t > 0.3)
    page.keyboard.press(" ")
    wait_for(lambda: r.paused)
    t0 = r.latest().t
    page.keyboard.press("s")
    wait_for(lambda: r.latest().t > t0 + 1e-9)
    assert r.paused
    page.keyboard.press("r")
    wait_for(lambda: r.latest().t == 0.0)
    page.keyboard.press("?")
    help_box = page.locator("#hp-help")
    wait_for(lambda: help_box.is_visible())
    assert "play / pause" in help_box.inner_text() and "measuring tool" in help_box.inner_text()
    page.keyboard.press("Escape")
    wait_for(lambda: not help_box.is_visible())


def test_measuring_tool(page: Any, studio: Studio) -> None:
    page.keyboard.press("m")
    box = page.locator("#hp-measure")
    wait_for(lambda: box.is_visible() and "first point" in box.inner_text())
    goal = studio.runner.latest().goal
    p0, p1 = (0.5, 0.0), (3.5, 4.0)  # 5 m apart
    page.mouse.click(*screen_of(page, *p0))
    page.mouse.click(*screen_of(page, *p1))
    wait_for(lambda: "distance" in box.inner_text())
    assert abs(float(box.get_attribute("data-distance")) - 5.0) < 0.05, box.inner_text()
    assert "heading 53.1" in box.inner_text() or "heading 53.2" in box.inner_text()
    # measuring clicks do not move the goal
    page.wait_for_timeout(500)
    assert studio.runner.latest().goal == goal
    page.keyboard.press("Escape")
    wait_for(lambda: not box.is_visible())


def test_centre_on_robot_and_markers_keep_a_minimum_size(page: Any, studio: Studio) -> None:
    tab(page, "View")
    client = next(iter(studio.server.get_clients().values()))
    # zoom far out, off to the side: the robot is tiny and off centre
    client.camera.look_at = (30.0, 30.0, 0.0)
    client.camera.position = (30.0, 30.0, 120.0)
    page.wait_for_timeout(800)
    k = wait_for(
        lambda: (
            (v := page.evaluate("() => window.__viserMutable.nodeRefFromName['/robot'].scale.x"))
            > 1.5
            and v
        )
    )
    assert k > 1.5  # drawn larger than its real size so it stays visible
    page.get_by_role("button", name="Centre on robot").click()
    pose = studio.runner.latest().pose
    rect = page.evaluate(
        "() => { const r = window.__viserMutable.canvas.getBoundingClientRect();"
        " return [r.left + r.width / 2, r.top + r.height / 2]; }"
    )

    def centred() -> bool:
        x, y = screen_of(page, pose.x, pose.y)
        return abs(x - rect[0]) < 6 and abs(y - rect[1]) < 6

    wait_for(centred, timeout=60)
    # follow robot: the view moves with the robot
    page.locator("label", has_text="follow robot").first.click()
    wait_for(lambda: client.client_id in studio.tools.following)
    studio.play()
    wait_for(lambda: studio.runner.latest().t > 2.0)
    studio.pause().result(5)
    pose = studio.runner.latest().pose
    wait_for(lambda: centred(), timeout=60)
    page.locator("label", has_text="follow robot").first.click()
    wait_for(lambda: client.client_id not in studio.tools.following)
    studio.reset().result(5)
    studio.pause().result(5)


def test_units_undo_redo_and_reset_to_defaults(page: Any, studio: Studio) -> None:
    tab(page, "Parameters")
    assert page.locator("label", has_text="max_vel_x [m/s]").count() >= 1
    before = studio.current_params().local_planner.att_gain
    box = number_box(page, "att_gain")
    box.fill(f"{before + 1.0:g}")
    box.press("Enter")
    wait_for(lambda: studio.current_params().local_planner.att_gain == before + 1.0)
    page.mouse.click(5, 5)
    page.keyboard.press("z")  # undo
    wait_for(lambda: studio.current_params().local_planner.att_gain == before)
    wait_for(lambda: float(number_box(page, "att_gain").input_value()) == before)
    page.keyboard.press("y")  # redo
    wait_for(lambda: studio.current_params().local_planner.att_gain == before + 1.0)
    page.get_by_role("button", name="Undo").click()
    wait_for(lambda: studio.current_params().local_planner.att_gain == before)
    # reset one group to the tree's defaults
    box = number_box(page, "rep_gain")
    default = studio.current_params().local_planner.rep_gain
    box.fill(f"{default * 2:g}")
    box.press("Enter")
    wait_for(lambda: studio.current_params().local_planner.rep_gain == default * 2)
    page.get_by_role("button", name="Reset to defaults").click()
    wait_for(lambda: studio.current_params().local_planner.rep_gain != default * 2)
    wait_for(lambda: "parameter(s) reset" in notification_texts(page))
    close_notifications(page)


@pytest.mark.parametrize("typed", ["abc", "", "-", ".", "nan"])
def test_number_box_with_text_says_so_and_shows_the_value_in_force(
    page: Any, studio: Studio, typed: str
) -> None:
    tab(page, "Parameters")
    close_notifications(page)
    value = studio.current_params().local_planner.lookahead
    box = number_box(page, "lookahead")
    box.click()
    box.press("Control+a")
    box.press("Backspace")
    if typed:
        box.press_sequentially(typed)
    box.press("Enter")
    wait_for(lambda: "is not a number" in notification_texts(page))
    assert "lookahead" in notification_texts(page) and f"stays {value:g}" in notification_texts(
        page
    )
    wait_for(lambda: box.input_value() == f"{value:g}")
    assert studio.current_params().local_planner.lookahead == value
    close_notifications(page)


@pytest.mark.parametrize(
    ("tab_name", "label"),
    [("Replay", "timeline [s]"), ("Map", "brush radius [m]"), ("Tune", "spread")],
)
def test_every_number_box_with_text_says_so(
    page: Any, studio: Studio, tab_name: str, label: str
) -> None:
    """Not only parameter controls: the timeline, the brush radius and the Auto-tune boxes say
    "not a number" too, naming the box and the value it keeps, and show that value again."""
    tab(page, tab_name)
    close_notifications(page)
    box = number_box(page, label)
    wait_for(lambda: box.is_visible())
    kept = box.input_value()
    box.click()
    box.press("Control+a")
    box.press("Backspace")
    box.press_sequentially("abc")
    box.press("Enter")
    wait_for(lambda: "is not a number" in notification_texts(page))
    text = notification_texts(page)
    assert f"{label}: 'abc' is not a number; it stays" in text, text
    wait_for(lambda: box.input_value() != "" and float(box.input_value()) == float(kept))
    close_notifications(page)


def test_a_parameter_yaml_import_is_undone_with_z(page: Any, studio: Studio, tmp_path: Any) -> None:
    """Files tab: import a parameter YAML; the box shows the imported value; the undo key puts
    the previous value back (box and simulator), redo applies the import again."""
    before = studio.current_params().local_planner.att_gain
    imported = round(before + 0.5, 1)  # on the control's 0.1 grid
    yml = tmp_path / "tuned.yaml"
    yml.write_text(f"apf_local:\n  att_gain: {imported}\n")
    tab(page, "Files")
    with page.expect_file_chooser() as fc:
        page.get_by_role("button", name="Import parameters (YAML)").click()
    fc.value.set_files(str(yml))
    wait_for(lambda: studio.current_params().local_planner.att_gain == imported)
    wait_for(lambda: "Parameters imported" in notification_texts(page))
    tab(page, "Parameters")
    wait_for(lambda: float(number_box(page, "att_gain").input_value()) == imported)
    page.mouse.click(5, 5)
    page.keyboard.press("z")
    wait_for(lambda: studio.current_params().local_planner.att_gain == before)
    wait_for(lambda: float(number_box(page, "att_gain").input_value()) == before)
    page.keyboard.press("y")
    wait_for(lambda: studio.current_params().local_planner.att_gain == imported)
    page.keyboard.press("z")
    wait_for(lambda: studio.current_params().local_planner.att_gain == before)
    close_notifications(page)


def test_the_readme_picture_names_every_tab_the_page_has(page: Any) -> None:
    """The README's tab picture (static/make_tab_screenshots.py draws one panel per tab)
    names exactly the tabs the page shows, in order: a new tab fails this until the picture
    and its caption are redrawn."""
    from pathlib import Path

    from PIL import Image

    repo = Path(__file__).resolve().parents[2]
    tabs = page.get_by_role("tab")
    names = [tabs.nth(i).inner_text().strip() for i in range(tabs.count())]
    readme = (repo / "README.md").read_text()
    m = re.search(r"!\[Every tab of the studio's panel: ([^\]]+)\]\((static/[\w.]+\.png)\)", readme)
    assert m, "no tab picture in the README"
    assert [s.strip() for s in m[1].split(",")] == names
    with Image.open(repo / m[2]) as im:
        assert im.width >= 300 * len(names)  # one readable panel per tab, side by side

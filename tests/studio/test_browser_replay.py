"""Replay and compare in Debian's Chromium: the timeline scrubs the current and the previous
run (the robot drawn where the run had it at t), the previous run stays as a faint overlay with
both runs' figures side by side, and a bag opened from the Replay tab is replayed on its map."""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from planner.bag.record import record_run
from planner.config.params import get_value
from planner.sim.scenario import load_scenario
from studio.app import Studio
from tests.studio.browser_page import (
    CHROMIUM,
    canvas_pixels,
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
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(REPO / "maps" / "scenarios" / "corridor.yaml", port=0, real_time_factor=20.0)
    st.start()
    yield st
    st.stop()


@pytest.fixture(scope="module")
def page(studio: Studio) -> Iterator[Any]:
    with open_page(studio.url) as pg:
        yield pg


def _robot_xy(page: Any) -> tuple[float, float]:
    p = page.evaluate("() => window.__viserMutable.nodeRefFromName['/robot'].position")
    return float(p["x"]), float(p["y"])


def test_previous_run_overlay_and_figures_side_by_side(page: Any, studio: Studio) -> None:
    runner = studio.runner
    wait_for(lambda: runner.latest().status == "reached", timeout=60)
    first = runner.latest()
    tab(page, "Parameters")
    box = number_box(page, "max_vel_x")
    box.fill("0.3")
    box.press("Enter")
    wait_for(lambda: get_value(studio.current_params(), "apf_local.max_vel_x") == 0.3)
    studio.reset().result(5)
    for _ in range(20):  # a new run, a few steps long: the previous one is archived
        studio.step().result(5)
    wait_for(lambda: studio.runs.previous is not None, timeout=60)
    tab(page, "Replay")
    text = wait_for(
        lambda: (
            (
                t := page.locator("td", has_text="time to goal").first.evaluate(
                    "(e) => e.closest('table')?.innerText || ''"
                )
            )
            and "max_vel_x" in t
            and t
        ),
        timeout=60,
    )
    assert f"reached in {first.t:.2f} s" in text
    assert re.search(r"max_vel_x\s+\S+\s+0\.3", text), text
    # the faint overlay: the previous trajectory's grey on the canvas, along the old path
    wait_for(
        lambda: page.evaluate(
            "() => !!window.__viserMutable.nodeRefFromName['/compare/previous']?.visible"
        )
    )
    mid = first.trajectory[len(first.trajectory) // 3]  # far from the new run's few steps
    sx, sy = screen_of(page, float(mid[0]), float(mid[1]))
    rect = page.locator("canvas").first.bounding_box()

    def grey_there() -> bool:
        px = canvas_pixels(page)
        x, y = int(sx - rect["x"]), int(sy - rect["y"])
        win = px[max(0, y - 4) : y + 5, max(0, x - 4) : x + 5].reshape(-1, 3)
        # the overlay's grey (anti-aliased: a little lighter), unlike the map, path or walls
        grey = (win.max(axis=1) - win.min(axis=1) < 20) & (win.min(axis=1) > 120)
        return bool((grey & (win.max(axis=1) < 200)).any())

    try:
        wait_for(grey_there, timeout=60)
    except AssertionError:
        page.screenshot(path="/tmp/replay_overlay_failure.png")
        raise


def test_scrubbing_shows_the_run_at_t(page: Any, studio: Studio) -> None:
    tab(page, "Replay")
    prev = studio.runs.previous
    assert prev is not None
    page.locator("input[value='current run']").first.click()  # the "replay" dropdown
    page.get_by_role("option", name="previous run").click()
    wait_for(lambda: studio.replay.source == "previous run" and studio.replay.active)
    for t in (2.0, 6.5):
        box = number_box(page, "timeline [s]")
        box.fill(f"{t}")
        box.press("Enter")
        want = prev.at(t)
        assert want is not None

        def there(w: Any = want) -> bool:
            x, y = _robot_xy(page)
            return math.hypot(x - w.pose.x, y - w.pose.y) < 1e-3

        wait_for(
            there,
            timeout=60,
        )
        assert studio.runner.paused
        wait_for(lambda: "replaying" in page.locator("text=replaying").first.inner_text())
    page.get_by_role("button", name="Play replay").click()
    x0 = _robot_xy(page)
    wait_for(lambda: math.hypot(_robot_xy(page)[0] - x0[0], _robot_xy(page)[1] - x0[1]) > 0.05)
    page.get_by_role("button", name="Back to live").click()
    live = studio.runner.latest().pose
    wait_for(lambda: math.hypot(_robot_xy(page)[0] - live.x, _robot_xy(page)[1] - live.y) < 1e-3)


def test_a_bag_replays_on_its_own_map(page: Any, studio: Studio, tmp_path: Path) -> None:
    sc = load_scenario(REPO / "maps" / "scenarios" / "u_trap.yaml")
    sim = sc.make_simulator()
    snaps: list[Any] = []
    bag = tmp_path / "real_robot.bag"
    record_run(sim, bag, storage="ros1", max_steps=200, on_step=snaps.append)
    tab(page, "Replay")
    close_notifications(page)
    with page.expect_file_chooser() as fc:
        page.get_by_role("button", name=re.compile("Open bag")).click()
    fc.value.set_files(str(bag))
    wait_for(lambda: "Bag opened" in notification_texts(page), timeout=60)
    body = lambda: page.evaluate("() => document.body.innerText")  # noqa: E731
    wait_for(lambda: re.search(r"bag: real_robot\.bag: [\d.]+ s, \d+ odometry samples", body()))
    # the bag's map is drawn (u_trap's size), the robot where the bag has it at t
    g = sc.map.grid.geometry
    wait_for(
        lambda: (
            abs(
                page.evaluate("() => window.__viserMutable.nodeRefFromName['/map/grid'].position.x")
                - (g.origin_x + g.width * g.resolution / 2)
            )
            < 1e-3
        ),
        timeout=60,
    )
    box = number_box(page, "timeline [s]")
    box.fill("5")
    box.press("Enter")
    want = min(snaps, key=lambda s: abs(s.t - 5.0) if s.t <= 5.0 + 1e-9 else 1e9)
    wait_for(
        lambda: (
            math.hypot(_robot_xy(page)[0] - want.pose.x, _robot_xy(page)[1] - want.pose.y) < 0.01
        ),
        timeout=60,
    )
    page.get_by_role("button", name="Back to live").click()
    g2 = studio.scenario.map.grid.geometry
    wait_for(
        lambda: (
            abs(
                page.evaluate("() => window.__viserMutable.nodeRefFromName['/map/grid'].position.x")
                - (g2.origin_x + g2.width * g2.resolution / 2)
            )
            < 1e-3
        ),
        timeout=60,
    )


def test_record_global_costmap_then_replay_draws_it(
    page: Any, studio: Studio, tmp_path: Path
) -> None:
    """Run tab: tick *record /global_costmap*, record a ROS 1 bag and stop: the downloaded bag
    holds /global_costmap (bag analyze reports it); opened in the Replay tab, the bag's own
    costmap is drawn over the bag's map."""
    from planner.bag.analysis import analyze_bag

    tab(page, "Run")
    close_notifications(page)
    page.locator("label", has_text="record /global_costmap").first.click()
    wait_for(lambda: studio.panels.record_costmap.value is True)
    page.locator("input[value='ROS 2 (mcap)']").first.click()
    page.get_by_role("option", name="ROS 1 (.bag)").click()
    wait_for(lambda: studio.panels.bag_format.value == "ROS 1 (.bag)")
    page.get_by_role("button", name="Record bag").click()
    wait_for(lambda: studio.recording, timeout=60)
    studio.play().result(10)
    wait_for(lambda: studio._recording is not None and studio._recording.steps > 40, timeout=90)
    with page.expect_download(timeout=90_000) as dl:
        page.get_by_role("button", name="Stop recording").click()
    bag = tmp_path / dl.value.suggested_filename
    dl.value.save_as(bag)
    studio.pause().result(10)
    assert bag.suffix == ".bag"
    a = analyze_bag(bag)
    assert a.costmap_data is not None and a.to_dict()["global_costmap"]["lethal_cells"] > 0
    # the Replay tab draws it
    tab(page, "Replay")
    close_notifications(page)
    with page.expect_file_chooser() as fc:
        page.get_by_role("button", name=re.compile("Open bag")).click()
    fc.value.set_files(str(bag))
    wait_for(lambda: "Bag opened" in notification_texts(page), timeout=60)
    wait_for(lambda: (studio.scene.costmap_key() or ("",))[0] == "bag", timeout=60)
    page.wait_for_function(
        "() => window.__viserMutable.nodeRefFromName['/map/costmap']?.visible === true",
        timeout=60_000,
    )
    page.get_by_role("button", name="Back to live").click()
    wait_for(lambda: (studio.scene.costmap_key() or ("",))[0] != "bag", timeout=60)
    studio.panels.record_costmap.value = False

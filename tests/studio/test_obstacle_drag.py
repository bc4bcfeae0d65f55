"""Moving obstacles drawn by click-drag (issue 13: 8), without a browser: the drag's points
become waypoints, a path through a wall is refused, the click mode returns, and the drag is
only bound to the map in obstacle mode."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

from studio.app import Studio

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(ROOT / "maps/scenarios/u_trap.yaml", port=0)
    st.start()
    st.pause().result(5)
    yield st
    st.stop()


def drag(st: Studio, points: list[tuple[float, float]]) -> Any:
    d = st._obstacle_drag
    assert d is not None
    d._on_drag(SimpleNamespace(phase="start", start_position=(*points[0], 0.0), client=None))
    for p in points[1:-1]:
        d._on_drag(SimpleNamespace(phase="update", end_position=(*p, 0.0), client=None))
    d._on_drag(SimpleNamespace(phase="end", end_position=(*points[-1], 0.0), client=None))
    return d.last


def test_drag_is_bound_only_in_obstacle_mode(studio: Studio) -> None:
    d = studio._obstacle_drag
    assert d is not None and not d.armed
    studio.panels.add_obstacle.value = True
    assert d.armed and studio.panels.click_mode.value == "obstacle"
    studio.panels.click_mode.value = "goal"
    assert not d.armed


def test_drag_gives_waypoints_and_returns_the_click_mode(studio: Studio, wait: Any) -> None:
    studio.clear_obstacles().result(5)
    studio.panels.click_mode.value = "start"
    studio.panels.add_obstacle.value = True
    pts = [(2.0 + 0.1 * i, 1.0) for i in range(11)] + [(3.0, 1.0 + 0.1 * i) for i in range(1, 6)]
    fut = drag(studio, pts)
    assert fut.result(10) == ""
    assert studio.panels.click_mode.value == "start"
    specs = studio.runner.call(lambda s: s.obstacles.specs).result(5)
    assert len(specs) == 1
    wps = specs[0].waypoints
    assert wps[0] == pytest.approx((2.0, 1.0)) and wps[-1] == pytest.approx((3.0, 1.5))
    assert 3 <= len(wps) <= 8  # one every 0.25 m, not every pointer event
    assert not specs[0].loop
    # the message comes from the future's done callback, which runs after result() wakes
    wait(lambda: "Moving obstacle added" in studio.messages[-1])


def test_a_path_through_a_wall_is_refused(studio: Studio, wait: Any) -> None:
    studio.clear_obstacles().result(5)
    studio.panels.click_mode.value = "obstacle"
    sc = studio.scenario
    g = sc.map.grid
    occ = g.data >= 65
    # a straight line across the whole map crosses the U's walls
    y = float(sc.start.y)
    x0, x1 = g.origin[0] + 0.3, g.origin[0] + g.geometry.size_m[0] - 0.3
    assert occ.any()
    fut = drag(studio, [(x0 + (x1 - x0) * i / 20, y) for i in range(21)])
    msg = fut.result(10)
    assert "crosses a wall" in msg
    wait(lambda: "Obstacle not added" in studio.messages[-1])
    assert len(studio.runner.latest().obstacles_r) == 0
    assert studio.panels.click_mode.value == "obstacle"  # chosen in the dropdown: it stays
    studio.panels.click_mode.value = "goal"

"""Moving obstacles drawn by click-drag (issue 13: 8), without a browser: the drag's points
become waypoints, a path through a wall is refused, the click mode returns, and the drag is
only bound to the map in obstacle mode."""

from __future__ import annotations

import asyncio
import inspect
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from studio.app import Studio
from studio.obstacle_drag import on_ground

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
    asyncio.run(
        d._on_drag(SimpleNamespace(phase="start", start_position=(*points[0], 0.0), client=None))
    )
    for p in points[1:-1]:
        asyncio.run(
            d._on_drag(SimpleNamespace(phase="update", end_position=(*p, 0.0), client=None))
        )
    asyncio.run(
        d._on_drag(SimpleNamespace(phase="end", end_position=(*points[-1], 0.0), client=None))
    )
    return d.last


def test_the_drag_callback_runs_in_order(studio: Studio) -> None:
    """viser awaits an async drag callback on its event loop in the order the browser sent
    the phases; a plain function would go to its thread pool, where an ``end`` can run before
    its ``start`` (a drag lost under load, as CI saw)."""
    d = studio._obstacle_drag
    assert d is not None
    assert inspect.iscoroutinefunction(d._on_drag)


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


def _tilted(ground: tuple[float, float], camera: tuple[float, float, float], z: float) -> Any:
    """A drag event whose pointer is over ``ground`` (on the map plane z = 0) seen from
    ``camera``: viser's ``end_position`` is that ray's point at height ``z`` (its drag plane
    faces the camera and goes through the grab point, not along the map)."""
    c = np.asarray(camera)
    g = np.array([*ground, 0.0])
    end = c + (z - c[2]) / (g[2] - c[2]) * (g - c)
    client = SimpleNamespace(camera=SimpleNamespace(position=camera))
    return SimpleNamespace(
        phase="update", start_position=(0.0, 0.0, 0.0), end_position=tuple(end), client=client
    )


def test_a_tilted_camera_draws_where_the_pointer_is_on_the_map() -> None:
    for cam in [(1.0, -6.0, 4.0), (-3.0, 2.0, 1.5), (0.5, 0.5, 20.0)]:
        for z in (0.3, -0.4, 1.2):
            got = on_ground(_tilted((2.0, 1.5), cam, z))
            assert got == pytest.approx((2.0, 1.5), abs=1e-9)
    # the camera-aligned plane of a top-down camera is the map's: end_position as it is
    flat = _tilted((2.0, 1.5), (2.0, 1.5, 10.0), 0.0)
    assert on_ground(flat) == pytest.approx((2.0, 1.5))
    # a pointer at or above the horizon meets the map behind the camera: no point
    up = SimpleNamespace(
        start_position=(0.0, 0.0, 0.0),
        end_position=(5.0, 0.0, 3.0),
        client=SimpleNamespace(camera=SimpleNamespace(position=(0.0, 0.0, 2.0))),
    )
    assert on_ground(up) is None
    # a client whose camera viser does not know yet (its read asserts): the pointer as given
    unknown = SimpleNamespace(
        start_position=(0.0, 0.0, 0.0), end_position=(5.0, 1.0, 0.3), client=_NoCamera()
    )
    assert on_ground(unknown) == (5.0, 1.0)


class _NoCamera:
    @property
    def camera(self) -> Any:
        raise AssertionError  # viser's CameraHandle.position before the first camera message


def test_a_drag_under_a_tilted_camera_gives_the_map_points(studio: Studio) -> None:
    studio.clear_obstacles().result(5)
    studio.panels.click_mode.value = "obstacle"
    d = studio._obstacle_drag
    assert d is not None
    cam = (2.5, -4.0, 3.0)
    pts = [(2.0 + 0.1 * i, 1.0) for i in range(11)]
    asyncio.run(
        d._on_drag(SimpleNamespace(phase="start", start_position=(*pts[0], 0.0), client=None))
    )
    for i, p in enumerate(pts[1:]):
        ev = _tilted(p, cam, 0.5)
        ev.phase = "end" if i == len(pts) - 2 else "update"
        ev.start_position = (*pts[0], 0.0)
        asyncio.run(d._on_drag(ev))
    assert d.last is not None and d.last.result(10) == ""
    wps = studio.runner.call(lambda s: s.obstacles.specs[0].waypoints).result(5)
    assert wps[0] == pytest.approx((2.0, 1.0)) and wps[-1] == pytest.approx((3.0, 1.0))
    assert all(abs(y - 1.0) < 1e-9 for _, y in wps)
    studio.panels.click_mode.value = "goal"
    studio.clear_obstacles().result(5)

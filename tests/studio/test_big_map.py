"""Big maps (issue 13: 9) without a browser: the overview keeps one-cell walls and the
costmap's priorities, a 2000 x 2000 map is sent as a 1000 x 1000 overview, and a client that
zooms in gets a full-resolution patch (moved when the view leaves it, hidden when zoomed out).
The browser test and ``python -m studio.bench --size 2000`` measure the first picture."""

from __future__ import annotations

import math
from collections.abc import Iterator
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from planner.world.maps import save_map
from studio import big_map as BM
from studio.app import Studio
from studio.bench import square_map


def test_overview_keeps_thin_walls_and_cost_priorities() -> None:
    data = np.zeros((10, 10), np.int8)
    data[:, 3] = 100  # a one-cell wall
    data[0:2, 8:10] = -1  # an unknown block
    data[8, 8] = -1  # one unknown cell among free ones
    r = BM.reduce_occupancy(data, 2)
    assert r.shape == (5, 5)
    assert (r[:, 1] == 100).all()  # the wall survives
    assert r[0, 4] == -1 and r[4, 4] == 0  # all unknown stays unknown; mostly free is free
    cost = np.zeros((4, 4), np.uint8)
    cost[0, 0], cost[0, 1], cost[1, 0] = 255, 254, 0
    cost[2:4, 2:4] = 255
    cost[2, 0] = 253
    c = BM.reduce_cost(cost, 2)
    assert c[0, 0] == 254 and c[1, 1] == 255 and c[1, 0] == 253
    assert BM.overview_factor(2000, 2000) == 2 and BM.overview_factor(800, 640) == 1


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Studio]:
    ypath, _ = save_map(square_map(2000), tmp_path_factory.mktemp("big") / "big.yaml")
    st = Studio(ypath, port=0)
    st.start()
    st.pause().result(30)
    # no planning time limit: these tests are about what is planned and sent, and the 2 s
    # default was hit by the exact drop on a CI machine busy with other jobs
    fut = st.set_param("astar_global.max_planning_time", 0.0)
    assert fut is not None
    fut.result(60)
    yield st
    st.stop()


def fake_client(st: Studio) -> Any:
    server = st._core.server
    return SimpleNamespace(client_id=12345, scene=server.scene, atomic=server.atomic)


def test_a_2000_map_is_sent_as_an_overview_with_a_detail_patch_when_zoomed(
    studio: Studio,
) -> None:
    scene = studio.scene
    assert scene.map_image.image.shape == (1000, 1000, 3)
    assert scene.map_image.render_width == pytest.approx(100.0)  # still the map's 100 m
    detail = studio._detail
    client = fake_client(studio)
    fov = math.radians(45.0)
    # the fitted view (~130 m up): no patch
    assert detail.update(client, (50.0, 50.0, 130.0), (50.0, 50.0, 0.0), fov) is None
    # zoomed in over (20, 30): a full-resolution patch around it
    p = detail.update(client, (20.0, 30.0, 8.0), (20.0, 30.0, 0.0), fov)
    assert p is not None and (p.ix1 - p.ix0, p.iy1 - p.iy0) == (BM.DETAIL_CELLS,) * 2
    handle = detail._handles[12345]
    assert handle.visible and handle.image.shape == (BM.DETAIL_CELLS, BM.DETAIL_CELLS, 3)
    cx, cy, wm, _ = p.centre_m(studio.scenario.map.grid.geometry)
    assert abs(cx - 20.0) < 0.1 and abs(cy - 30.0) < 0.1 and wm == pytest.approx(38.4)
    grid = studio.scenario.map.grid
    want = BM.occupancy_rgb(grid.data[p.iy0 : p.iy1, p.ix0 : p.ix1])
    assert (handle.image == want).all()  # cell for cell, not the overview
    sent = detail.sent
    # a small pan stays inside: nothing sent; a far one moves the patch
    assert detail.update(client, (21.0, 30.0, 8.0), (21.0, 30.0, 0.0), fov) == p
    assert detail.sent == sent
    p2 = detail.update(client, (70.0, 60.0, 8.0), (70.0, 60.0, 0.0), fov)
    assert p2 is not None and p2 != p and detail.sent == sent + 1
    # zoomed out again: hidden
    assert detail.update(client, (50.0, 50.0, 130.0), (50.0, 50.0, 0.0), fov) is None
    assert not handle.visible
    detail.forget()


def _free_near(studio: Studio, x: float, y: float) -> tuple[float, float]:
    free = studio.runner.call(lambda s: s.planner.is_traversable).result(60)
    for r in np.linspace(0.0, 4.0, 41):
        for a in np.linspace(0.0, 2 * math.pi, 24, endpoint=False):
            p = (x + r * math.cos(a), y + r * math.sin(a))
            if bool(free(np.array(p))):
                return p
    raise AssertionError("no free cell")


def test_a_whole_map_goal_drag_is_previewed_and_the_drop_plans_exactly(studio: Studio) -> None:
    """A drag update across the 2000 x 2000 map used to exhaust the fixed preview budget (80k
    expansions at weight 1.5, then 60k at 3): now a far goal goes to the greedier try at once,
    with a budget that grows with the map, and the drop plans with the real weight."""
    from studio import goals as G

    snap = studio.runner.latest()
    far = _free_near(studio, 96.0, 96.0)
    d_cells = math.hypot(far[0] - snap.pose.x, far[1] - snap.pose.y) / 0.05
    stages = G.preview_stages(weight=1.1, max_expansions=0, cells=4_000_000, distance_cells=d_cells)
    assert stages[0][0] == G.PREVIEW_FALLBACK_WEIGHT and stages[-1][1] == 250_000
    res = studio.request_goal(far, final=False).result(120)
    assert res.ok, res.message
    assert res.approximate and res.weight == pytest.approx(G.PREVIEW_FALLBACK_WEIGHT)
    assert res.path is not None and np.hypot(*(res.path[-1] - np.array(far))) < 0.3
    # what the page draws is that preview
    drawn = studio.scene.path.points
    assert np.hypot(*(drawn[-1, 1, :2] - np.array(far))) < 0.3
    final = studio.request_goal(far, final=True).result(120)
    assert final.ok and not final.approximate
    assert final.weight == pytest.approx(studio.runner.params.global_planner.weight)


def test_map_edit_strokes_send_only_the_tiles_they_touch(studio: Studio) -> None:
    """Painting on the 2000 x 2000 map re-encodes only the 256-cell tiles the stroke touches;
    the map layer is not re-sent; undo hides the tiles again."""
    from studio.edit_overlay import TILE

    ed = studio.map_editor
    scene = studio.scene
    layer = scene.map_image.image
    free = studio.runner.call(lambda s: s.planner.is_traversable).result(60)
    x0, y0 = _free_near(studio, 30.0, 40.0)
    pts = [(x0 + 0.05 * k, y0) for k in range(24)]  # 1.15 m, one message
    assert bool(free(np.array(pts[0])))
    ed.paint(pts)
    assert ed.overlay is not None
    shown = ed.overlay.shown_tiles()
    assert 1 <= len(shown) <= 4 and ed.overlay.sent == len(shown)
    g = studio.scenario.map.grid.geometry
    ix = int((x0 + 0.5 - g.origin_x) / g.resolution)
    iy = int((y0 - g.origin_y) / g.resolution)
    assert (iy // TILE, ix // TILE) in shown
    assert ed.data is not None and ed.data[iy, ix] == 100
    assert scene.map_image.image is layer  # the 2000 x 2000 layer was not rebuilt
    assert ed.undo()
    assert ed.overlay.shown_tiles() == []

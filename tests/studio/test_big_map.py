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

"""The studio with a world that is not the robot's map: the world's extra obstacles and the
obstacle layer drawn in their own colours, and clicks that add unmapped boxes and discs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from studio import layers as L
from studio.app import Studio

SCENARIOS = Path(__file__).resolve().parents[2] / "maps" / "scenarios"


@pytest.fixture(scope="module")
def studio() -> Any:
    st = Studio(SCENARIOS / "unmapped_box.yaml", port=0)
    st.start()
    yield st
    st.stop()


def test_mask_overlay_colours() -> None:
    m = np.zeros((3, 4), bool)
    m[1, 2] = True
    img = L.mask_rgba(m, L.WORLD_EXTRA_RGB, 0.5)
    assert img.shape == (3, 4, 4) and tuple(img[1, 2]) == (*L.WORLD_EXTRA_RGB, 128)
    assert img[0, 0, 3] == 0
    assert any(label.startswith("world only") for label, _, _ in L.LEGEND)


def test_world_extras_and_the_obstacle_layer_are_drawn(studio: Studio, wait: Any) -> None:
    scene = studio.scene
    wait(lambda: scene.world_extra_image.visible, timeout=20)  # the unmapped box
    studio.play().result(5)
    # the laser sees the box (about 8 m ahead at the start): marks appear in the layer image
    wait(lambda: studio.runner.latest().t > 1.0, timeout=30)
    wait(lambda: scene.observed_image.visible, timeout=30)


def test_clicks_add_unmapped_boxes_and_discs(studio: Studio, wait: Any) -> None:
    panels = studio.panels
    n0 = studio.runner.call(lambda s: len(s.unmapped)).result(5)
    v0 = studio.runner.latest().world_version
    panels.click_mode.value = "unmapped box"
    studio.handle_click((5.0, 1.6)).result(5)
    panels.click_mode.value = "unmapped disc"
    studio.handle_click((6.0, 0.8)).result(5)
    shapes = studio.runner.call(lambda s: [o.shape for o in s.unmapped]).result(5)
    assert len(shapes) == n0 + 2 and shapes[-2:] == ["box", "disc"]
    wait(lambda: studio.runner.latest().world_version >= v0 + 2)
    # the robot's map does not know them; the world does
    known, world = studio.runner.call(
        lambda s: (s.known.at((5.0, 1.6), 0.3), s.static.at((5.0, 1.6), 0.3))
    ).result(5)
    assert known > 0.1 and world == 0.0
    # one sticking out of the world is refused with a message, nothing added
    n = len(studio.messages)
    studio.handle_click((19.9, 1.2)).result(5)
    wait(lambda: len(studio.messages) > n)
    assert "stick out" in studio.messages[-1]
    panels.click_mode.value = "goal"
    studio.clear_obstacles().result(5)
    assert studio.runner.call(lambda s: len(s.unmapped)).result(5) == 0

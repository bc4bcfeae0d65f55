"""What a new page's first frame gets (issue 13: 9), headless: the nodes that start empty are
hidden until they have content, and the studio's server configures no environment map."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from viser import _messages  # internal (viser 1.1): the persistent message types

from studio.app import Studio
from studio.scene import show_if


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(port=0, real_time_factor=4.0)
    st.start()
    st.reset().result(60)
    yield st
    st.stop()


class _Handle:
    visible = True


def test_show_if_needs_both_the_wish_and_content() -> None:
    h = _Handle()
    assert show_if(h, True, 3) and h.visible
    assert not show_if(h, True, 0) and not h.visible
    assert not show_if(h, False, 3) and not h.visible


def test_empty_nodes_are_hidden_until_they_have_content(studio: Studio, wait: Any) -> None:
    sc = studio.scene
    assert sc is not None
    # frames drawn after the fixture's reset (which plans on the simulation thread)
    f0 = studio.stats.frames
    wait(lambda: studio.stats.frames > f0 + 2, timeout=30)
    empty = {
        "trajectory": sc.trajectory,
        "laser hits": sc.laser_hits,
        "forces": sc.forces,
        "trail": sc.safety.trail,
        "tracks": sc.safety.tracks,
    }
    for what, h in empty.items():
        assert h.visible is False, what
    # reset plans and shows the path
    wait(lambda: sc.path.visible and sc.path.points.shape[0] > 0, timeout=30)
    wait(lambda: sc.lookahead.visible, timeout=30)
    studio.play().result(30)
    for what in ("trajectory", "laser hits", "forces", "trail"):
        wait(lambda what=what: empty[what].visible, timeout=60)
    studio.pause().result(30)
    assert sc.trajectory.points.shape[0] > 0 and sc.laser_hits.points.shape[0] > 0
    f = np.asarray(sc.forces.points)
    assert np.any(f[:, 0] != f[:, 1])
    assert sc.safety.tracks.visible is False  # no moving obstacle tracked
    # the View toggle still wins over content
    studio.panels.toggles["trajectory"].value = False
    wait(lambda: sc.trajectory.visible is False, timeout=30)
    studio.panels.toggles["trajectory"].value = True
    wait(lambda: sc.trajectory.visible, timeout=30)


def test_no_environment_map_is_sent(studio: Studio) -> None:
    server = studio._core.server
    assert server is not None
    buf = server._websock_server._broadcast_buffer  # internal (viser 1.1)
    env = [
        m for m in buf.message_from_id.values() if isinstance(m, _messages.EnvironmentMapMessage)
    ]
    assert env and env[-1].hdri_data is None

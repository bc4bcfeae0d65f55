"""The safety layer (issue 12): trail, tracks and speed label, and the new sliders."""

from __future__ import annotations

import math

import numpy as np
import pytest

from studio.app import Studio
from studio.safety_layer import speed_text, track_arrows, track_segments, trail_segments


def test_trail_is_centre_line_plus_footprint_outlines() -> None:
    trail = np.stack([np.linspace(0, 1, 11), np.zeros(11), np.zeros(11)], 1)
    square = np.array([[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.1]])
    seg = trail_segments(trail, square)
    assert seg.shape == (10 + 4 * 4, 2, 3)
    # the last outline sits around the trail's end
    last = seg[-4:, :, :2].reshape(-1, 2)
    np.testing.assert_allclose(last.mean(axis=0), [1.0, 0.0], atol=1e-6)
    assert trail_segments(None, square).shape == (0, 2, 3)


def test_tracks_and_velocity_arrows() -> None:
    tracked = np.array([[1.0, 2.0, 0.5, -0.5, 0.2]])
    arrows = track_arrows(tracked)
    np.testing.assert_allclose(arrows[0, :, :2], [[1.0, 2.0], [1.5, 1.5]])
    circle = track_segments(tracked)[:, :, :2].reshape(-1, 2)
    np.testing.assert_allclose(np.hypot(*(circle - [1.0, 2.0]).T), 0.2, atol=1e-6)
    assert track_arrows(np.zeros((0, 5))).shape == (0, 2, 3)


def test_speed_text() -> None:
    assert speed_text(0.4, 0.5) == "v 0.40 / 0.50 m/s"
    assert speed_text(0.0, math.inf) == "v 0.00 / - m/s"


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory) -> Studio:
    st = Studio(port=0, export_dir=tmp_path_factory.mktemp("exports"))
    st.start()
    yield st
    st.stop()


def test_the_studio_draws_the_trail_and_the_speed_limit(studio: Studio, wait) -> None:
    studio.play().result(5)
    wait(lambda: studio.runner.latest().predicted is not None, timeout=20)
    wait(lambda: studio.scene.safety.trail.points.shape[0] > 10, timeout=20)
    wait(lambda: "m/s" in studio.scene.safety.label.text)
    for name in (
        "apf_local.use_collision_detection",
        "apf_local.max_allowed_time_to_collision_up_to_carrot",
        "apf_local.cost_scaling_dist",
        "apf_local.use_obstacle_tracking",
    ):
        assert name in studio.panels.params

"""Video frames and encoders without a browser."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

from planner.sim.scenario import load_scenario
from studio.video import FrameRenderer, VideoError, frame_indices, render_video
from tests.studio.conftest import MAPS


@pytest.fixture(scope="module")
def run():
    sc = load_scenario(MAPS / "scenarios" / "corridor.yaml")
    sim = sc.make_simulator()
    snaps = []
    for _ in range(30):
        sim.step()
        snaps.append(sim.snapshot)
    return sc, sim, snaps


def test_frame_indices_follow_simulated_time() -> None:
    t = np.arange(0, 10.0001, 0.05)
    idx = frame_indices(t, 20, 1000)
    assert len(idx) == 201 and idx[0] == 0 and idx[-1] == len(t) - 1
    assert len(frame_indices(t, 20, 50)) == 50  # a long run: thinned, plays faster
    assert len(frame_indices([], 20, 50)) == 0


def test_frames_are_even_and_show_the_robot(run) -> None:
    sc, sim, snaps = run
    r = FrameRenderer(sc.map.grid, sim.costmap.cost)
    f = r.render(snaps[-1], 0.2, 0.2)
    assert f.shape == (r.h, r.w, 3) and r.w % 2 == 0 and r.h % 2 == 0
    u, v = r.px(snaps[-1].pose.x, snaps[-1].pose.y)
    assert tuple(f[int(v), int(u)]) != tuple(f[0, 0])


def test_gif_and_mp4(run) -> None:
    sc, _sim, snaps = run
    seen: list[float] = []
    gif = render_video(
        snaps, sc.map.grid, fmt="GIF", robot_radius=0.2, goal_tolerance=0.2, on_progress=seen.append
    )
    assert Image.open(io.BytesIO(gif)).n_frames >= 10 and seen[-1] == 1.0
    mp4 = render_video(snaps, sc.map.grid, fmt="MP4", robot_radius=0.2, goal_tolerance=0.2)
    assert mp4[4:8] == b"ftyp"


def test_bad_requests_are_video_errors(run) -> None:
    sc, _sim, snaps = run
    with pytest.raises(VideoError, match="fewer than 2"):
        render_video(snaps[:1], sc.map.grid, robot_radius=0.2, goal_tolerance=0.2)
    with pytest.raises(VideoError, match="unknown video format"):
        render_video(snaps, sc.map.grid, fmt="AVI", robot_radius=0.2, goal_tolerance=0.2)
    with pytest.raises(VideoError, match="cancelled"):
        render_video(
            snaps, sc.map.grid, robot_radius=0.2, goal_tolerance=0.2, cancelled=lambda: True
        )

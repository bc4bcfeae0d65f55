"""The render loop fetches the live costmap once per (map, costmap version), also while a
replayed frame is drawn whose snapshot carries another version (a bag's: -1)."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator
from typing import Any

import pytest

from studio import render
from studio.app import Studio
from studio.replay import ReplayFrame


@pytest.fixture()
def studio() -> Iterator[Studio]:
    st = Studio(port=0, real_time_factor=1.0)
    st.start()
    st.pause().result(30)
    yield st
    st.stop()


def test_a_replayed_frame_does_not_refetch_the_live_costmap(
    studio: Studio, wait: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    sc, runner = studio.scene, studio.runner
    assert sc is not None and runner is not None
    live_key = (studio._core.generation, runner.latest().costmap_version)
    wait(lambda: sc.costmap_key() == live_key, timeout=30)
    fetches: list[int] = []
    real = render.world_overlays

    def counting(s: Any) -> Any:
        fetches.append(1)
        return real(s)

    monkeypatch.setattr(render, "world_overlays", counting)
    # a replayed frame as a bag gives it: the snapshot knows no costmap version
    snap = dataclasses.replace(runner.latest(), costmap_version=-1)
    n = [0]

    def frame(view: Any) -> ReplayFrame:
        n[0] += 1
        return ReplayFrame(snap, ("bag", n[0]), view)  # a new key: drawn every frame

    studio._core.replay_frame = frame
    frames0 = studio.stats.frames
    wait(lambda: studio.stats.frames - frames0 >= 20, timeout=60)
    time.sleep(0.2)
    # it was 1 fetch per frame; now none (the live costmap is already there)
    assert len(fetches) <= 1, f"{len(fetches)} costmap fetches in 20 frames"
    assert sc.costmap_key() == live_key

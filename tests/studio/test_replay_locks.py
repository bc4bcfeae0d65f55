"""The Replay tab against the render loop: opening a bag, seeking into it (its map is shown)
and going back to live (the live map again) from a callback thread while the render loop
draws frames never deadlocks. The render loop holds ``core.frame_lock`` for a whole frame and
then asks the replay for its frame (the replay's lock); a map switch took them the other way
round and hung a CI run."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from planner.bag.record import record_run
from planner.sim.scenario import load_scenario
from studio.app import Studio

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow  # ~20 s: 300 map switches


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(REPO / "maps" / "scenarios" / "corridor.yaml", port=0, real_time_factor=20.0)
    st.start()
    yield st
    st.stop()


def test_bag_map_switches_race_the_render_loop_without_deadlock(
    studio: Studio, tmp_path: Path, wait
) -> None:
    bag = tmp_path / "other_map.bag"
    record_run(
        load_scenario(REPO / "maps" / "scenarios" / "u_trap.yaml").make_simulator(),
        bag,
        storage="ros1",
        max_steps=60,
    )
    rp = studio.replay
    assert rp.open_bag(bag.name, bag.read_bytes())
    live = studio.scenario.map.grid
    errors: list[BaseException] = []

    def churn() -> None:
        try:
            for i in range(150):
                rp.seek(0.05 * (i % 20))  # the bag's map
                rp.back_to_live()  # the live map
        except BaseException as exc:  # noqa: BLE001  (reported by the test thread)
            errors.append(exc)

    th = threading.Thread(target=churn, daemon=True)
    th.start()
    th.join(120.0)
    assert not th.is_alive(), "the map switches deadlocked against the render loop"
    assert not errors, errors
    # the render loop still draws, on the live map
    n = studio.stats.frames
    wait(lambda: studio.stats.frames > n + 2, 30.0)
    assert studio.scene is not None and studio.scene.grid is live

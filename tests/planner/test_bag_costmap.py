"""Optional ``/global_costmap`` in recorded bags (issue 13: 2): nav_msgs/OccupancyGrid with
costmap_2d's cost -> occupancy values, latched, only when asked for (``--bag-costmap``); our
``bag analyze`` reports it and ``bag replay`` (planner.bag.playback) reads it back."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planner.bag.analysis import analyze_bag
from planner.bag.playback import read_playback
from planner.bag.record import record_run
from planner.bag.report import format_report
from planner.cli.main import main
from planner.sim.scenario import load_scenario
from planner.world.cost_translation import costmap_to_occupancy, occupancy_to_costmap

pytest.importorskip("rosbags")
REPO = Path(__file__).resolve().parents[2]
SCENARIO = REPO / "maps" / "scenarios" / "u_trap.yaml"


def _read(path: Path) -> tuple[dict[str, Any], list[tuple[str, int, Any]]]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        conns = {c.topic: c for c in r.connections}
        msgs = [(c.topic, ns, r.deserialize(raw, c.msgtype)) for c, ns, raw in r.messages()]
    return conns, msgs


@pytest.mark.parametrize("name", ["run.bag", "run_mcap"])
def test_global_costmap_is_recorded_latched_and_read_back(tmp_path: Path, name: str) -> None:
    sim = load_scenario(SCENARIO).make_simulator()
    out = tmp_path / name
    record_run(sim, out, max_steps=30, global_costmap=True)
    conns, msgs = _read(out)
    c = conns["/global_costmap"]
    assert c.msgtype == "nav_msgs/msg/OccupancyGrid"
    if name.endswith(".bag"):
        assert c.ext.latching == 1
    else:
        assert "transient_local" in str(c.ext.offered_qos_profiles).lower()
    cm = [m for t, _, m in msgs if t == "/global_costmap"]
    assert len(cm) == 1  # a static costmap: written once, at the start
    m = cm[0]
    cost = sim.costmap.cost
    assert (m.info.height, m.info.width) == cost.shape and m.header.frame_id == "map"
    assert np.array_equal(np.asarray(m.data).reshape(cost.shape), costmap_to_occupancy(cost))
    # bag analyze reports it
    a = analyze_bag(out)
    assert a.costmap_data is not None and a.costmap_updates == 1
    lethal = int(np.count_nonzero(cost == 254))
    assert lethal > 0 and a.to_dict()["global_costmap"]["lethal_cells"] == lethal
    assert f"{cost.shape[1]} x {cost.shape[0]} cells, 1 message(s), {lethal} lethal" in (
        format_report(a)
    )
    # bag replay reads it: lethal, inscribed, free and unknown come back exactly
    pb = read_playback(out)
    assert pb.costmap is not None and pb.grid is not None
    back = occupancy_to_costmap(pb.costmap.data)
    for v in (0, 253, 254, 255):
        assert np.array_equal(back == v, cost == v)


def test_without_the_flag_there_is_no_costmap_topic(tmp_path: Path) -> None:
    sim = load_scenario(SCENARIO).make_simulator()
    record_run(sim, tmp_path / "plain.bag", max_steps=5)
    conns, _ = _read(tmp_path / "plain.bag")
    assert "/global_costmap" not in conns and "/map" in conns
    assert analyze_bag(tmp_path / "plain.bag").to_dict()["global_costmap"] is None


def test_cli_run_bag_costmap_then_bag_analyze(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cli.bag"
    rc = main(
        [
            *("run", str(SCENARIO), "--bag", str(out), "--bag-costmap"),
            *("--set", "simulation.time_limit=2", "--set", "simulation.time_limit_factor=0"),
        ]
    )
    assert rc in (0, 1), capsys.readouterr()  # 1: the short run timed out (still recorded)
    capsys.readouterr()
    assert main(["bag", "analyze", str(out), "--no-png"]) == 0
    text = capsys.readouterr().out
    assert "global costmap" in text and "/global_costmap 1" in text


def test_a_costmap_on_other_cells_than_the_map_is_not_drawn(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A bag whose /global_costmap has the map's size but another origin (a real robot's
    costmap can) is not laid over /map's cells: replay drops it and says why."""
    from types import SimpleNamespace

    from planner.bag.record import BagRecorder
    from planner.world.grid import GridGeometry

    original = BagRecorder._costmap_msg

    def shifted(self: BagRecorder, ns: int, costmap: object) -> object:
        g = costmap.geometry  # type: ignore[attr-defined]
        moved = GridGeometry(g.width, g.height, g.resolution, g.origin_x + 1.0, g.origin_y)
        return original(self, ns, SimpleNamespace(geometry=moved, cost=costmap.cost))  # type: ignore[attr-defined, arg-type]

    monkeypatch.setattr(BagRecorder, "_costmap_msg", shifted)
    sim = load_scenario(SCENARIO).make_simulator()
    out = tmp_path / "shifted.bag"
    record_run(sim, out, max_steps=5, global_costmap=True)
    pb = read_playback(out)
    assert pb.grid is not None and pb.costmap is None
    assert any("not on /map's cells" in n for n in pb.notes), pb.notes
    monkeypatch.setattr(BagRecorder, "_costmap_msg", original)
    record_run(
        load_scenario(SCENARIO).make_simulator(),
        tmp_path / "same.bag",
        max_steps=5,
        global_costmap=True,
    )
    assert read_playback(tmp_path / "same.bag").costmap is not None

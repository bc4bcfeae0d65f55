"""The studio's session features without a browser (issue 13: 1, 2 and the status / reset /
click-mode defects): switching keeps or drops the tuned parameters, the session zip exports
and opens again, Reset pauses at t = 0 on the scenario's goal with a path, the status text
is honest, Add obstacle returns the click mode."""

from __future__ import annotations

import dataclasses
import io
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from planner.sim.session import read_session
from planner.sim.simulator import Event
from studio.app import Studio
from studio.panel_text import md, status_markdown
from studio.session_panel import KEEP_TUNED, USE_SCENARIO

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Studio]:
    st = Studio(
        ROOT / "maps/scenarios/house.yaml",
        port=0,
        real_time_factor=5.0,
        export_dir=tmp_path_factory.mktemp("exports"),
    )
    st.start()
    st.pause().result(5)
    yield st
    st.stop()


def _gain(st: Studio) -> float:
    return float(st.runner.params.local_planner.att_gain)


def test_switch_keeps_tuned_parameters_or_takes_the_scenarios(studio: Studio, wait: Any) -> None:
    panels = studio.panels
    studio.set_param("apf_local.att_gain", 2.7).result(10)
    panels.scenario.value = "scenario: u_trap"
    wait(lambda: studio.scenario.name == "u_trap")
    assert _gain(studio) == 2.7
    # the scenario's own simulation settings apply
    assert (
        studio.runner.params.simulation.time_limit
        == studio._sessions.own_params.simulation.time_limit
    )
    own = studio._sessions.own_params.local_planner.att_gain
    panels.session.use_own.value = True
    wait(lambda: _gain(studio) == own)
    studio.set_param("apf_local.att_gain", 2.9).result(10)
    panels.session.on_switch.value = USE_SCENARIO
    panels.scenario.value = "scenario: house"
    wait(lambda: studio.scenario.name == "house")
    assert _gain(studio) == studio._sessions.own_params.local_planner.att_gain != 2.9
    panels.session.on_switch.value = KEEP_TUNED
    assert studio._sessions.keep_params


def test_session_export_and_upload(studio: Studio, wait: Any) -> None:
    studio.panels.scenario.value = "scenario: u_trap"
    wait(lambda: studio.scenario.name == "u_trap")
    studio.set_param("apf_local.rep_gain", 9.5).result(10)
    out = studio.export_session()
    assert out is not None
    name, data = out
    assert name == "u_trap_session.zip"
    assert "scenario.yaml" in zipfile.ZipFile(io.BytesIO(data)).namelist()
    assert read_session(data, source=name).params.local_planner.rep_gain == 9.5
    studio.panels.scenario.value = "scenario: house"
    wait(lambda: studio.scenario.name == "house")
    studio.set_param("apf_local.rep_gain", 4.0).result(10)
    assert studio.upload_map(name, data)
    assert studio.scenario.name == "u_trap"
    assert studio.current_entry_label() == "session: u_trap_session"
    wait(lambda: studio.runner.params.local_planner.rep_gain == 9.5)
    # the session stays in the dropdown; exporting the opened session works (map from memory)
    assert "session: u_trap_session" in studio.entry_labels()
    again = studio.export_session()
    assert again is not None and read_session(again[1], source="x.zip").goal == studio.scenario.goal
    # a scenario YAML alone says what to do; a broken session names the problem
    assert not studio.upload_map("house.yaml", (ROOT / "maps/scenarios/house.yaml").read_bytes())
    assert "upload a session zip instead" in studio.messages[-1]
    bad = io.BytesIO()
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr("scenario.yaml", "map: missing.yaml\nstart: [0, 0]\ngoal: [1, 1]\n")
    assert not studio.upload_map("bad_session.zip", bad.getvalue())
    assert "Session not opened" in studio.messages[-1] and "missing.yaml" in studio.messages[-1]
    assert studio.scenario.name == "u_trap"


def test_reset_pauses_at_t0_on_the_scenarios_goal_with_a_path(studio: Studio, wait: Any) -> None:
    studio.play().result(5)
    wait(lambda: studio.runner.latest().t > 0.5)
    g0 = studio.scenario.goal
    studio.request_goal((g0[0] - 1.0, g0[1])).result(10)
    studio.panels.reset.value = True
    wait(lambda: studio.runner.paused and studio.runner.latest().t == 0.0)
    snap = studio.runner.latest()
    assert snap.goal == (g0[0], g0[1])
    assert len(snap.path) > 1 and snap.status == "running"
    assert snap.replans == 0


def test_add_obstacle_returns_the_click_mode(studio: Studio, wait: Any) -> None:
    panels = studio.panels
    panels.click_mode.value = "start"
    panels.add_obstacle.value = True
    assert panels.click_mode.value == "obstacle"
    n0 = len(studio.runner.latest().obstacles_r)
    s = studio.scenario.start
    studio.handle_click((s.x + 0.6, s.y)).result(5)
    assert panels.click_mode.value == "start"
    studio.step().result(5)
    wait(lambda: len(studio.runner.latest().obstacles_r) == n0 + 1)
    # chosen in the dropdown, obstacle mode stays
    panels.click_mode.value = "obstacle"
    studio.handle_click((s.x + 0.6, s.y + 0.3)).result(5)
    assert panels.click_mode.value == "obstacle"
    panels.click_mode.value = "goal"
    studio.clear_obstacles().result(5)


def test_status_text_is_honest(studio: Studio) -> None:
    snap = studio.runner.latest()
    text = status_markdown(
        snap, paused=True, rtf=10.0, steps_per_second=0.0, scenario="s", messages=[]
    )
    assert "steps/s" not in text and "(10x)" in text  # no fake "0 steps/s"
    assert "clock " in text and " s of " in text
    assert "robot surface" in text
    assert md("A* path") == "A\\* path"
    events = tuple(Event(0.1 * i, "goal_changed", "", "goal (1.00, 2.00)") for i in range(49))
    text = status_markdown(
        dataclasses.replace(snap, events=events),
        paused=False,
        rtf=1.0,
        steps_per_second=20.0,
        scenario="s",
        messages=[],
    )
    assert text.count("goal\\_changed") == 1 and "(x49)" in text


def _first_odom_ns(path: Path) -> int:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        return min(ts for conn, ts, _raw in r.messages() if conn.topic == "/odom")


@pytest.mark.parametrize("from_start", [True, False])
def test_recording_starts_at_the_runs_start_by_default(
    studio: Studio, wait: Any, from_start: bool
) -> None:
    from planner.bag.writer import EPOCH_NS

    studio.clear_obstacles().result(5)
    studio.play().result(5)
    wait(lambda: studio.runner.latest().t > 1.0)
    studio.panels.record_from_start.value = from_start
    try:
        studio.start_recording("mcap").result(10)
        wait(lambda: studio._recording is not None and studio._recording.steps >= 5)
        out = studio.stop_recording().result(20)
    finally:
        studio.panels.record_from_start.value = True
        studio.pause().result(5)
    assert out is not None and out.path is not None
    first = _first_odom_ns(out.path) - EPOCH_NS
    if from_start:
        assert first == 0  # t = 0: the whole run
    else:
        assert first > 0.9e9


def test_tune_sweeps_an_opened_session(studio: Studio, wait: Any) -> None:
    """A session's map lives in memory: the Tune tab's sweep runs it from a session zip."""
    if not studio.current_entry_label().startswith("session: "):
        studio.panels.scenario.value = "scenario: u_trap"
        wait(lambda: studio.scenario.name == "u_trap")
        out = studio.export_session()
        assert out is not None and studio.upload_map(*out)
    studio.sweep_workers = 1
    job = studio.start_sweep(["apf_local.att_gain"], 0.2, 1)
    assert job is not None and job.finished.wait(120), "sweep did not finish"
    assert job.error is None, job.error
    assert job.result is not None and len(job.result.rows) == 3
    assert str(job.result.sweep.scenarios[0]).endswith("_session.zip")
    # the YAML export of an opened session says that only the session zip holds the map
    assert studio.export_scenario() is not None
    assert any("Session (zip) keeps the map" in m for m in list(studio.messages)[-3:])


def test_autotune_runs_an_opened_session_from_its_zip(studio: Studio, wait: Any) -> None:
    """Auto-tune picks the scenario file as the Tune tab does: an opened session's map lives
    in memory, so the study's scenario is a session zip (a saved YAML would name no map)."""
    if not studio.current_entry_label().startswith("session: "):
        studio.panels.scenario.value = "scenario: u_trap"
        wait(lambda: studio.scenario.name == "u_trap")
        out = studio.export_session()
        assert out is not None and studio.upload_map(*out)
    sc = studio.scenario
    path = studio.autotune._scenario_path(sc)
    assert path.name.endswith("_session.zip") and path.is_file()
    assert read_session(path.read_bytes(), source=path.name).goal == sc.goal

"""Headless tests of the Tune tab (sweeps), bag recording and the bounded goal-drag preview.

Controls are driven through their handles (``handle.value = ...`` runs the GUI callbacks in
this thread with ``event.client = None``), i.e. the code paths of a browser.
"""

from __future__ import annotations

import io
import math
import zipfile
from pathlib import Path
from typing import Any

import pytest

from planner.errors import BagError
from planner.sim.scenario import load_scenario
from studio import files as F
from studio.app import Studio
from studio.panel_text import sweep_progress_text

REPO = Path(__file__).resolve().parents[2]
WALL_GOAL = REPO / "maps" / "scenarios" / "wall_goal.yaml"


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory) -> Studio:
    export_dir = tmp_path_factory.mktemp("exports")
    st = Studio(WALL_GOAL, port=0, export_dir=export_dir)
    st.start()
    yield st
    st.stop()


def _read_counts(path: Path) -> dict[str, int]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    counts: dict[str, int] = {}
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        for conn, _ns, raw in r.messages():
            r.deserialize(raw, conn.msgtype)  # every message reads back
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def _tick(st: Studio, *paths: str) -> None:
    for p, h in st.panels.tune_params.items():
        h.value = p in paths


# ------------------------------------------------------------------ sweeps


def test_sweep_shows_the_table_and_apply_best_sets_the_params(studio: Studio, wait) -> None:
    panels = studio.panels
    _tick(studio, "apf_local.att_gain")
    panels.tune_step.value = 0.2
    panels.tune_repeats.value = 1
    before = studio.runner.params
    panels.run_sweep.value = True  # a click
    job = studio.sweep_job
    assert job is not None and studio.sweep_running
    assert panels.run_sweep.disabled and not panels.cancel_sweep.disabled
    assert studio.start_sweep(["att_gain"], 0.2, 1) is None  # one at a time
    assert "already running" in studio.messages[-1]
    assert job.finished.wait(120), "sweep did not finish"
    assert job.error is None, job.error
    res = studio.sweep_result
    assert res is job.result and res is not None
    assert res.total == 3 and len(res.rows) == 3 and not res.interrupted
    assert res.sweep.swept == ("apf_local.att_gain",)
    # unchanged start / goal: the loaded scenario file itself is swept
    assert res.sweep.scenarios == (WALL_GOAL.resolve(),)
    assert not studio.sweep_running
    assert not panels.run_sweep.disabled and panels.cancel_sweep.disabled
    assert panels.sweep_progress.value == pytest.approx(100.0)
    assert "done" in panels.sweep_status.content and "3 / 3 runs" in panels.sweep_status.content
    table = panels.sweep_table.content
    assert "| rank | att_gain | success |" in table and "**Best** (rank 1): att_gain " in table
    assert "combination" not in table.split("\n")[0]
    assert table.count("\n| ") >= 3  # header + three ranked rows
    # outputs in the export folder
    assert res.out_dir.parent == studio.export_dir
    assert (res.out_dir / "summary.md").is_file() and (res.out_dir / "runs.csv").is_file()
    # apply the best combination: the runner and every control follow
    assert not panels.apply_best.disabled
    best = res.best
    assert best is not None
    want = res.sweep.combo_params(int(best["combo"]))
    value = want.local_planner.att_gain
    panels.apply_best.value = True
    wait(lambda: studio.runner.params == want)
    assert value in (1.2, 1.5, 1.8)
    assert studio.runner.params.local_planner.rep_gain == before.local_planner.rep_gain
    wait(lambda: panels.params["apf_local.att_gain"].handle.value == value)
    assert "Applied best" in studio.messages[-1]
    studio.set_param("apf_local.att_gain", before.local_planner.att_gain).result(5)


def test_sweep_cancel_keeps_the_finished_runs(studio: Studio, wait) -> None:
    panels = studio.panels
    # a goal moved in the studio: the sweep runs the scenario as it stands (saved to a temp file)
    res = studio.request_goal((5.0, 2.0), final=True).result(5)
    assert res.ok, res.message
    _tick(studio, "apf_local.att_gain", "apf_local.rep_gain")
    panels.tune_repeats.value = 2  # 9 combinations x 2 = 18 runs
    panels.run_sweep.value = True
    job = studio.sweep_job
    assert job is not None
    wait(lambda: job.done >= 1 or job.finished.is_set(), timeout=60)
    panels.cancel_sweep.value = True
    assert panels.cancel_sweep.disabled
    assert job.finished.wait(120), "cancel did not stop the sweep"
    assert job.error is None, job.error
    r = job.result
    assert r is not None and r.interrupted
    assert 1 <= len(r.rows) < r.total == 18
    assert "cancelled" in panels.sweep_status.content
    assert "| rank | att_gain | rep_gain |" in panels.sweep_table.content
    assert not panels.run_sweep.disabled and not studio.sweep_running
    assert "Sweep cancelled" in studio.messages[-1]
    sc_path = r.sweep.scenarios[0]
    assert sc_path != WALL_GOAL.resolve()
    assert load_scenario(sc_path).goal == (5.0, 2.0)
    studio.reset().result(5)
    studio.runner.set_goal((5.3, 2.0)).result(5)


def test_sweep_refuses_bad_requests(studio: Studio) -> None:
    assert studio.start_sweep([], 0.2, 1) is None
    assert "at least one parameter" in studio.messages[-1]
    assert studio.start_sweep(["att_gain"], math.nan, 1) is None
    assert studio.start_sweep(["att_gain"], 0.2, 99) is None
    assert "repeats" in studio.messages[-1]
    assert not studio.sweep_running and not studio.cancel_sweep()


def test_sweep_progress_text() -> None:
    t = sweep_progress_text(3, 9, 6.0)
    assert "3 / 9 runs" in t and "0.50 runs/s" in t and "ETA 12 s" in t
    assert "ETA" not in sweep_progress_text(0, 9, 1.0)


# ------------------------------------------------------------------ bag recording


def test_record_button_writes_a_bag_into_the_export_dir(studio: Studio, wait) -> None:
    panels = studio.panels
    studio.pause().result(5)
    studio.step().result(5)
    assert panels.bag_format.value == "ROS 2 (mcap)"
    panels.record.value = True  # start
    assert studio.recording and panels.record.label == "Stop recording"
    assert panels.bag_format.disabled
    for _ in range(12):
        studio.step().result(5)
    panels.record.value = True  # stop
    assert not studio.recording and panels.record.label == "Record bag"
    out = studio.last_recording.result(10)
    assert out is not None and out.path is not None
    assert out.path.parent == studio.export_dir and out.path.is_dir()
    assert out.steps == 13  # the state at the run's start (t = 0) + 12 steps
    counts = _read_counts(out.path)
    # recorded from the run's start: t = 0 has no scan yet (the first is taken by step 1)
    assert counts["/odom"] == out.steps and counts["/scan"] == out.steps - 1
    assert counts["/map"] == 1  # the map, once, so the analysis draws the walls
    assert counts == out.counts
    assert "Recording saved" in studio.messages[-1] and "/odom 13" in studio.messages[-1]
    # offered as a download: the bag folder zipped
    name, data = studio.last_download
    assert name == out.path.name + ".zip"
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        assert f"{out.path.name}/metadata.yaml" in zf.namelist()
    # the next recording of the same second gets a new name, never overwriting
    panels.record.value = True
    studio.step().result(5)
    panels.record.value = True
    out2 = studio.last_recording.result(10)
    assert out2 is not None and out2.path != out.path and out.path.is_dir()


def test_recording_stops_cleanly_on_reset(studio: Studio, wait) -> None:
    panels = studio.panels
    panels.bag_format.value = "ROS 1 (.bag)"
    try:
        studio.play().result(5)
        panels.record.value = True
        assert studio.recording
        wait(lambda: studio._recording is not None and studio._recording.steps >= 5)
        panels.reset.value = True
        assert not studio.recording
        out = studio.last_recording.result(10)
        assert out is not None and out.path is not None and out.path.suffix == ".bag"
        assert out.path.is_file()
        counts = _read_counts(out.path)
        assert counts["/odom"] == out.steps >= 5
        assert studio.last_download[0] == out.path.name
        # reset leaves the run paused at t = 0 with its path drawn; Play runs on
        wait(lambda: studio.runner.latest().t == 0.0 and len(studio.runner.latest().path) > 1)
        assert studio.runner.paused
        studio.play().result(5)
        wait(lambda: studio.runner.latest().t > 0.0)
    finally:
        panels.bag_format.value = "ROS 2 (mcap)"
        studio.pause().result(5)


def test_recording_stops_on_map_switch(studio: Studio, wait) -> None:
    panels = studio.panels
    studio.start_recording("mcap")
    assert studio.recording
    studio.step().result(5)
    try:
        panels.scenario.value = "scenario: u_trap"
        assert not studio.recording
        out = studio.last_recording.result(10)
        assert out is not None and out.path is not None and out.path.name.startswith("wall_goal")
    finally:
        panels.scenario.value = next(
            lbl for lbl in studio.entry_labels() if lbl.endswith("wall_goal")
        )
    assert studio.scenario.name == "wall_goal"


def test_recorder_error_aborts_and_notifies(studio: Studio, wait) -> None:
    before = set(studio.export_dir.iterdir())
    studio.pause().result(5)
    studio.start_recording("sqlite3").result(5)
    rec = studio._recording
    assert rec is not None

    def broken(_snap: Any, *_args: Any) -> None:
        raise BagError("disk full (simulated)")

    rec.recorder.record = broken  # type: ignore[method-assign]
    studio.step().result(5)
    wait(lambda: not studio.recording)
    assert rec.future.result(5) is None
    assert any("Recording failed" in m and "disk full" in m for m in studio.messages)
    assert studio.panels.record.label == "Record bag"
    assert set(studio.export_dir.iterdir()) == before  # nothing left behind
    assert studio.stop_recording() is None


# ------------------------------------------------------------------ goal drag preview


def test_drag_preview_is_bounded_and_release_plans_exactly(studio: Studio, wait) -> None:
    studio.pause().result(5)
    weight = studio.runner.params.global_planner.weight
    res = studio.request_goal((4.5, 2.5), final=False).result(5)
    assert res.ok, res.message
    assert res.approximate == (weight < 1.5) and res.weight == max(weight, 1.5)
    snap = studio.runner.latest()
    # the simulator adopted the preview plan instead of planning again
    assert snap.plan_version == res.adopted_version
    assert snap.goal == (4.5, 2.5)
    if res.approximate:
        wait(lambda: "preview" in studio.panels.status.content)
    res = studio.request_goal((4.6, 2.5), final=True).result(5)
    assert res.ok and not res.approximate and res.weight == weight
    wait(lambda: "preview" not in studio.panels.status.content)
    studio.runner.set_goal((5.3, 2.0)).result(5)


# ------------------------------------------------------------------ file helpers


def test_unique_target_and_download_of(tmp_path: Path) -> None:
    assert F.unique_target(tmp_path, "run.bag") == tmp_path / "run.bag"
    (tmp_path / "run.bag").write_bytes(b"x")
    (tmp_path / "run_2.bag").write_bytes(b"x")
    assert F.unique_target(tmp_path, "run.bag") == tmp_path / "run_3.bag"
    (tmp_path / "bagdir").mkdir()
    (tmp_path / "bagdir" / "a.mcap").write_bytes(b"abc")
    assert F.unique_target(tmp_path, "bagdir") == tmp_path / "bagdir_2"
    assert F.unique_target(tmp_path, "../evil").parent == tmp_path
    name, data = F.download_of(tmp_path / "bagdir", max_bytes=1000)
    assert name == "bagdir.zip"
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        assert zf.read("bagdir/a.mcap") == b"abc"
    assert F.download_of(tmp_path / "run.bag", max_bytes=10) == ("run.bag", b"x")
    with pytest.raises(F.UploadError):
        F.download_of(tmp_path / "bagdir", max_bytes=2)


def test_recording_without_export_dir_is_only_downloaded(tmp_path: Path) -> None:
    with Studio(WALL_GOAL, port=0) as st:
        st.pause().result(5)
        st.start_recording("ROS 1 (.bag)").result(5)
        for _ in range(4):
            st.step().result(5)
        out = st.stop_recording().result(10)
        assert out is not None and out.path is None and out.steps == 5
        name, data = st.last_download
        assert name == out.filename and name.endswith(".bag")
        assert not any((st._tmpdir / "bags").iterdir())  # the temporary copy is gone
        assert "Recording finished" in st.messages[-1] and "downloaded" in st.messages[-1]
    bag = tmp_path / name
    bag.write_bytes(data)
    assert _read_counts(bag)["/odom"] == 5

"""Headless tests of the Tune tab's Auto-tune (studio.autotune): a tiny study on the
wall_goal scenario driven through the panel's handles, the live history, Apply best, the
held-out score, cancelling and refused requests."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from planner.config.params import get_value
from studio.app import Studio

REPO = Path(__file__).resolve().parents[2]
WALL_GOAL = REPO / "maps" / "scenarios" / "wall_goal.yaml"


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory) -> Any:
    st = Studio(WALL_GOAL, port=0, export_dir=tmp_path_factory.mktemp("exports"))
    st.start()
    yield st
    st.stop()


def _tick(st: Studio, *paths: str) -> None:
    for p, h in st.autotune.ui["params"].items():
        h.value = p in paths


@pytest.mark.slow
def test_autotune_runs_shows_progress_and_applies_the_best(studio: Studio) -> None:
    at = studio.autotune
    ui = at.ui
    _tick(studio, "apf_local.att_gain")
    ui["trials"].value = 3
    ui["repeats"].value = 1
    ui["start"].value = True  # a click
    job = at.job
    assert job is not None and at.running is job
    assert ui["start"].disabled and not ui["cancel"].disabled
    assert at.start(["att_gain"], 3, 0.5, 1) is None  # one at a time
    assert "already running" in studio.messages[-1]
    assert job.finished.wait(120), "study did not finish"
    assert job.error is None, job.error
    res = at.result
    assert res is job.result and res is not None and res.best is not None
    assert job.done == 3 and len(job.history) >= 1
    assert ui["plot"].data[0].shape[0] == len(job.history)
    status = ui["status"].content
    assert "done" in status and "3 / 3 trials" in status and "best so far" in status
    held = ui["held_out"].content
    assert "Held out" in held and "| current |" in held and f"| {res.best.label} |" in held
    assert not ui["apply"].disabled and not ui["start"].disabled
    assert (res.run.out_dir / "best.yaml").is_file()  # in the export folder
    best = dict(res.best.values)["apf_local.att_gain"]
    fut = at.apply_best()
    assert fut is not None
    fut.result(10)
    assert get_value(studio.runner.params, "apf_local.att_gain") == pytest.approx(best)


@pytest.mark.slow
def test_the_barn_objective_scores_trials_by_barn_s_metric(studio: Studio) -> None:
    """The objective menu's BARN metric: the study maximises success x OT / clip(T, 2 OT,
    8 OT) with OT from the first plan, and the status names it."""
    from planner.tuning.navbench import OT_SPEED, barn_metric

    at = studio.autotune
    at.ui["objective"].value = "BARN metric"
    try:
        req = at.request()
        assert req["objective"] == "BARN metric"
        job = at.start(["att_gain"], 2, 0.5, 1, objective=req["objective"])
        assert job is not None and job.finished.wait(120) and job.error is None, job
    finally:
        at.ui["objective"].value = "success, then time"
    res = at.result
    assert res is not None and res.best is not None
    assert res.run.spec.objective.kind == "barn"
    assert "BARN metric" in at.ui["status"].content
    # trial 0 (the current values) scored the BARN metric of its run (the reference's run,
    # evaluated again after the study), and the best is at least as good
    (row,) = res.tuning_rows
    want = barn_metric(row["success"], row["time_to_goal"], row["path_length"] / OT_SPEED)
    trial0 = res.run.study.trials[0]
    assert 0.0 < want <= 0.5 and trial0.values[0] == pytest.approx(want)
    assert job.best_value is not None and job.best_value >= want


def test_refused_requests_say_why(studio: Studio) -> None:
    at = studio.autotune
    assert at.start(["att_gain"], 4, objective="fastest") is None
    assert "objective must be one of" in studio.messages[-1]
    assert at.start([], 4) is None
    assert "at least one parameter" in studio.messages[-1]
    assert at.start(["att_gain"], 1000) is None
    assert "trials must be" in studio.messages[-1]
    assert at.start(["att_gain"], 4, spread=7) is None
    assert "spread" in studio.messages[-1]
    assert at.running is None and not at.cancel()


@pytest.mark.slow
def test_cancel_stops_the_study(studio: Studio) -> None:
    at = studio.autotune
    job = at.start(["att_gain", "use_lowpass"], 50, 0.5, 1)
    assert job is not None
    assert at.cancel()
    assert job.finished.wait(60)
    assert job.error is None, job.error
    assert job.done < 50 and at.running is None
    assert "cancel" in at.ui["status"].content

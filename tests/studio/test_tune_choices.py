"""The Tune tab's choices (issue 13: 7), headless: any numeric parameter can be added to the
sweep, the ranking metric is chosen, and the table and the best line say rank, values and
the trade-off (success, time, clearance), never "combination 6"."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from studio.app import Studio
from studio.panel_text import best_text, ranking_text
from studio.tune_panel import RANK_CHOICES, sweepable_params

WALL_GOAL = Path(__file__).resolve().parents[2] / "maps/scenarios/wall_goal.yaml"


@pytest.fixture(scope="module")
def studio() -> Iterator[Studio]:
    st = Studio(WALL_GOAL, port=0)
    st.start()
    st.sweep_workers = 1
    yield st
    st.stop()


def test_every_numeric_parameter_is_sweepable() -> None:
    paths = sweepable_params()
    assert "apf_local.max_speed" in paths and "inflation_layer.inflation_radius" in paths
    assert "simulation.seed" not in paths
    assert "apf_local.follow_path" not in paths  # a boolean


def test_sweep_any_parameter_ranked_by_clearance(studio: Studio) -> None:
    panels = studio.panels
    for h in panels.tune_params.values():
        h.value = False
    choices = panels.tune_choices
    choices.pick.value = "inflation_layer.inflation_radius"
    choices.add.value = True  # a click
    box = panels.tune_params["inflation_layer.inflation_radius"]
    assert box.value is True
    choices.rank.value = "success, then clearance"
    panels.tune_repeats.value = 1
    panels.run_sweep.value = True
    job = studio.sweep_job
    assert job is not None and job.finished.wait(60), "sweep did not finish"
    assert job.error is None, job.error
    res = studio.sweep_result
    assert res is not None and res.sweep.swept == ("inflation_layer.inflation_radius",)
    assert res.sweep.rank_by == RANK_CHOICES["success, then clearance"]
    ok = [e for e in res.summary if e["success_rate"] == 1.0]
    if len(ok) > 1:  # among the successes, the most clearance ranks first
        assert ok[0]["min_clearance_mean"] >= ok[-1]["min_clearance_mean"]
    table = panels.sweep_table.content
    assert "| rank | inflation_radius | success | time s | clear m | replans |" in table
    assert "ranked by success (higher first), then clearance (higher first)" in table
    assert "**Best** (rank 1): inflation_radius " in table and "combination" not in table
    assert "best (rank 1): inflation_radius " in studio.messages[-1]


def test_best_text_and_ranking_text() -> None:
    entry: dict[str, Any] = {
        "success_rate": 1.0,
        "time_to_goal_mean": 25.1,
        "min_clearance_mean": 0.2123,
    }
    text = best_text(entry, (("apf_local.att_gain", 1.8), ("apf_local.rep_gain", 9.6)))
    assert text == "att_gain 1.8, rep_gain 9.6: success 100%, time 25.10 s, clearance 0.212 m"
    assert ranking_text(("-success_rate", "time_to_goal_mean")) == (
        "success (higher first), then time to goal (lower first)"
    )

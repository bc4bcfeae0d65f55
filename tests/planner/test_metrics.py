"""Tests for planner.sim.metrics: per-run metrics from a hand-made log, and aggregation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.sim.metrics import (
    W_DEADBAND,
    RunMetrics,
    aggregate,
    compute_metrics,
    oscillation_per_metre,
)

# columns t, x, y, theta, v, w, clearance
LOG = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.00, 0.50],
        [0.1, 0.1, 0.0, 0.0, 0.1, 0.20, 0.40],
        [0.2, 0.2, 0.0, 0.0, 0.1, -0.30, 0.30],
        [0.3, 0.3, 0.0, 0.0, 0.1, 0.04, 0.25],  # inside the dead band: no direction
        [0.4, 0.6, 0.4, 0.9, 0.2, -0.04, 0.35],  # a 0.3-0.4-0.5 step; dead band again
        [0.5, 0.6, 0.4, 0.9, 0.0, 0.10, 0.45],
        [0.6, 0.6, 0.4, 0.9, 0.0, 0.00, 0.50],
    ]
)
DIST = 0.3 + 0.5
MEAN_ABS_DW = (0.2 + 0.5 + 0.34 + 0.08 + 0.14 + 0.10) / 0.1 / 6


def metrics(**kw: object) -> RunMetrics:
    args: dict[str, object] = dict(
        status="reached", reached_t=0.6, path_length=0.64, replans=2, stuck_events=1, collisions=0
    )
    args.update(kw)
    return compute_metrics(LOG, **args)  # type: ignore[arg-type]


def test_compute_metrics_on_a_hand_made_log() -> None:
    m = metrics()
    assert m.status == "reached" and m.success
    assert m.time_to_goal == 0.6
    assert m.sim_time == pytest.approx(0.6)
    assert m.distance == pytest.approx(DIST, abs=1e-12)
    assert m.path_length == 0.64
    assert m.path_ratio == pytest.approx(DIST / 0.64)
    assert m.min_clearance == 0.25
    assert (m.replans, m.stuck_events, m.collisions) == (2, 1, 0)
    # signs outside the dead band: +, -, + -> two changes over 0.8 m
    assert m.oscillation == pytest.approx(2 / DIST)
    assert m.mean_abs_dw == pytest.approx(MEAN_ABS_DW)


def test_time_to_goal_only_when_reached() -> None:
    for status in ("timeout", "stuck", "collision", "no_path", "error", "running"):
        m = metrics(status=status, reached_t=0.6)
        assert not m.success
        assert m.time_to_goal is None
        assert m.sim_time == pytest.approx(0.6)


def test_path_ratio_undefined_without_a_plan() -> None:
    assert metrics(path_length=None).path_ratio is None
    assert metrics(path_length=0.0).path_ratio is None
    assert metrics(path_length=None).path_length is None


def test_to_dict() -> None:
    d = metrics().to_dict()
    assert d["status"] == "reached" and d["distance"] == pytest.approx(DIST)
    assert set(d) == {
        "status",
        "success",
        "time_to_goal",
        "sim_time",
        "distance",
        "path_length",
        "path_ratio",
        "min_clearance",
        "replans",
        "stuck_events",
        "collisions",
        "oscillation",
        "mean_abs_dw",
        "goal_distance",
    }


def test_single_row_log() -> None:
    m = compute_metrics(
        LOG[:1],
        status="planning",
        reached_t=None,
        path_length=None,
        replans=0,
        stuck_events=0,
        collisions=0,
    )
    assert m.distance == 0.0 and m.sim_time == 0.0
    assert m.oscillation == 0.0 and m.mean_abs_dw == 0.0
    assert m.min_clearance == 0.5


# ----------------------------------------------------------------------------- oscillation


def test_oscillation_dead_band() -> None:
    assert W_DEADBAND == 0.05
    w = np.array([0.06, -0.06, 0.05, -0.05, 0.06, 0.0, -0.2])
    # +0.05 / -0.05 are not outside the band: signs +, -, +, - -> 3 changes
    assert oscillation_per_metre(w, 1.5) == pytest.approx(3 / 1.5)
    # all within the band: nothing
    assert oscillation_per_metre(np.array([0.04, -0.04, 0.03, -0.01]), 1.0) == 0.0
    # one side only: nothing
    assert oscillation_per_metre(np.array([0.3, 0.5, 0.0, 0.2]), 1.0) == 0.0


def test_oscillation_without_distance_is_zero() -> None:
    assert oscillation_per_metre(np.array([1.0, -1.0, 1.0]), 0.0) == 0.0
    assert oscillation_per_metre(np.zeros(0), 1.0) == 0.0
    assert oscillation_per_metre(np.array([1.0]), 1.0) == 0.0


def test_zig_zag_scores_higher_than_a_smooth_turn() -> None:
    n = 200
    smooth = np.full(n, 0.3)
    zigzag = 0.3 * np.sign(np.sin(np.arange(n) * 0.9))
    assert oscillation_per_metre(smooth, 5.0) == 0.0
    assert oscillation_per_metre(zigzag, 5.0) > 10.0


# ------------------------------------------------------------------------------- aggregate


def run(**kw: object) -> RunMetrics:
    base: dict[str, object] = dict(
        status="reached",
        success=True,
        time_to_goal=10.0,
        sim_time=10.0,
        distance=5.0,
        path_length=4.0,
        path_ratio=1.25,
        min_clearance=0.2,
        replans=1,
        stuck_events=0,
        collisions=0,
        oscillation=0.5,
        mean_abs_dw=0.1,
    )
    base.update(kw)
    return RunMetrics(**base)  # type: ignore[arg-type]


def test_aggregate_success_rate_means_and_std() -> None:
    runs = [
        run(time_to_goal=10.0, distance=5.0, replans=1),
        run(time_to_goal=14.0, distance=7.0, replans=3),
        run(
            status="timeout",
            success=False,
            time_to_goal=None,
            sim_time=90.0,
            distance=9.0,
            replans=5,
        ),
    ]
    agg = aggregate(runs)
    assert agg["runs"] == 3
    assert agg["success_rate"] == pytest.approx(2 / 3)
    # time_to_goal only over the runs that reached the goal
    assert agg["time_to_goal_mean"] == pytest.approx(12.0)
    assert agg["time_to_goal_std"] == pytest.approx(2.0)  # population std
    assert agg["distance_mean"] == pytest.approx(7.0)
    assert agg["distance_std"] == pytest.approx(math.sqrt(8 / 3))
    assert agg["replans_mean"] == pytest.approx(3.0)
    assert agg["sim_time_mean"] == pytest.approx(110 / 3)
    assert agg["statuses"] == {"reached": 2, "timeout": 1}


def test_aggregate_none_and_non_finite_values() -> None:
    runs = [
        run(
            status="no_path",
            success=False,
            time_to_goal=None,
            path_length=None,
            path_ratio=None,
            min_clearance=math.inf,
        ),
        run(
            status="no_path",
            success=False,
            time_to_goal=None,
            path_length=None,
            path_ratio=None,
            min_clearance=0.3,
        ),
    ]
    agg = aggregate(runs)
    assert agg["success_rate"] == 0.0
    assert agg["time_to_goal_mean"] is None and agg["time_to_goal_std"] is None
    assert agg["path_length_mean"] is None and agg["path_ratio_std"] is None
    assert agg["min_clearance_mean"] == pytest.approx(0.3)  # the inf is left out
    assert agg["min_clearance_std"] == 0.0
    assert agg["statuses"] == {"no_path": 2}


def test_aggregate_single_and_empty() -> None:
    agg = aggregate([run()])
    assert agg["runs"] == 1 and agg["success_rate"] == 1.0
    assert agg["distance_mean"] == 5.0 and agg["distance_std"] == 0.0
    for name in (
        "time_to_goal",
        "distance",
        "path_length",
        "path_ratio",
        "min_clearance",
        "replans",
        "stuck_events",
        "collisions",
        "oscillation",
        "mean_abs_dw",
        "sim_time",
    ):
        assert f"{name}_mean" in agg and f"{name}_std" in agg
    assert aggregate([]) == {"runs": 0}

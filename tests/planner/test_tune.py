"""Tests for auto-tuning (planner.tuning.tune*): the spec and its errors, the objective, a
study end to end from the CLI (outputs, resume), pruning, failed trials, interruption and
the Dask path. Tiny studies on the shortest scenario (wall_goal, ~19 s of simulated time)."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from planner.config.params import from_yaml, get_value
from planner.tuning.objective import apply_floor, lexicographic, score
from planner.tuning.study import open_study, run_study
from planner.tuning.tune import tune
from planner.tuning.tune_spec import Objective, TuneError, load_tune, spec_around

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "maps" / "scenarios"
WALL_GOAL = SCENARIOS / "wall_goal.yaml"
#: At max_speed 0.25 m/s the wall_goal robot arrives in ~19 s; at 0.1 m/s it cannot in 25 s.
LIMIT = {"simulation": {"time_limit": 25.0}}


def second_scenario(tmp: Path) -> Path:
    """wall_goal with another seed and name (a second, different scenario)."""
    data = yaml.safe_load(WALL_GOAL.read_text(encoding="utf-8"))
    data["name"] = "wall_goal_b"
    data["map"] = str((SCENARIOS / data["map"]).resolve())
    data["simulation"]["seed"] = 7
    p = tmp / "wall_goal_b.yaml"
    p.write_text(yaml.safe_dump(data), encoding="utf-8")
    return p


def spec_data(tmp: Path, **kw: Any) -> dict[str, Any]:
    d: dict[str, Any] = {
        "name": "tiny",
        "scenarios": [str(WALL_GOAL), str(second_scenario(tmp))],
        "repeats": 1,
        "space": {"apf_local.max_speed": {"low": 0.06, "high": 0.26}},
        "base_params": LIMIT,
        "startup_trials": 2,
    }
    d.update(kw)
    return {k: v for k, v in d.items() if v is not None}


def write_spec(tmp: Path, **kw: Any) -> Path:
    p = tmp / "tune.yaml"
    p.write_text(yaml.safe_dump(spec_data(tmp, **kw)), encoding="utf-8")
    return p


def error_of(tmp: Path, **kw: Any) -> str:
    with pytest.raises(TuneError) as exc:
        load_tune(write_spec(tmp, **kw))
    return str(exc.value)


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


# ------------------------------------------------------------------------------ the spec


def test_spec_space_kinds(tmp_path: Path) -> None:
    spec = load_tune(
        write_spec(
            tmp_path,
            space={
                "att_gain": {"low": 0.5, "high": 3.0},
                "rep_gain": {"low": 2.0, "high": 20.0, "log": True},
                "astar_global.weight": [1.0, 1.2],
                "use_lowpass": [True, False],
            },
            held_out=[str(SCENARIOS / "corridor.yaml")],
        )
    )
    kinds = {d.path: (d.kind, d.log) for d in spec.space}
    assert kinds == {
        "apf_local.att_gain": ("float", False),
        "apf_local.rep_gain": ("float", True),
        "astar_global.weight": ("choice", False),
        "apf_local.use_lowpass": ("choice", False),
    }
    assert spec.runs_per_trial == 2 and spec.held_out is not None
    assert dict(spec.reference)["apf_local.att_gain"] == 1.5  # the defaults
    shipped = load_tune(ROOT / "maps" / "sweeps" / "seed_tune.yaml")
    assert shipped.held_out is not None and len(shipped.space) == 6


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        (
            {"space": {"att_gain": {"low": 0.5, "high": 500.0}}},
            "above apf_local.att_gain's maximum",
        ),
        ({"space": {"att_gain": {"low": -1.0, "high": 2.0}}}, "below apf_local.att_gain's minimum"),
        ({"space": {"att_gian": {"low": 1.0, "high": 2.0}}}, "att_gian"),
        ({"space": {"att_gain": {"low": 2.0, "high": 1.0}}}, "must be below high"),
        ({"space": {"att_gain": {"lo": 1.0, "high": 2.0}}}, "unknown key"),
        ({"space": {"use_lowpass": {"low": 0, "high": 1}}}, "not numeric"),
        ({"space": {"att_gain": [1.0]}}, "at least two choices"),
        ({"space": {"seed": [1, 2]}}, "seed cannot be swept"),
        ({"space": {}}, "expected a mapping"),
        ({"scenarios": []}, "non-empty list"),
        ({"objective": "fastest"}, "expected lexicographic, multi"),
        ({"objective": {"weights": {"speed": 1.0}}}, "unknown metric"),
        ({"objective": {"barn": {"reference_lengths": {"a": -2.0}}}}, "expected a length > 0"),
        ({"objective": {"barn": {"reference_lengths": {"a": "far"}}}}, "reference_lengths.a"),
        ({"objective": {"barn": {"ot": 3.0}}}, "expected {reference_lengths"),
        ({"objective": {"barn": {"reference_lengths": {"a": 10**400}}}}, "expected a number"),
        ({"objective": {"barn": {"reference_lengths": 0}}}, "expected a mapping"),
        ({"objective": {"barn": {"reference_lengths": {"wal_goal": 7.0}}}}, "no scenario named"),
        ({"sampler": "cmaes"}, "expected one of tpe, random, nsga2"),
        ({"clearance_floor": -0.1}, "clearance_floor"),
        ({"held_out": [str(WALL_GOAL)]}, "is also a tuning run"),
    ],
)
def test_bad_specs_are_one_line_errors(tmp_path: Path, kw: dict[str, Any], needle: str) -> None:
    msg = error_of(tmp_path, **kw)
    assert needle in msg and "\n" not in msg


def test_held_out_may_reuse_a_scenario_with_unseen_seeds(tmp_path: Path) -> None:
    spec = load_tune(write_spec(tmp_path, held_out=[str(WALL_GOAL)], held_out_seed_offset=1))
    assert spec.held_out is not None
    assert [r.seed for r in spec.held_out.runs()] == [1]


# ------------------------------------------------------------------------------ objective


def _row(success: bool, t: float | None, clear: float, sim: float = 30.0) -> dict[str, Any]:
    return {
        "combo": 0,
        "scenario": "a",
        "status": "reached" if success else "timeout",
        "success": success,
        "time_to_goal": t,
        "sim_time": sim,
        "min_clearance": clear,
    }


def test_lexicographic_success_first_then_time_and_the_floor() -> None:
    obj = Objective()
    slow_all = [_row(True, 50.0, 0.3), _row(True, 50.0, 0.3)]
    fast_half = [_row(True, 10.0, 0.3), _row(False, None, 0.3)]
    fast_all = [_row(True, 20.0, 0.3), _row(True, 20.0, 0.3)]
    s = {k: score(obj, v, floor=0.05, runs=2) for k, v in locals().items() if k != "obj"}
    assert s["fast_half"] < s["slow_all"] < s["fast_all"]
    close = [_row(True, 10.0, 0.01), _row(True, 10.0, 0.3)]  # one run scraped the wall
    assert score(obj, close, floor=0.05, runs=2) < s["slow_all"]
    assert apply_floor(close, 0.05)[0]["status"] == "too_close"
    # clearance ranked before time, as in seed_example.yaml
    keys = ("-success_rate", "-min_clearance_mean", "time_to_goal_mean")
    a = {"success_rate": 1.0, "min_clearance_mean": 0.25, "time_to_goal_mean": 40.0}
    b = {"success_rate": 1.0, "min_clearance_mean": 0.24, "time_to_goal_mean": 20.0}
    assert lexicographic(a, keys, runs=10) > lexicographic(b, keys, runs=10)
    multi = score(Objective(kind="multi"), fast_half, floor=0.0, runs=2)
    assert multi == (0.5, 10.0, pytest.approx(0.3))


def test_the_barn_objective_is_bench_nav_s_metric() -> None:
    """success * OT / clip(T, 2 OT, 8 OT), OT = reference length / 2 m/s, averaged over the
    runs; a failed, timed-out or too-close run scores 0."""
    from planner.tuning.navbench import barn_metric

    refs = Objective(kind="barn", reference_lengths=(("a", 10.0),))  # OT = 5 s
    at = {t: score(refs, [_row(True, t, 0.3)], floor=0.05, runs=1) for t in (5, 10, 20, 60)}
    assert at[5] == at[10] == pytest.approx(0.5)  # at most 0.5: T is clipped at 2 OT
    assert at[20] == pytest.approx(0.25)
    assert at[60] == pytest.approx(5.0 / 40.0)  # and at 8 OT
    rows = [_row(True, 20.0, 0.3), _row(False, None, 0.3), _row(True, 10.0, 0.01)]
    assert score(refs, rows, floor=0.05, runs=3) == pytest.approx(0.25 / 3)
    assert score(refs, rows[:1], floor=0.05, runs=1) == barn_metric(True, 20.0, 5.0)
    # without a reference length: the run's first plan's length
    plan = Objective(kind="barn")
    row = dict(_row(True, 20.0, 0.3), path_length=16.0)  # OT = 8 s
    assert score(plan, [row], floor=0.05, runs=1) == pytest.approx(8.0 / 20.0)
    assert score(refs, [row], floor=0.05, runs=1) == pytest.approx(0.25)  # the reference wins
    assert score(plan, [_row(True, 20.0, 0.3)], floor=0.05, runs=1) == 0.0  # no length at all
    nan_time = [_row(True, float("nan"), 0.3), _row(True, 20.0, 0.3)]
    assert score(refs, nan_time, floor=0.05, runs=2) == pytest.approx(0.25 / 2)


def test_a_barn_objective_is_read_from_the_spec(tmp_path: Path) -> None:
    spec = load_tune(
        write_spec(tmp_path, objective={"barn": {"reference_lengths": {"wall_goal": 7.5}}})
    )
    assert spec.objective == Objective(kind="barn", reference_lengths=(("wall_goal", 7.5),))
    assert "BARN metric" in spec.objective.describe()
    assert load_tune(write_spec(tmp_path, objective="barn")).objective.kind == "barn"


# ------------------------------------------------------------------------------ studies


@pytest.mark.slow
def test_cli_study_writes_outputs_and_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from planner.cli.main import main

    spec = write_spec(
        tmp_path, held_out=[str(WALL_GOAL)], held_out_seed_offset=1, sampler="random", pruner="none"
    )
    out = tmp_path / "out"
    argv = ["tune", str(spec), "--trials", "3", "--workers", "2", "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "## Held out" in text and "| defaults |" in text
    trials = read_csv(out / "trials.csv")
    assert [t["state"] for t in trials] == ["COMPLETE"] * 3
    best = max(trials, key=lambda t: float(t["objective"]))
    params = from_yaml((out / "best.yaml").read_text(encoding="utf-8"))
    assert get_value(params, "apf_local.max_speed") == pytest.approx(
        float(best["apf_local.max_speed"])
    )
    assert "ros__parameters" in (out / "best_ros2.yaml").read_text(encoding="utf-8")
    for png in ("history.png", "importances.png"):
        assert (out / png).read_bytes().startswith(b"\x89PNG")
    runs = read_csv(out / "runs.csv")
    assert len(runs) == 6 and {r["combo"] for r in runs} == {"0", "1", "2"}
    # the same command with a larger budget resumes: 3 trials stored, 1 more run
    assert main([*argv[:3], "4", *argv[4:]]) == 0
    out_text = capsys.readouterr().out
    assert "1 new trials" in out_text
    assert len(read_csv(out / "trials.csv")) == 4
    assert len(read_csv(out / "runs.csv")) == 8


@pytest.mark.slow
def test_pruning_failed_trials_and_interrupted_trials(tmp_path: Path) -> None:
    space = {"apf_local.max_speed": {"low": 0.03, "high": 0.26}}
    spec = load_tune(write_spec(tmp_path, startup_trials=2, prune_after=1, space=space))
    out = tmp_path / "out"
    out.mkdir()
    study = open_study(spec, out=out)
    for v in (0.25, 0.24, 0.07, 0.04):  # 0.07 cannot arrive in 25 s; 0.04 < stuck_speed
        study.enqueue_trial({"apf_local.max_speed": v})
    res = run_study(spec, out_dir=out, trials=4, workers=1, progress=None)
    states = [t.state.name for t in res.study.trials]
    assert states == ["COMPLETE", "COMPLETE", "PRUNED", "FAIL"]
    assert res.study.trials[2].user_attrs["runs"] == 1  # stopped after its first scenario
    assert "stuck_speed" in res.study.trials[3].user_attrs["message"]
    assert res.executed == 5

    # interrupted after the first trial: the one in flight is queued again and resumes
    out2 = tmp_path / "out2"
    calls: list[int] = []

    def stop() -> bool:
        calls.append(1)
        return len(read_csv(out2 / "runs.csv")) >= 1 if (out2 / "runs.csv").exists() else False

    first = run_study(spec, out_dir=out2, trials=2, workers=1, progress=None, should_stop=stop)
    assert first.interrupted
    again = tune(spec, out_dir=out2, trials=2, workers=1, progress=None)
    complete = [t for t in again.study.trials if t.state.name == "COMPLETE"]
    assert len(complete) == 2 and again.run.reused >= 1
    rows = read_csv(out2 / "trials.csv")
    assert "INTERRUPTED" in [r["state"] for r in rows]


@pytest.mark.slow
def test_dask_study_and_a_crashing_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    distributed = pytest.importorskip("distributed")
    import planner.tuning.execution as execution

    real = execution.run_one

    def flaky(spec: Any, scenario: Any = None) -> Any:
        if dict(spec.values)["apf_local.max_speed"] < 0.2:
            raise RuntimeError("simulated worker crash")
        return real(spec, scenario)

    monkeypatch.setattr(execution, "run_one", flaky)
    spec = load_tune(write_spec(tmp_path, objective="multi", sampler="random"))
    out = tmp_path / "out"
    out.mkdir()
    study = open_study(spec, out=out)
    for v in (0.25, 0.1, 0.22):
        study.enqueue_trial({"apf_local.max_speed": v})
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=2,
        processes=False,
        protocol="tcp://",
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=40,
    ) as cluster:
        res = tune(spec, out_dir=out, trials=3, scheduler=cluster.scheduler_address, progress=None)
    states = {t.number: t.state.name for t in res.study.trials}
    assert states == {0: "COMPLETE", 1: "FAIL", 2: "COMPLETE"}
    assert "simulated worker crash" in res.study.trials[1].user_attrs["message"]
    assert (out / "pareto.png").read_bytes().startswith(b"\x89PNG")
    front = {c.number for c in res.candidates[1:]}
    assert front and front <= {0, 2}
    assert all(math.isfinite(v) for t in res.study.best_trials for v in t.values)


def test_bad_options_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from planner.cli.main import main

    spec = write_spec(tmp_path)
    cases = [
        (["--trials", "0"], "--trials"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "does not apply"),
        (["--timeout", "-1"], "--timeout"),
        (["--storage", "postgresql://x"], "--storage"),
    ]
    for extra, needle in cases:
        assert main(["tune", str(spec), "--out", str(tmp_path / "o"), *extra]) == 2
        err = capsys.readouterr().err.strip()
        assert needle in err and err.startswith("error:") and "\n" not in err
    assert main(["tune", str(tmp_path / "missing.yaml")]) == 2
    assert "no such tuning spec" in capsys.readouterr().err


def test_spec_around_current_values() -> None:
    from planner.config.params import Params, with_values

    params = with_values(Params(), {"att_gain": 2.0})
    spec = spec_around(params, WALL_GOAL, names=["att_gain", "use_lowpass"], spread=0.5)
    d = {x.path: x for x in spec.space}
    assert d["apf_local.att_gain"].low == pytest.approx(2.0 / 1.5, rel=1e-5)
    assert d["apf_local.att_gain"].high == pytest.approx(3.0)
    assert d["apf_local.use_lowpass"].choices == (False, True)
    assert dict(spec.reference) == {"apf_local.att_gain": 2.0, "apf_local.use_lowpass": True}
    assert spec.held_out is not None and spec.held_out.seed_offset == spec.tuning.repeats
    with pytest.raises(TuneError, match="at least one"):
        spec_around(params, WALL_GOAL, names=[])


@pytest.mark.slow
def test_bench_tune_compares_with_the_grid(tmp_path: Path) -> None:
    from planner.tuning.bench_tune import bench_tune, format_report

    sweep = tmp_path / "grid.yaml"
    sweep.write_text(
        yaml.safe_dump(
            {
                "name": "tinygrid",
                "scenarios": [str(WALL_GOAL)],
                "grid": {"apf_local.max_speed": [0.1, 0.2, 0.25], "att_gain": [1.0, 2.0]},
                "base_params": LIMIT,
            }
        ),
        encoding="utf-8",
    )
    r = bench_tune(sweep, out_dir=tmp_path / "b", workers=2, fraction=0.5)
    assert r["grid"]["total"] == 6 and r["tune"]["runs"] <= 3
    assert r["grid"]["best"]["success_rate"] == 1.0
    # the report is the truth of the comparison: rank 1 iff at least as good
    assert r["at_least_as_good"] == (r["would_rank"] == 1)
    text = format_report(r)
    assert "grid : 6 combinations" in text and "of the grid's runs" in text


@pytest.mark.slow
def test_a_best_trial_equal_to_the_defaults_is_scored_once(tmp_path: Path) -> None:
    from planner.tuning.study import evaluate

    spec = load_tune(write_spec(tmp_path, held_out=[str(WALL_GOAL)], held_out_seed_offset=1))
    same = spec.reference
    rows = evaluate(spec, [same, same], held_out=True, out_dir=tmp_path / "o", workers=1)
    assert sorted(r["combo"] for r in rows) == [0, 1]
    assert rows[0]["key"] == rows[1]["key"]  # one run, reported for both candidates

"""Tests for planner.tuning.sweep: sweep files, run specs, execution (local and Dask), resume,
interruption, ranking and the outputs. Tiny sweeps on the shortest scenario."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import pickle
import re
import shutil
from pathlib import Path
from typing import Any

import pytest
import yaml
from PIL import Image

from planner.config.params import Params, from_yaml, get_value, with_values
from planner.errors import HybridPlannerError, ParameterError
from planner.tuning.sweep import (
    DEFAULT_RANK_BY,
    ProgressReporter,
    RunLog,
    Sweep,
    SweepError,
    add_cli,
    execute,
    format_summary_md,
    load_sweep,
    marginal,
    parse_sweep,
    resolve_param_name,
    run_columns,
    run_one,
    sample_combos,
    small_sweep_around,
    summarize,
)

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "maps" / "scenarios"
WALL_GOAL = SCENARIOS / "wall_goal.yaml"
SEED_EXAMPLE = ROOT / "maps" / "sweeps" / "seed_example.yaml"
#: Short runs: the wall_goal robot needs ~19 s of simulated time, so most time out.
FAST = {"sim_robot": {"time_limit": 4.0, "time_limit_factor": 0.0}}


def sweep_data(**kw: Any) -> dict[str, Any]:
    d: dict[str, Any] = {
        "name": "tiny",
        "scenarios": [str(WALL_GOAL)],
        "repeats": 2,
        "grid": {"att_gain": [1.0, 2.0]},
        "base_params": FAST,
    }
    d.update(kw)
    return {k: v for k, v in d.items() if v is not None}


def make(tmp: Path, **kw: Any) -> Sweep:
    p = tmp / "sweep.yaml"
    p.write_text(yaml.safe_dump(sweep_data(**kw)), encoding="utf-8")
    return load_sweep(p)


def error_of(tmp: Path, **kw: Any) -> str:
    with pytest.raises(HybridPlannerError) as exc:
        make(tmp, **kw)
    return str(exc.value)


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


# ------------------------------------------------------------------------------ sweep files


def test_grid_expands_in_order_with_seeds(tmp_path: Path) -> None:
    sw = make(tmp_path, grid={"apf_local.att_gain": [1.0, 2.0], "rep_gain": [4, 8, 12]})
    assert sw.swept == ("apf_local.att_gain", "apf_local.rep_gain")
    assert [dict(c) for c in sw.combos] == [
        {"apf_local.att_gain": a, "apf_local.rep_gain": r}
        for a in (1.0, 2.0)
        for r in (4.0, 8.0, 12.0)
    ]
    assert all(isinstance(v, float) for c in sw.combos for _, v in c)  # ints coerced
    runs = sw.runs()
    assert len(runs) == sw.total_runs == 6 * 1 * 2
    assert [(r.combo, r.seed) for r in runs[:4]] == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert [r.index for r in runs] == list(range(12))
    assert len({r.key for r in runs}) == 12
    assert runs[0].scenario == "wall_goal"
    # keys are stable across loads, and change with the parameters
    again = make(tmp_path, grid={"apf_local.att_gain": [1.0, 2.0], "rep_gain": [4, 8, 12]})
    assert [r.key for r in again.runs()] == [r.key for r in runs]
    other = make(tmp_path, grid={"apf_local.att_gain": [1.0, 2.0], "rep_gain": [4, 8, 13]})
    assert other.runs()[0].key == runs[0].key
    assert other.runs()[-1].key != runs[-1].key


def test_relative_scenarios_and_defaults(tmp_path: Path) -> None:
    sub = tmp_path / "sweeps"
    sub.mkdir()
    shutil.copytree(SCENARIOS.parent, tmp_path / "maps", ignore=shutil.ignore_patterns("sweeps"))
    (sub / "s.yaml").write_text(
        "scenarios: ../maps/scenarios/wall_goal.yaml\ngrid: {rho0: 0.4}\n", encoding="utf-8"
    )
    sw = load_sweep(sub / "s.yaml")
    assert sw.name == "s" and sw.repeats == 1 and sw.rank_by == DEFAULT_RANK_BY
    assert sw.scenarios == ((tmp_path / "maps/scenarios/wall_goal.yaml").resolve(),)
    assert sw.combos == ((("apf_local.rho0", 0.4),),)


def test_names_resolve_like_set_or_explain() -> None:
    assert resolve_param_name("att_gain") == "apf_local.att_gain"
    assert resolve_param_name("apf_local.att_gain") == "apf_local.att_gain"
    assert resolve_param_name("local_planner.att_gain") == "apf_local.att_gain"  # alias
    assert resolve_param_name("astar_global.weight") == "astar_global.weight"
    assert resolve_param_name("max_v") == "apf_local.max_vel_x"  # an old key
    with pytest.raises(SweepError, match=r"did you mean 'apf_local.att_gain'"):
        resolve_param_name("att_gian")
    with pytest.raises(SweepError, match=r"did you mean 'apf_local.rho0'"):
        resolve_param_name("local_planer.rho0")
    with pytest.raises(SweepError, match=r"controller_frequency"):
        resolve_param_name("dt")


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"grdi": {"att_gain": [1.0]}}, "key 'grdi': unknown key (did you mean 'grid'?)"),
        ({"grid": {"att_gian": [1.0]}}, "key 'grid.att_gian': unknown parameter"),
        ({"grid": {"rep_gain": [-1.0]}}, "key 'grid.rep_gain'"),
        ({"grid": {"rep_gain": ["lots"]}}, "must be a number"),
        ({"grid": {"rep_gain": [1.0, 1.0]}}, "listed twice"),
        ({"grid": {"att_gain": [1.0], "apf_local.att_gain": [2.0]}}, "listed twice"),
        ({"grid": {"seed": [1, 2]}}, "use 'repeats'"),
        ({"grid": {}}, "key 'grid'"),
        ({"grid": None, "sample": None}, "exactly one of 'grid' or 'sample'"),
        ({"sample": {"n": 2, "ranges": {"rho0": [0.3, 0.5]}}}, "exactly one"),
        ({"scenarios": None}, "key 'scenarios': missing"),
        ({"scenarios": ["nope.yaml"]}, "key 'scenarios'"),
        ({"repeats": 0}, "key 'repeats'"),
        ({"rank_by": ["-succes_rate"]}, "did you mean 'success_rate'"),
        ({"base_params": {"apf_local": {"att_gian": 1.0}}}, "key 'base_params'"),
        # valid values alone, invalid together: the combination is named
        ({"grid": {"max_speed": [0.2, 0.3]}}, "combination 1 (max_speed=0.3)"),
    ],
)
def test_bad_sweep_files_name_the_key(tmp_path: Path, kw: dict[str, Any], needle: str) -> None:
    msg = error_of(tmp_path, **kw)
    assert needle in msg
    assert str(tmp_path / "sweep.yaml") in msg


def test_bad_yaml_and_missing_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("grid: [1, 2\n", encoding="utf-8")
    with pytest.raises(SweepError, match="not valid YAML"):
        load_sweep(bad)
    with pytest.raises(SweepError, match="no such sweep file"):
        load_sweep(tmp_path / "missing.yaml")
    with pytest.raises(SweepError, match="must be a mapping"):
        parse_sweep([1, 2], source="x", base_dir=tmp_path)
    assert issubclass(SweepError, HybridPlannerError)


def test_sample_mode_is_reproducible_and_in_range(tmp_path: Path) -> None:
    ranges = {"att_gain": [0.5, 3.0], "max_stuck_replans": [2, 9]}
    a = make(tmp_path, grid=None, sample={"n": 12, "seed": 3, "ranges": ranges})
    b = make(tmp_path, grid=None, sample={"n": 12, "seed": 3, "ranges": ranges})
    c = make(tmp_path, grid=None, sample={"n": 12, "seed": 4, "ranges": ranges})
    assert a.combos == b.combos and a.combos != c.combos
    assert a.swept == ("apf_local.att_gain", "apf_local.max_stuck_replans")
    assert len(a.combos) == 12
    for combo in a.combos:
        gain, replans = dict(combo).values()
        assert 0.5 <= gain <= 3.0 and isinstance(gain, float)
        assert 2 <= replans <= 9 and isinstance(replans, int)
    assert sample_combos({"apf_local.rho0": (0.3, 0.3)}, 2, 0) == (
        (("apf_local.rho0", 0.3),),
        (("apf_local.rho0", 0.3),),
    )
    msg = error_of(tmp_path, grid=None, sample={"n": 2, "ranges": {"use_pid": [0, 1]}})
    assert "not numeric" in msg
    msg = error_of(tmp_path, grid=None, sample={"n": 2, "ranges": {"rho0": [0.5, 0.3]}})
    assert "key 'sample.ranges.rho0'" in msg
    assert "sample.count" in error_of(tmp_path, grid=None, sample={"count": 2, "ranges": {}})


def test_seed_example_is_shipped() -> None:
    sw = load_sweep(SEED_EXAMPLE)
    assert len(sw.swept) == 5 and sw.repeats == 2
    assert {p.rsplit(".", 1)[1] for p in sw.swept} == {
        "att_gain",
        "rep_gain",
        "rho0",
        "lookahead",
        "weight",
    }
    # the seed's five scenarios (later bundled ones show other features)
    seed_five = {"house", "u_trap", "wall_goal", "corridor", "dynamic_corridor"}
    assert {p.name for p in sw.scenarios} == {f"{n}.yaml" for n in seed_five}
    assert seed_five <= {p.stem for p in SCENARIOS.glob("*.yaml")}
    assert all(2 <= len({dict(c)[p] for c in sw.combos}) <= 3 for p in sw.swept)
    for p in sw.swept:  # the defaults are among the values
        assert get_value(Params(), p) in {dict(c)[p] for c in sw.combos}


# ------------------------------------------------------------------------------ one run


def test_run_one_is_deterministic_and_picklable(tmp_path: Path) -> None:
    sweep = make(tmp_path)
    spec = sweep.runs()[1]
    assert pickle.loads(pickle.dumps(spec)) == spec
    scenario = pickle.loads(pickle.dumps(sweep.scenario(0)))  # sent to Dask workers
    assert scenario.name == "wall_goal" and scenario.params == sweep.scenario(0).params
    assert pickle.loads(pickle.dumps(run_one)) is run_one
    a, b = run_one(spec), run_one(spec)
    a.pop("wall_time")
    b.pop("wall_time")
    assert a == b
    assert a["key"] == spec.key and a["seed"] == 1 and a["apf_local.att_gain"] == 1.0
    assert a["status"] == "timeout" and a["sim_time"] == pytest.approx(4.0)
    assert set(a) | {"wall_time"} == set(run_columns(sweep))
    c = run_one(spec, scenario)
    assert c["status"] == a["status"] and c["distance"] == a["distance"]


def test_run_one_records_a_failing_run(tmp_path: Path) -> None:
    spec = make(tmp_path).runs()[0]
    bad = dataclasses.replace(spec, overrides=(("apf_local.rho0", 5.0),))  # > range_max
    row = run_one(bad)
    assert row["status"] == "error" and row["success"] is False
    assert "ParameterError" in row["message"] and "rho0" in row["message"]


# ------------------------------------------------------------------------------ execution


@pytest.fixture(scope="module")
def executed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Sweep, Any, Path]:
    tmp = tmp_path_factory.mktemp("sweep")
    # time_limit 25 s: at 0.25 m/s the robot reaches the goal (~19 s), at 0.1 m/s it cannot.
    sw = make(
        tmp,
        grid={"max_speed": [0.1, 0.25]},
        repeats=1,
        base_params={"sim_robot": {"time_limit": 25.0, "time_limit_factor": 0.0}},
    )
    out = tmp / "out"
    stream = io.StringIO()
    result = execute(sw, out_dir=out, workers=2, progress=stream)
    return sw, result, out


@pytest.mark.slow
def test_local_execution_writes_every_output(executed: tuple[Sweep, Any, Path]) -> None:
    sw, result, out = executed
    assert (result.total, result.executed, result.resumed) == (2, 2, 0)
    assert not result.interrupted
    rows = read_csv(out / "runs.csv")
    assert list(rows[0]) == run_columns(sw)
    assert sorted(r["key"] for r in rows) == sorted(s.key for s in sw.runs())
    best = result.summary[0]
    assert best["params"] == {"apf_local.max_speed": 0.25}
    assert best["success_rate"] == 1.0 and result.summary[1]["success_rate"] == 0.0
    md = (out / "summary.md").read_text(encoding="utf-8")
    assert "| rank | combo | max_speed |" in md and "| 1 | 1 | 0.25 | 1 | 100% |" in md
    with Image.open(out / "plot.png") as img:
        assert img.format == "PNG" and img.width >= 300 and img.height >= 200
    # best.yaml is the file a robot loads: the winner's values, no simulation settings
    loaded = from_yaml((out / "best.yaml").read_bytes())
    winner = sw.combo_params(best["combo"])
    assert winner.simulation.time_limit == 25.0
    assert loaded == dataclasses.replace(
        winner, simulation=Params().simulation, laser=Params().laser
    )
    assert loaded == with_values(Params(), {"apf_local.max_speed": 0.25})
    best_text = (out / "best.yaml").read_text(encoding="utf-8")
    assert not re.search(r"^simulation:", best_text, re.M)  # no simulation block
    assert "time_limit" not in best_text and "seed:" not in best_text


def test_resume_runs_nothing_new(executed: tuple[Sweep, Any, Path], tmp_path: Path) -> None:
    sw, first, out = executed
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    before = (copy / "runs.csv").read_bytes()
    again = execute(sw, out_dir=copy, progress=None)
    assert (again.executed, again.resumed, again.dropped) == (0, 2, 0)
    assert (copy / "runs.csv").read_bytes() == before
    assert [r["key"] for r in again.rows] == [r["key"] for r in first.rows]
    assert again.summary[0]["combo"] == first.summary[0]["combo"]


@pytest.mark.slow
def test_truncated_last_line_is_dropped(executed: tuple[Sweep, Any, Path], tmp_path: Path) -> None:
    sw, _, out = executed
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    data = (copy / "runs.csv").read_bytes()
    (copy / "runs.csv").write_bytes(data[:-25])  # a hard kill mid-line
    again = execute(sw, out_dir=copy, workers=1, progress=None)
    assert (again.executed, again.resumed, again.dropped) == (1, 1, 1)
    rows = read_csv(copy / "runs.csv")
    assert len(rows) == 2 and all(len(r) == len(run_columns(sw)) for r in rows)
    assert all(r["wall_time"] for r in rows)
    assert (copy / "runs.csv").read_bytes().endswith(b"\n")


def test_runs_csv_of_another_sweep_is_refused(tmp_path: Path) -> None:
    sw = make(tmp_path)
    (tmp_path / "runs.csv").write_text("key,combo,other\n", encoding="utf-8")
    with pytest.raises(SweepError, match="another sweep"):
        execute(sw, out_dir=tmp_path, progress=None)


def test_runlog_round_trips_rows(tmp_path: Path) -> None:
    sw = make(tmp_path)
    spec = sw.runs()[0]
    row = run_one(spec)
    log = RunLog(tmp_path / "runs.csv", run_columns(sw))
    log.append(row)
    log.close()
    back = RunLog(tmp_path / "runs.csv", run_columns(sw))
    back.close()
    assert back.rows == {spec.key: row}


@pytest.mark.slow
def test_interrupt_keeps_finished_runs_and_resumes(tmp_path: Path) -> None:
    sw = make(tmp_path, grid={"att_gain": [1.0, 1.5, 2.0]})
    out = tmp_path / "out"
    seen: list[str] = []

    def stop_after_first(row: dict[str, Any]) -> None:
        seen.append(row["key"])
        raise KeyboardInterrupt

    result = execute(sw, out_dir=out, workers=1, progress=None, on_row=stop_after_first)
    assert result.interrupted
    assert 1 <= result.executed < result.total == 6
    kept = {r["key"] for r in read_csv(out / "runs.csv")}
    assert seen[0] in kept and len(kept) == result.executed
    assert "Interrupted" in (out / "summary.md").read_text(encoding="utf-8")
    assert (out / "best.yaml").is_file()
    rest = execute(sw, out_dir=out, workers=1, progress=None)
    assert not rest.interrupted
    assert rest.resumed == result.executed and rest.executed == 6 - result.executed
    assert len(read_csv(out / "runs.csv")) == 6


@pytest.mark.slow
def test_dask_cluster_gives_the_same_rows(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    sw = make(tmp_path)
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        protocol="tcp://",
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=40,
    ) as cluster:

        def stop(row: dict[str, Any]) -> None:
            raise KeyboardInterrupt

        address = cluster.scheduler_address
        out = tmp_path / "dask"
        first = execute(sw, out_dir=out, scheduler=address, progress=None, on_row=stop)
        assert first.interrupted and 1 <= first.executed < 4
        result = execute(sw, out_dir=out, scheduler=address, progress=None)
    assert result.resumed == first.executed and result.executed == 4 - first.executed
    assert len(result.rows) == 4
    local = {r["key"]: r for r in (run_one(s) for s in sw.runs())}
    for row in result.rows:
        a, b = dict(row), dict(local[row["key"]])
        a.pop("wall_time")
        b.pop("wall_time")
        assert a == b
    assert (tmp_path / "dask" / "best.yaml").is_file()


def test_bad_scheduler_and_workers(tmp_path: Path) -> None:
    sw = make(tmp_path)
    with pytest.raises(SweepError, match="at least 1"):
        execute(sw, out_dir=tmp_path / "o", workers=0, progress=None)
    with pytest.raises(SweepError, match="does not apply"):
        execute(sw, out_dir=tmp_path / "o", workers=2, scheduler="tcp://127.0.0.1:1")


# ------------------------------------------------------------------------------ summary


def _row(combo: int, success: bool, t: float | None, clear: float, scenario: str = "a") -> Any:
    return {
        "key": f"{combo}-{scenario}-{t}",
        "combo": combo,
        "scenario": scenario,
        "seed": 0,
        "x.p": combo,
        "status": "reached" if success else "timeout",
        "success": success,
        "time_to_goal": t,
        "sim_time": t or 10.0,
        "distance": 1.0,
        "path_length": 1.0,
        "path_ratio": 1.0,
        "min_clearance": clear,
        "replans": combo,
        "stuck_events": 0,
        "collisions": 0,
        "oscillation": 0.0,
        "mean_abs_dw": 0.0,
        "message": "",
        "wall_time": 0.1,
    }


def test_ranking_order() -> None:
    rows = [
        _row(0, True, 10.0, 0.2),
        _row(0, False, None, 0.1, "b"),  # 50 %
        _row(1, True, 12.0, 0.3),
        _row(1, True, 12.0, 0.3, "b"),  # 100 %, slow, roomy
        _row(2, True, 9.0, 0.1),
        _row(2, True, 9.0, 0.1, "b"),  # 100 %, fast, tight
        _row(3, False, None, 0.5),
        _row(3, False, None, 0.5, "b"),  # 0 %, no time at all
    ]
    order = [e["combo"] for e in summarize(rows, DEFAULT_RANK_BY, params=["x.p"])]
    assert order == [2, 1, 0, 3]
    order = [e["combo"] for e in summarize(rows, ["-min_clearance_mean"])]
    assert order == [3, 1, 0, 2]
    # undefined (no run reached the goal) sorts last either way
    assert [e["combo"] for e in summarize(rows, ["-time_to_goal_mean"])][-1] == 3
    assert [e["combo"] for e in summarize(rows, ["time_to_goal_mean"])][-1] == 3
    top = summarize(rows, DEFAULT_RANK_BY, params=["x.p"])
    assert [e["rank"] for e in top] == [1, 2, 3, 4]
    assert top[2]["failures"] == {"b": 1} and top[2]["params"] == {"x.p": 0}
    assert top[0]["min_clearance_min"] == 0.1
    md = format_summary_md(top, params=["x.p"], title="T", notes=["n"], limit=2)
    assert md.startswith("# T\n\nn\n\n| rank | combo | p | runs | success |")
    assert "| 1 | 2 | 2 | 2 | 100% | 9.00 |" in md and "(2 more combinations not shown)" in md
    assert "| 3 | 0 |" not in md


def test_marginal_averages_over_other_parameters() -> None:
    rows = [_row(0, True, 1.0, 0.2), _row(0, False, None, 0.4), _row(1, True, 1.0, 0.3)]
    pts = marginal(rows, "x.p")
    assert [p["x"] for p in pts] == [0, 1]
    assert pts[0]["success_rate"] == 0.5 and pts[0]["min_clearance_mean"] == pytest.approx(0.3)
    many = [dict(_row(0, True, 1.0, 0.2), **{"x.p": i / 10}) for i in range(30)]
    assert len(marginal(many, "x.p", max_points=8)) == 8


# ------------------------------------------------------------------------------ progress


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_lines_per_decile_and_in_place_on_tty() -> None:
    clock = iter(float(i) for i in range(1000))
    plain = io.StringIO()
    rep = ProgressReporter(100, stream=plain, label="s", clock=lambda: next(clock))
    for _ in range(100):
        rep.update()
    rep.close()
    lines = plain.getvalue().splitlines()
    assert len(lines) == 10 and "\r" not in plain.getvalue()
    assert lines[-1].startswith("s [####################] 100/100 runs 100%")
    assert "runs/s" in lines[0] and "ETA" in lines[0]
    tty = _Tty()
    rep = ProgressReporter(5, stream=tty, done=2, label="s", clock=lambda: next(clock))
    for _ in range(3):
        rep.update()
    rep.close()
    text = tty.getvalue()
    assert text.count("\r") == 3 and text.count("\n") == 1 and text.endswith("\n")
    assert text.split("\r")[-1].startswith("s [####################] 5/5 runs 100%")


# ------------------------------------------------------------------------------ studio, CLI


def test_small_sweep_around_current_values() -> None:
    p = with_values(Params(), {"apf_local.att_gain": 2.0, "apf_local.max_speed": 0.25})
    sw = small_sweep_around(
        p, WALL_GOAL, names=["att_gain", "max_speed", "use_pid", "heading_ki"], repeats=2
    )
    values = {path: sorted({dict(c)[path] for c in sw.combos}, key=str) for path in sw.swept}
    assert values["apf_local.att_gain"] == [1.6, 2.0, 2.4]
    assert values["apf_local.max_speed"] == [0.2, 0.25]  # 0.3 > apf_local.max_vel_x: left out
    assert values["apf_local.use_pid"] == [False, True]
    assert values["apf_local.heading_ki"] == [0.0, 0.05]  # 0: the slider step, >= min
    assert len(sw.combos) == 3 * 2 * 2 * 2 and sw.repeats == 2
    assert sw.combo_params(0).local_planner.max_speed in (0.2, 0.25)
    with pytest.raises(SweepError):
        small_sweep_around(p, WALL_GOAL, names=[])


@pytest.mark.slow
def test_cli_subcommand(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(
        yaml.safe_dump(sweep_data(grid={"att_gain": [1.5]}, repeats=1)), encoding="utf-8"
    )
    ap = argparse.ArgumentParser(prog="hybrid-planner")
    sub = ap.add_subparsers(dest="command", required=True)
    add_cli(sub)
    args = ap.parse_args(["sweep", str(path), "--workers", "1", "--out", str(tmp_path / "o")])
    assert args.func(args) == 0
    out = capsys.readouterr()
    assert "| rank | combo | att_gain |" in out.out and "wrote" in out.out
    assert "sweep tiny: 1 runs" in out.err
    assert {p.name for p in (tmp_path / "o").iterdir()} >= {
        "runs.csv",
        "summary.md",
        "plot.png",
        "best.yaml",
    }
    args = ap.parse_args(["sweep", str(tmp_path / "none.yaml")])
    with pytest.raises(SweepError):
        args.func(args)


def test_parameter_error_is_a_hybrid_planner_error() -> None:
    assert issubclass(ParameterError, HybridPlannerError)


# ------------------------------------------------------------------------------ issue 16


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"grid": "ten_by_ten"}, "10,000,000,000 combinations"),
        ({"repeats": 100_000_000}, "100,000,000 repeats"),
        (
            {"grid": None, "sample": {"n": 1_000_000_000, "ranges": {"att_gain": [1, 2]}}},
            "1,000,000,000 combinations",
        ),
    ],
)
def test_huge_sweeps_are_counted_and_refused_before_building(
    tmp_path: Path, kw: dict[str, Any], needle: str
) -> None:
    if kw.get("grid") == "ten_by_ten":  # 10 parameters x 10 values: 10^10 combinations
        kw = {"grid": _ten_by_ten()}
    msg = error_of(tmp_path, **kw)
    assert needle in msg and "more than" in msg


def _ten_by_ten() -> dict[str, list[float]]:
    from planner.config.params import iter_params

    grid: dict[str, list[float]] = {}
    for info in iter_params():
        s = info.spec
        if s.kind is float and s.choices is None and s.min is not None and s.max is not None:
            if s.max > s.min:
                grid[info.path] = [s.min + (s.max - s.min) * (i + 1) / 11 for i in range(10)]
        if len(grid) == 10:
            return grid
    raise AssertionError("fewer than 10 bounded float parameters")


def test_large_sweep_needs_yes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from planner.cli.main import main
    from planner.tuning.spec import MAX_RUNS

    p = tmp_path / "big.yaml"
    p.write_text(yaml.safe_dump(sweep_data(repeats=MAX_RUNS)), encoding="utf-8")
    assert main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "pass --yes" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()
    parse_sweep(sweep_data(repeats=3), source="s", base_dir=tmp_path, max_runs=6)
    with pytest.raises(SweepError, match="pass --yes"):
        parse_sweep(sweep_data(repeats=4), source="s", base_dir=tmp_path, max_runs=6)
    args = argparse.Namespace(yes=True)
    assert args.yes  # the option exists on the command:
    ap = argparse.ArgumentParser()
    add_cli(ap.add_subparsers())
    assert ap.parse_args(["sweep", "x.yaml", "--yes"]).yes is True


@pytest.mark.parametrize("name", ["../../../x", "a/b", "/abs", ".hidden", "..", "", "x" * 101])
def test_sweep_name_must_be_a_plain_file_name(tmp_path: Path, name: str) -> None:
    msg = error_of(tmp_path, name=name) if name else error_of(tmp_path, name=" ")
    assert "key 'name'" in msg and "plain file name" in msg


def test_combination_is_validated_on_the_scenario_parameters(tmp_path: Path) -> None:
    """A scenario that raises apf_local.max_vel_x lets the grid use the higher max_speed, as
    ``run`` of that scenario with the value does; best.yaml says where its values come from."""
    sc = tmp_path / "fast.yaml"
    text = WALL_GOAL.read_text(encoding="utf-8")
    data = yaml.safe_load(text)
    data["map"] = str((WALL_GOAL.parent / data["map"]).resolve())
    data.setdefault("params", {}).setdefault("apf_local", {})["max_vel_x"] = 0.5
    sc.write_text(yaml.safe_dump(data), encoding="utf-8")
    sw = make(tmp_path, scenarios=[str(sc)], grid={"apf_local.max_speed": [0.5]}, repeats=1)
    assert len(sw.runs()) == 1
    params, origin = sw.best_params(0)
    assert get_value(params, "apf_local.max_speed") == 0.5
    assert "fast" in origin or "scenario" in origin
    # on a scenario that does not raise it, the combination is still refused, named
    msg = error_of(tmp_path, grid={"apf_local.max_speed": [0.5]})
    assert "combination 0" in msg and "max_speed" in msg


@pytest.mark.slow  # the silent server costs the 3 s probe timeout
def test_bad_scheduler_address_fails_fast_and_creates_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import socket

    from planner.cli.main import main

    pytest.importorskip("distributed")
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(sweep_data()), encoding="utf-8")
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        free_port = s.getsockname()[1]
    silent = socket.socket()  # accepts and says nothing: not a Dask scheduler
    silent.bind(("127.0.0.1", 0))
    silent.listen(4)
    silent_port = silent.getsockname()[1]
    cases = (
        ("bogus", "expected tcp://HOST:PORT"),
        ("tcp://127.0.0.1:notaport", "expected tcp://HOST:PORT"),
        ("http://127.0.0.1:8786", "expected tcp://HOST:PORT"),
        (f"tcp://127.0.0.1:{free_port}", "cannot connect"),
        (f"tcp://127.0.0.1:{silent_port}", "does not answer as a Dask scheduler"),
    )
    with silent:
        _check_scheduler_cases(main, p, tmp_path, capsys, cases)


def _check_scheduler_cases(main: Any, p: Path, tmp_path: Path, capsys: Any, cases: Any) -> None:
    import time

    for address, needle in cases:
        out = tmp_path / "never"
        t0 = time.monotonic()
        rc = main(["sweep", str(p), "--scheduler", address, "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 2 and time.monotonic() - t0 < 10, address
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and needle in lines[0], err
        assert "Traceback" not in err and not out.exists()


def _children_map() -> dict[int, list[int]]:
    kids: dict[int, list[int]] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_bytes()
        except OSError:
            continue
        ppid = int(stat.rsplit(b")", 1)[1].split()[1])
        kids.setdefault(ppid, []).append(int(d.name))
    return kids


def _descendants(pid: int) -> set[int]:
    kids, out, todo = _children_map(), set(), [pid]
    while todo:
        for c in kids.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out


def _alive(pid: int) -> bool:
    from planner.tuning.execution import _process_gone

    return not _process_gone(pid)


def _start_sweep(tmp_path: Path) -> tuple[Any, Path, set[int]]:
    """A real ``hybrid-planner sweep`` subprocess (2 workers, a few hundred short runs) once
    it has written its first row; returns it, its output folder and its processes."""
    import os
    import subprocess
    import sys
    import time

    p = tmp_path / "long.yaml"
    p.write_text(yaml.safe_dump(sweep_data(repeats=150)), encoding="utf-8")
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "planner.cli.main", "sweep", str(p), "--workers", "2"]
        + ["--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    deadline = time.monotonic() + 60
    procs: set[int] = set()
    while time.monotonic() < deadline:
        procs |= _descendants(proc.pid)
        csv_path = out / "runs.csv"
        if csv_path.is_file() and csv_path.read_text(encoding="utf-8").count("\n") >= 3:
            procs |= _descendants(proc.pid)
            if len(procs) >= 4:  # resource tracker, forkserver, two workers
                return proc, out, procs
        if proc.poll() is not None:
            break
        time.sleep(0.1)
    os.killpg(proc.pid, 9)
    raise AssertionError(f"the sweep did not start: {proc.communicate()}")


def _wait_all_gone(pids: set[int], timeout: float = 15.0) -> set[int]:
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        left = {p for p in pids if _alive(p)}
        if not left:
            return left
        time.sleep(0.1)
    return {p for p in pids if _alive(p)}


def _cleanup(proc: Any, pids: set[int]) -> None:
    import os
    import signal

    for pid in [proc.pid, *pids]:  # only the processes this test started
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.communicate(timeout=10)  # reaps it and closes its pipes


@pytest.mark.slow
def test_sigkill_of_a_sweep_leaves_no_process(tmp_path: Path) -> None:
    import signal

    proc, out, procs = _start_sweep(tmp_path)
    try:
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=10)
        assert proc.returncode == -signal.SIGKILL
        assert _wait_all_gone(procs) == set()
    finally:
        _cleanup(proc, procs)


@pytest.mark.slow
def test_sigterm_of_a_sweep_keeps_the_runs_and_writes_the_summary(tmp_path: Path) -> None:
    import signal

    proc, out, procs = _start_sweep(tmp_path)
    try:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 143, err
        assert b"terminated: re-run the same command to resume" in err
        assert b"Traceback" not in err
        summary = (out / "summary.md").read_text(encoding="utf-8")
        assert "Interrupted" in summary
        rows = read_csv(out / "runs.csv")
        assert 1 <= len(rows) < 300
        assert _wait_all_gone(procs) == set()
    finally:
        _cleanup(proc, procs)


def test_repeats_keep_seeds_within_the_seed_bound(tmp_path: Path) -> None:
    with pytest.raises(HybridPlannerError, match="would use seeds above") as exc:
        make(
            tmp_path,
            grid={"apf_local.att_gain": [1.0]},
            base_params={"simulation": {"seed": 2**31 - 1}},
        ).runs()  # refused when the sweep is loaded, before any run
    assert "\n" not in str(exc.value) and "wall_goal" in str(exc.value)

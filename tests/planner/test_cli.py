"""Tests for planner.cli: the plan / run / params / bench sim / ros launch subcommands and their
errors."""

from __future__ import annotations

import json
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from planner.cli.main import main
from planner.config.params import Params, from_yaml, with_value

ROOT = Path(__file__).resolve().parents[2]
WALL_GOAL = "maps/scenarios/wall_goal.yaml"
RUN_KEYS = {
    "status",
    "time_to_goal",
    "distance",
    "path_length",
    "min_clearance",
    "replans",
    "stuck_events",
    "collisions",
}


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch: pytest.MonkeyPatch) -> None:
    """Relative paths as in the README (``maps/house.yaml``)."""
    monkeypatch.chdir(ROOT)


def one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    assert "Traceback" not in err
    return lines[0]


# -------------------------------------------------------------------------------------- plan


def test_plan_writes_json_and_csv(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    js, csv = tmp_path / "plan.json", tmp_path / "plan.csv"
    argv = ["plan", "maps/house.yaml", "--start", "-3.8,-0.4", "--goal", "3.3,-1.8"]
    rc = main([*argv, "--json", str(js), "--csv", str(csv)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "length" in out and "expansions" in out
    data = json.loads(js.read_text())
    assert data["length"] > 7.1  # at least the straight-line distance
    path = data["path"]
    assert len(path) >= 2
    assert path[0] == pytest.approx([-3.8, -0.4])
    assert path[-1] == pytest.approx([3.3, -1.8])
    assert data["start"] == [-3.8, -0.4] and data["goal"] == [3.3, -1.8]
    lines = csv.read_text().splitlines()
    assert lines[0].replace(" ", "") == "x,y"
    rows = [tuple(float(v) for v in ln.split(",")) for ln in lines[1:] if ln]
    assert len(rows) == len(path)
    assert rows[0] == pytest.approx((-3.8, -0.4))
    assert f"length     {data['length']:.3f} m" in out


def test_plan_goal_outside_the_map(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["plan", "maps/house.yaml", "--start", "-3.8,-0.4", "--goal", "30,-1.8"])
    assert rc == 2
    captured = capsys.readouterr()
    line = one_error_line(captured.err)
    assert "goal" in line and "outside the map" in line and "30.000" in line


def test_plan_missing_map(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["plan", "maps/nope.yaml", "--start", "0,0", "--goal", "1,1"])
    assert rc == 2
    line = one_error_line(capsys.readouterr().err)
    assert "nope.yaml" in line


def test_plan_goal_in_a_wall(capsys: pytest.CaptureFixture[str]) -> None:
    # the house's outer wall at the bottom-left corner
    rc = main(["plan", "maps/house.yaml", "--start", "-3.8,-0.4", "--goal", "-4.95,-3.95"])
    assert rc == 2
    line = one_error_line(capsys.readouterr().err)
    assert "goal" in line and "occupied" in line


def test_plan_with_a_set(tmp_path: Path) -> None:
    js = tmp_path / "p.json"
    argv = ["plan", "maps/house.yaml", "--start", "-3.8,-0.4", "--goal", "3.3,-1.8"]
    assert main([*argv, "--set", "astar_global.weight=1.0", "--json", str(js)]) == 0
    assert json.loads(js.read_text())["length"] > 7.1


# --------------------------------------------------------------------------------------- run


def test_run_writes_the_metrics(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    js = tmp_path / "run.json"
    rc = main(["run", WALL_GOAL, "--json", str(js)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "run 1/1 seed 0: reached" in out
    data = json.loads(js.read_text())
    assert RUN_KEYS <= set(data)
    assert data["status"] == "reached"
    assert data["scenario"] == "wall_goal"
    assert data["time_to_goal"] > 0 and data["distance"] > 4.0
    assert data["path_length"] > 4.0 and data["min_clearance"] > 0
    assert data["collisions"] == 0
    assert len(data["runs"]) == 1 and data["runs"][0]["status"] == "reached"
    assert "aggregate" not in data


def test_run_repeat_adds_the_aggregate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    js = tmp_path / "run.json"
    rc = main(["run", WALL_GOAL, "--repeat", "2", "--json", str(js)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "seed 0" in out and "seed 1" in out and "aggregate over 2 runs" in out
    data = json.loads(js.read_text())
    assert RUN_KEYS <= set(data)
    assert len(data["runs"]) == 2
    agg = data["aggregate"]
    assert agg["runs"] == 2 and agg["success_rate"] == 1.0
    assert agg["time_to_goal_mean"] > 0
    assert agg["statuses"] == {"reached": 2}


def test_run_failure_exit_code(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    js = tmp_path / "run.json"
    rc = main(
        [
            "run",
            WALL_GOAL,
            "--set",
            "simulation.time_limit=1",
            "--set",
            "simulation.time_limit_factor=0",
            "--json",
            str(js),
        ]
    )
    assert rc == 1
    data = json.loads(js.read_text())
    assert data["status"] == "timeout" and data["time_to_goal"] is None
    out = capsys.readouterr().out
    assert "timeout" in out and "not reached, " in out and " m short" in out


def test_run_on_a_bare_map() -> None:
    assert main(["run", "maps/wall_goal.yaml", "--set", "simulation.time_limit=2"]) in (0, 1)


def test_run_unknown_set_key(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["run", WALL_GOAL, "--set", "local_planner.att_gian=2"])
    assert rc == 2
    line = one_error_line(capsys.readouterr().err)
    # suggested under its one user-facing name, node.key (section.key is an alias)
    assert "did you mean 'apf_local.att_gain'" in line and "'local_planner.att_gian'" in line


def test_run_bad_set_syntax_and_value(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", WALL_GOAL, "--set", "apf_local.att_gain"]) == 2
    assert "section.key=value" in one_error_line(capsys.readouterr().err)
    assert main(["run", WALL_GOAL, "--set", "apf_local.att_gain=lots"]) == 2
    assert "apf_local.att_gain" in one_error_line(capsys.readouterr().err)


def test_run_repeat_must_be_positive(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", WALL_GOAL, "--repeat", "0"]) == 2
    one_error_line(capsys.readouterr().err)


def test_run_repeat_seeds_stay_within_the_seed_bound(capsys: pytest.CaptureFixture[str]) -> None:
    top = 2**31 - 1
    assert main(["run", WALL_GOAL, "--set", f"simulation.seed={top}", "--repeat", "2"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "--repeat 2" in line and "simulation.seed" in line


def test_run_bad_scenario(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("map: ../maps/house.yaml\nstart: [0, 0]\ngaol: [1, 1]\n")
    assert main(["run", str(bad)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "did you mean 'goal'" in line


# ------------------------------------------------------------------------------------ params


@pytest.mark.parametrize("layout", ["ros1", "ros2"])
def test_params_output_parses(layout: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["params", "--layout", layout]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# Hybrid Planner Studio parameters")
    if layout == "ros2":
        assert "ros__parameters:" in out
    assert from_yaml(out) == Params()


def test_params_with_set_and_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["params", "--layout", "ros2", "--set", "apf_local.att_gain=2"]) == 0
    out = capsys.readouterr().out
    assert "att_gain: 2.0" in out
    expected = with_value(Params(), "apf_local.att_gain", 2.0)
    assert from_yaml(out) == expected
    f = tmp_path / "in.yaml"
    f.write_text(out)
    dest = tmp_path / "out.yaml"
    assert main(["params", str(f), "--set", "apf_local.max_vel_theta=2.0", "--out", str(dest)]) == 0
    assert from_yaml(dest.read_text()) == with_value(expected, "apf_local.max_vel_theta", 2.0)


def test_params_bad_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text("apf_local:\n  att_gian: 1.0\n")
    assert main(["params", str(f)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "bad.yaml" in line and "did you mean 'apf_local.att_gain'" in line
    f.write_text("apf_local: [1, 2\n")
    assert main(["params", str(f)]) == 2
    assert "not valid YAML" in one_error_line(capsys.readouterr().err)


def test_params_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["params", "--table"]) == 0
    out = capsys.readouterr().out
    assert "`apf_local.att_gain`" in out and out.startswith("| parameter |")


# ------------------------------------------------------------------------------------- bench


def test_bench_sim(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    js = tmp_path / "bench.json"
    rc = main(["bench", "sim", WALL_GOAL, "--no-large", "--repeat", "1", "--json", str(js)])
    assert rc == 0
    data = json.loads(js.read_text())
    assert data["steps_per_second"] > 0
    assert data["real_time_factor"] > 0
    assert data["control_hz"] == pytest.approx(20.0)
    # the interpreter the figures are of
    assert data["python"] == {"version": platform.python_version(), "executable": sys.executable}
    assert len(data["results"]) == 1
    r = data["results"][0]
    assert r["name"] == "wall_goal" and r["status"] == "reached"
    assert r["steps_per_second"] == pytest.approx(data["steps_per_second"])
    assert r["repeats"] == 1 and len(r["wall_times"]) == 1
    assert r["steps_per_second"] == pytest.approx(r["steps"] / r["wall_times"][0])
    assert r["real_time_factor"] == pytest.approx(r["sim_time"] / r["wall_times"][0])
    for block, key in (("whole_step", "steps_per_second"), ("laser", "scans_per_second")):
        spread = r[block][key]
        assert 0 < spread["min"] <= spread["median"] <= spread["max"]
    assert r["whole_step"]["steps_per_cpu_second"]["median"] > 0
    laser = r["laser"]
    assert laser["scans_per_cpu_second"]["median"] > 0
    assert laser["beams"] == 360 and data["laser_scans_per_second"] > 0
    assert laser["real_time_factor"]["median"] == pytest.approx(
        laser["scans_per_second"]["median"] * 0.05
    )
    ref = laser["reference_scans_per_second"]["median"]
    assert laser["speedup_vs_reference"] == pytest.approx(laser["scans_per_second"]["median"] / ref)
    out = capsys.readouterr().out
    assert "steps/s" in out and "scans/s" in out and "the cell walk" in out
    assert f"Python {platform.python_version()} ({sys.executable})" in out
    # the presets and overrides of run apply
    js2 = tmp_path / "b2.json"
    argv = ["bench", "sim", WALL_GOAL, "--no-large", "--repeat", "1", "--sensor", "ust_10"]
    assert main([*argv, "--set", "simulation.num_beams=541", "--json", str(js2)]) == 0
    assert json.loads(js2.read_text())["results"][0]["laser"]["beams"] == 541


def test_bench_sim_with_a_polygon_footprint(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    js = tmp_path / "bench.json"
    rect = "[[0.041, 0.105], [-0.105, 0.105], [-0.105, -0.105], [0.041, -0.105]]"
    argv = ["bench", "sim", WALL_GOAL, "--no-large", "--repeat", "1", "--footprint", rect]
    assert main([*argv, "--json", str(js)]) == 0
    data = json.loads(js.read_text())
    names = [r["name"] for r in data["results"]]
    assert names == ["wall_goal", "wall_goal+footprint"]
    assert data["results"][1]["status"] == "reached"
    ratio = data["results"][1]["steps_per_second"] / data["results"][0]["steps_per_second"]
    assert data["footprint_speed_ratio"] == pytest.approx(ratio)
    assert "polygon footprint / disc" in capsys.readouterr().out
    assert main([*argv[:-1], "[[0, 1], [1, 0]]"]) == 2
    assert "apf_local.footprint needs at least 3 points" in capsys.readouterr().err


def test_bench_sim_with_the_obstacle_layer(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """``--obstacle-layer`` times the scenario with the layer on right after it as it is and
    reports the real-time factor and the ratio (issue 11's figure, measured directly)."""
    js = tmp_path / "bench.json"
    argv = ["bench", "sim", WALL_GOAL, "--no-large", "--repeat", "1", "--obstacle-layer"]
    assert main([*argv, "--json", str(js)]) == 0
    data = json.loads(js.read_text())
    assert [r["name"] for r in data["results"]] == ["wall_goal", "wall_goal+obstacle_layer"]
    on = data["results"][1]
    assert on["status"] == "reached"
    assert data["obstacle_layer_real_time_factor"] == pytest.approx(on["real_time_factor"])
    ratio = on["steps_per_second"] / data["results"][0]["steps_per_second"]
    assert data["obstacle_layer_speed_ratio"] == pytest.approx(ratio)
    assert data["obstacle_layer_update_frequency"] == 5.0
    assert "obstacle layer on (update_frequency 5 Hz)" in capsys.readouterr().out
    # a scenario with the layer already on is compared against the layer off
    js2 = tmp_path / "b2.json"
    on_argv = [*argv, "--set", "obstacle_layer.use_obstacle_layer=true", "--json", str(js2)]
    assert main(on_argv) == 0
    names = [r["name"] for r in json.loads(js2.read_text())["results"]]
    assert names == ["wall_goal-layer", "wall_goal+obstacle_layer"]


# --------------------------------------------------------------------------------------- ros


def test_ros_launch_options_reach_run_launch(monkeypatch: pytest.MonkeyPatch) -> None:
    import planner.ros1.launch as launch

    seen: dict[str, Any] = {}

    def fake(scenario: str | None = None, **kw: Any) -> int:
        seen.update(kw, scenario=scenario)
        return 7

    monkeypatch.setattr(launch, "run_launch", fake)
    argv = ["ros", "launch", "wall_goal", "--free-port", "--no-goal", "--no-sim"]
    argv += ["--set", "apf_local.att_gain=2", "--real-time-factor", "2", "--record", "r.bag"]
    assert main([*argv, "--duration", "5", "--params", "p.yaml", "--python", "/x/py"]) == 7
    expected = {
        "scenario": "wall_goal",
        "params": "p.yaml",
        "sets": ["apf_local.att_gain=2"],
        "port": 0,
        "publish_goal": False,
        "sim": False,
        "real_time_factor": 2.0,
        "record": "r.bag",
        "duration": 5.0,
        "python": "/x/py",
    }
    # these options reach run_launch unchanged (ros.py may pass further options, e.g. rviz)
    assert {k: seen.get(k, "<missing>") for k in expected} == expected
    assert main(["ros", "launch", "--port", "11399"]) == 7
    assert seen["scenario"] is None and seen["port"] == 11399
    assert seen["publish_goal"] and seen["sim"] and seen["sets"] is None
    assert main(["ros", "launch"]) == 7 and seen["port"] is None


def test_ros_launch_errors_are_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    # both fail before any ROS process starts
    assert main(["ros", "launch", "nope", "--python", sys.executable]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "nope: no such scenario file" in line and "wall_goal" in line
    argv = ["ros", "launch", "house", "--python", sys.executable, "--real-time-factor", "0"]
    assert main(argv) == 2
    assert "--real-time-factor must be positive" in one_error_line(capsys.readouterr().err)


def test_ros_cli_runs_with_dash_m() -> None:
    argv = [sys.executable, "-m", "planner.cli.ros", "launch", "nope", "--python", sys.executable]
    r = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert "nope: no such scenario file" in one_error_line(r.stderr)
    r = subprocess.run([*argv[:3], "launch", "--help"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "usage: hybrid-planner ros launch" in r.stdout
    assert "--free-port" in r.stdout

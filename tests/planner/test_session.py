"""Sessions on any map: the per-goal time limit scaled to the plan, ``run`` / ``sweep``
with ``--params FILE`` (ROS 1 and ROS 2 layouts), and the self-contained session zip (written,
read back, and refused when unsafe)."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import pytest
import yaml

from planner.cli.main import main
from planner.config.params import to_yaml, with_values
from planner.sim.scenario import load_scenario
from planner.sim.session import (
    SessionError,
    load_any,
    read_session,
    read_zip_members,
    session_bytes,
)
from planner.sim.simulator import goal_time_limit

ROOT = Path(__file__).resolve().parents[2]
U_TRAP = ROOT / "maps/scenarios/u_trap.yaml"


def test_time_limit_scales_with_the_plan_and_has_a_floor() -> None:
    sc = load_scenario(U_TRAP)
    p = with_values(
        sc.params,
        {"simulation.time_limit": 20.0, "simulation.time_limit_factor": 3.0},
    )
    v = min(p.robot.max_vel_x, p.local_planner.max_speed)
    assert goal_time_limit(p, 1.0) == 20.0  # the floor
    assert goal_time_limit(p, 100.0) == pytest.approx(3.0 * 100.0 / v)
    off = with_values(p, {"simulation.time_limit_factor": 0.0})
    assert goal_time_limit(off, 100.0) == 20.0


def test_a_new_goal_restarts_the_clock_and_gets_its_own_limit() -> None:
    sc = load_scenario(U_TRAP)
    p = with_values(sc.params, {"simulation.time_limit": 15.0, "simulation.time_limit_factor": 1.0})
    sim = sc.make_simulator(params=p)
    sim.step()
    first = sim.time_limit
    assert first > 15.0  # the ~7 m plan at 0.25 m/s needs more than the floor
    for _ in range(100):
        sim.step()
    t_goal = sim.t
    sim.set_goal((2.0, 3.0))
    for _ in range(3):
        sim.step()
    snap = sim.snapshot
    assert snap.goal_t0 == pytest.approx(t_goal)
    assert snap.time_limit == pytest.approx(15.0)  # a short plan: the floor
    sim.run()
    assert sim.status == "reached"
    m = sim.metrics()
    assert m.time_to_goal is not None and m.time_to_goal < sim.t - t_goal + 1e-9


def test_timeout_says_how_far_short(tmp_path: Path) -> None:
    sc = load_scenario(U_TRAP)
    p = with_values(sc.params, {"simulation.time_limit": 3.0, "simulation.time_limit_factor": 0.0})
    sim = sc.make_simulator(params=p)
    m = sim.run()
    assert m.status == "timeout" and m.time_to_goal is None
    assert m.goal_distance is not None and m.goal_distance > 1.0
    assert f"not reached, {m.goal_distance:.2f} m short" in sim.message


def test_session_round_trip_and_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sc = load_scenario(U_TRAP)
    tuned = with_values(sc.params, {"apf_local.att_gain": 2.25})
    z = tmp_path / "moved" / "u_trap_session.zip"
    z.parent.mkdir()
    z.write_bytes(session_bytes(sc, params=tuned))
    names = zipfile.ZipFile(z).namelist()
    assert names[0] == "scenario.yaml" and "params.yaml" in names and "u_trap.pgm" in names
    back = load_any(z)
    assert back.params == tuned and back.start == sc.start and back.goal == sc.goal
    assert (back.map.grid.data == sc.map.grid.data).all()
    js = tmp_path / "run.json"
    assert main(["run", str(z), "--json", str(js)]) == 0
    assert json.loads(js.read_text())["status"] == "reached"


@pytest.mark.parametrize("layout", ["ros1", "ros2"])
def test_run_with_params_file(tmp_path: Path, layout: str) -> None:
    sc = load_scenario(U_TRAP)
    short = {"simulation.time_limit": 2.0, "simulation.time_limit_factor": 0.0}
    text = to_yaml(with_values(sc.params, short), layout=layout, simulation=True)  # type: ignore[arg-type]
    f = tmp_path / f"tuned_{layout}.yaml"
    f.write_text(text)
    js = tmp_path / "run.json"
    assert main(["run", str(U_TRAP), "--params", str(f), "--json", str(js)]) == 1
    data = json.loads(js.read_text())
    assert data["status"] == "timeout" and data["runs"][0]["sim_time"] == pytest.approx(2.0)


def test_run_with_a_bad_params_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text("apf_local:\n  att_gian: 2\n")
    assert main(["run", str(U_TRAP), "--params", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.yaml" in err[0] and "att_gian" in err[0]


def test_sweep_takes_a_session_zip_and_params(tmp_path: Path) -> None:
    sc = load_scenario(U_TRAP)
    (tmp_path / "s.zip").write_bytes(session_bytes(sc))
    pf = tmp_path / "p.yaml"
    pf.write_text("apf_local:\n  ros__parameters:\n    rep_gain: 9.0\n")
    sw = tmp_path / "sw.yaml"
    sw.write_text("name: t\nscenarios: [s.zip]\ngrid:\n  apf_local.att_gain: [1.5, 2.0]\n")
    out = tmp_path / "out"
    rc = main(["sweep", str(sw), "--params", str(pf), "--workers", "1", "--out", str(out)])
    assert rc == 0
    best = (out / "best.yaml").read_text()
    assert "rep_gain: 9.0" in best
    assert len((out / "runs.csv").read_text().splitlines()) == 3


def _zip(members: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for n, b in members.items():
            zf.writestr(n, b)
    return buf.getvalue()


@pytest.mark.parametrize("name", ["../evil.yaml", "/etc/passwd", "a\\..\\b.yaml", "c:/x.yaml"])
def test_unsafe_member_names_are_refused(name: str) -> None:
    with pytest.raises(SessionError, match="unsafe member name"):
        read_zip_members(_zip({name: b"x"}), source="s.zip", max_bytes=1000)


def test_size_caps_count_what_is_read() -> None:
    big = _zip({"scenario.yaml": b"a" * 5000})
    with pytest.raises(SessionError, match="unpacks to more than 1,000 bytes"):
        read_zip_members(big, source="s.zip", max_bytes=1000)
    many = _zip({f"f{i}.txt": b"" for i in range(40)})
    with pytest.raises(SessionError, match="40 files in the archive"):
        read_zip_members(many, source="s.zip", max_bytes=1000)
    with pytest.raises(SessionError, match="not a valid zip"):
        read_session(b"not a zip", source="s.zip")


def test_incomplete_session_names_what_is_missing() -> None:
    sc = load_scenario(U_TRAP)
    members = read_zip_members(session_bytes(sc), source="s.zip", max_bytes=10**7)
    with pytest.raises(SessionError, match="no scenario.yaml"):
        read_session(_zip({k: v for k, v in members.items() if k != "scenario.yaml"}), source="s")
    with pytest.raises(SessionError, match="u_trap.pgm"):
        read_session(_zip({k: v for k, v in members.items() if k != "u_trap.pgm"}), source="s")


def test_session_keeps_the_world_and_unmapped_obstacles(tmp_path: Path) -> None:
    doc = {
        "name": "w",
        "map": str(ROOT / "maps/u_trap.yaml"),
        "world": str(ROOT / "maps/u_trap.yaml"),
        "start": [1.2, 3.0, 0.0],
        "goal": [6.6, 3.0],
        "unmapped_obstacles": [{"shape": "disc", "center": [4.0, 1.0], "radius": 0.2}],
    }
    f = tmp_path / "w.yaml"
    f.write_text(yaml.safe_dump(doc))
    sc = load_scenario(f)
    z = session_bytes(sc)
    names = zipfile.ZipFile(io.BytesIO(z)).namelist()
    assert len([n for n in names if n.endswith(".pgm")]) == 2  # the map's and the world's
    back = read_session(z, source="w.zip")
    assert back.world is not None
    assert [o.to_dict() for o in back.unmapped] == [o.to_dict() for o in sc.unmapped]
    assert (back.world_grid().data == sc.world_grid().data).all()

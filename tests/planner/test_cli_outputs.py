"""Output paths of the ``hybrid-planner`` commands (issue 16): a folder, a path under a file,
a place where no file can be made (/proc) and a device are one ``error: TARGET: ...`` line
and exit status 2, checked before the work; JSON is strictly valid; ``run`` with a goal
inside a wall is an error (exit 2); atomic writes never replace a device or name a temp
file."""

from __future__ import annotations

import json
import os
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planner.cli import run as run_cli
from planner.cli.common import json_ready, write_json
from planner.cli.main import main
from planner.fileio import check_writable, write_text_atomic

ROOT = Path(__file__).resolve().parents[2]
HOUSE = str(ROOT / "maps" / "house.yaml")
WALL_GOAL = str(ROOT / "maps" / "scenarios" / "wall_goal.yaml")
PLAN = ["plan", HOUSE, "--start", "-3.8,-0.4", "--goal", "3.3,-1.8"]


def one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("error: "), err
    assert "Traceback" not in err and ".tmp" not in err, err
    return lines[0]


def bad_targets(tmp_path: Path) -> dict[str, tuple[str, str]]:
    """name -> (target, what the message says)."""
    folder = tmp_path / "folder"
    folder.mkdir()
    a_file = tmp_path / "file"
    a_file.write_text("x")
    return {
        "folder": (str(folder), "is a folder"),
        "under a file": (str(a_file / "out.json"), "a parent folder is a file"),
        "proc": ("/proc/hp-test-out.json", "cannot create a file there"),
    }


def _tiny_sweep(tmp_path: Path) -> str:
    p = tmp_path / "s.yaml"
    p.write_text(
        f"name: t\nscenarios: [{WALL_GOAL}]\ngrid: {{att_gain: [1.0]}}\n", encoding="utf-8"
    )
    return str(p)


@pytest.mark.parametrize("case", ["folder", "under a file", "proc"])
def test_every_command_refuses_a_bad_output_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, case: str
) -> None:
    target, says = bad_targets(tmp_path)[case]
    # ``run`` must refuse before simulating anything: loading the scenario fails the test
    monkeypatch.setattr(run_cli, "load_run_target", _must_not_run)
    commands = [
        [*PLAN, "--csv", target],
        [*PLAN, "--json", target],
        ["params", "--out", target],
        ["run", WALL_GOAL, "--json", target],
        ["bench", "astar", "--map", HOUSE, "--random", "1", "--json", target],
        ["bench", "sim", "--json", target],
    ]
    for argv in commands:
        assert main(argv) == 2, argv
        line = one_error_line(capsys.readouterr().err)
        assert line.startswith(f"error: {target}: ") and says in line, (argv, line)
    assert not list((tmp_path).glob("**/.*.tmp"))


def _must_not_run(*a: Any, **k: Any) -> Any:
    raise AssertionError("the command ran before checking its output path")


def test_sweep_refuses_a_bad_output_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sweep = _tiny_sweep(tmp_path)
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for target, says in (
        (str(a_file), "is a file, not a folder"),
        (str(a_file / "sub"), "a parent folder is a file"),
        ("/proc/hp-test-sweep", "cannot create a file there"),
    ):
        assert main(["sweep", sweep, "--workers", "1", "--out", target]) == 2
        line = one_error_line(capsys.readouterr().err)
        assert line.startswith(f"error: {target}: ") and says in line, line
    assert a_file.read_text() == "x"


def test_atomic_write_names_the_target_not_the_temp_file(tmp_path: Path) -> None:
    with pytest.raises(OSError) as exc:
        write_text_atomic("/proc/hp-test.txt", "x")
    assert exc.value.filename == "/proc/hp-test.txt"
    (tmp_path / "d").mkdir()
    with pytest.raises(IsADirectoryError) as exc2:
        write_text_atomic(tmp_path / "d", "x")
    assert exc2.value.filename == str(tmp_path / "d")
    assert not list(tmp_path.glob("**/.*.tmp"))
    check_writable(tmp_path / "new" / "deeper" / "x.json")  # missing parents are made later
    written = write_text_atomic(tmp_path / "x.json", "x")
    check_writable(written)
    with pytest.raises(NotADirectoryError):
        check_writable(written, folder=True)


def test_atomic_write_to_a_fifo_writes_through_it(tmp_path: Path) -> None:
    """A device or FIFO (``--out /dev/stdout``) is written in place, never replaced by a
    regular file (as root, replacing /dev/null broke the machine)."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    write_text_atomic(fifo, "hello\n")
    reader.join(timeout=10)
    assert got == [b"hello\n"]
    assert fifo.is_fifo()


def test_json_is_strictly_valid(tmp_path: Path) -> None:
    data = {"a": float("inf"), "b": [float("nan"), -float("inf"), 1.5], "c": np.array([1.0])}
    assert json_ready(data) == {"a": None, "b": [None, None, 1.5], "c": [1.0]}
    out = tmp_path / "x.json"
    write_json(str(out), data)
    json.loads(out.read_text(), parse_constant=_no_constants)


def _no_constants(name: str) -> Any:
    raise AssertionError(f"invalid JSON constant {name}")


@pytest.mark.slow
def test_run_json_has_no_infinity_on_an_obstacle_free_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from planner.world.grid import OccupancyGrid
    from planner.world.maps import save_map

    save_map(OccupancyGrid(np.zeros((30, 50), dtype=np.int8), resolution=0.05), tmp_path / "m.yaml")
    sc = tmp_path / "free.yaml"
    sc.write_text(
        "name: free\nmap: m.yaml\nstart: [0.5, 0.75, 0.0]\ngoal: [1.5, 0.75]\n"
        "simulation: {time_limit: 10}\n",
        encoding="utf-8",
    )
    out = tmp_path / "run.json"
    assert main(["run", str(sc), "--repeat", "2", "--json", str(out)]) == 0
    data = json.loads(out.read_text(), parse_constant=_no_constants)
    assert data["min_clearance"] is None  # no obstacle anywhere: nothing measured
    assert [r["min_clearance"] for r in data["runs"]] == [None, None]
    assert data["aggregate"]["min_clearance_mean"] is None
    assert "min clearance - (no obstacle)" in capsys.readouterr().out


def test_run_goal_inside_a_wall_is_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # a free cell against the west wall, inside the robot's inflated footprint (cost 253),
    # no tolerance: the map accepts it, the planner cannot plan to it
    sc = tmp_path / "wall.yaml"
    sc.write_text(
        f"name: wall\nmap: {HOUSE}\nstart: [-3.8, -0.4, 0.0]\ngoal: [-4.575, 0.025]\n"
        "params: {astar_global: {tolerance: 0.0}}\n",
        encoding="utf-8",
    )
    assert main(["run", str(sc)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert str(sc) in line and "goal" in line and "occupied" in line
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "a goal inside a wall" in readme and "exits with status 1" in readme


# ------------------------------------------------------------------ adversarial pass


def test_device_and_folder_inputs_are_refused_without_reading(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """/dev/zero as an input would be read forever; a folder is named as one."""
    tiny = tmp_path / "t.map"
    tiny.write_text("type octile\nheight 2\nwidth 2\nmap\n..\n..\n")
    for argv, says in (
        (["params", "/dev/zero"], "not a regular file"),
        (["params", str(tmp_path)], "is a folder"),
        (["sweep", "/dev/zero"], "not a regular file"),
        (["sweep", str(tmp_path)], "a folder"),
        (["bench", "astar", "--map", str(tiny), "--scen", "/dev/zero"], "not a regular file"),
    ):
        assert main(argv) == 2, argv
        line = one_error_line(capsys.readouterr().err)
        assert says in line, (argv, line)


def test_huge_and_empty_option_values(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tiny = tmp_path / "t.map"
    tiny.write_text("type octile\nheight 2\nwidth 2\nmap\n..\n..\n")
    assert main(["bench", "astar", "--map", str(tiny), "--random", "1000000000"]) == 2
    assert "--random must be at most 1,000,000" in one_error_line(capsys.readouterr().err)
    assert main(["sweep", _tiny_sweep(tmp_path), "--scheduler", ""]) == 2
    assert "--scheduler needs an address" in one_error_line(capsys.readouterr().err)
    assert main(["sweep", _tiny_sweep(tmp_path), "--workers", "100000"]) == 2
    assert "more than 256" in one_error_line(capsys.readouterr().err)
    with pytest.raises(SystemExit):
        main(["plan", HOUSE, "--start", "1e308,0", "--goal", "1,1"])
    assert "beyond 1e+06 m" in capsys.readouterr().err


@pytest.mark.slow
def test_sigterm_of_run_is_one_line_and_143(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "r.json"
    proc = subprocess.Popen(
        [sys.executable, "-m", "planner.cli.main", "run", WALL_GOAL, "--repeat", "1000"]
        + ["--json", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    try:
        deadline = time.monotonic() + 60
        assert proc.stdout is not None
        first = proc.stdout.readline()  # the first run's line: the command is running
        assert first.startswith(b"run 1/1000") and time.monotonic() < deadline
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 143 and err.decode().strip() == "terminated"
    assert not out.exists() and not list(tmp_path.glob(".*.tmp"))


def test_empty_output_paths_and_table_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An empty --json/--csv/--out was silently ignored; --table ignored --out."""
    for argv, option in (
        (["run", WALL_GOAL, "--json", ""], "--json"),
        ([*PLAN, "--csv", ""], "--csv"),
        (["params", "--out", " "], "--out"),
        (["sweep", _tiny_sweep(tmp_path), "--out", ""], "--out"),
    ):
        assert main(argv) == 2, argv
        assert f"{option} needs a f" in one_error_line(capsys.readouterr().err)
    table = tmp_path / "table.md"
    assert main(["params", "--table", "--out", str(table)]) == 0
    assert table.read_text(encoding="utf-8").startswith("|")
    assert main(["run", WALL_GOAL, "--repeat", "1000000000"]) == 2
    assert "--repeat must be from 1 to 100,000" in one_error_line(capsys.readouterr().err)


def test_sweep_output_file_that_is_a_folder_is_refused_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    (out / "summary.md").mkdir(parents=True)
    assert main(["sweep", _tiny_sweep(tmp_path), "--workers", "1", "--out", str(out)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line == f"error: {out / 'summary.md'}: is a folder, not a file"
    assert not (out / "runs.csv").exists()

"""Regressions from a hostile pass on the studio (issue 16): the command line's port and host,
websocket / HTTP requests with repeated headers, rapid Record / Stop clicks.

Every server here is a loopback one the test starts (port 0, or a port the test holds).
"""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from studio import server as S
from studio.app import Studio, serve

REPO = Path(__file__).resolve().parents[2]
WALL_GOAL = REPO / "maps" / "scenarios" / "wall_goal.yaml"


# ------------------------------------------------------------------ 13: port and host


@pytest.mark.parametrize("port", [99999, -1, 65536])
def test_serve_refuses_a_port_out_of_range_in_one_line(
    port: int, capsys: pytest.CaptureFixture[str]
) -> None:
    assert serve(port=port) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"error: port must be an integer from 0 to 65535, got {port}"


def test_check_port() -> None:
    assert S.check_port(0) == 0 and S.check_port(65535) == 65535
    for bad in (-1, 65536, 99999, True, 1.5, "80"):
        with pytest.raises(ValueError):
            S.check_port(bad)


def test_a_busy_port_is_refused_not_replaced(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        with pytest.raises(OSError, match=f"port {port} on 127.0.0.1 is already in use"):
            S.probe_bind("127.0.0.1", port)
        assert serve(WALL_GOAL, port=port) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "already in use" in err[0] and str(port) in err[0]


def test_an_address_not_of_this_machine_fails_at_once() -> None:
    t0 = time.monotonic()
    with pytest.raises(OSError, match="cannot listen on 10.255.255.1"):
        S.probe_bind("10.255.255.1", 0)
    assert time.monotonic() - t0 < 5.0


@pytest.mark.slow
@pytest.mark.parametrize(
    "args, says",
    [
        (["--port", "99999"], "port must be an integer from 0 to 65535, got 99999"),
        (["--port", "-1"], "port must be an integer from 0 to 65535, got -1"),
        (["--host", "10.255.255.1", "--port", "0"], "cannot listen on 10.255.255.1:0"),
    ],
)
def test_the_command_exits_2_with_one_line(args: list[str], says: str) -> None:
    # before: a thread traceback and no exit (99999, -1), or a silent hang (10.255.255.1)
    r = subprocess.run(
        [sys.executable, "-m", "planner.cli.main", "studio", *args],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=REPO,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], r.stderr
    assert "Traceback" not in r.stderr


# ------------------------------------------------------------------ 20: repeated headers


@pytest.fixture(scope="module")
def studio(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Studio]:
    st = Studio(WALL_GOAL, port=0, export_dir=tmp_path_factory.mktemp("exports"))
    st.start()
    yield st
    st.stop()


def _status(port: int, headers: list[tuple[str, str]], *, websocket: bool = True) -> int:
    """The HTTP status the loopback studio answers a request with these headers."""
    lines = ["GET / HTTP/1.1"]
    lines += [f"{k}: {v}" for k, v in headers]
    if websocket:
        lines += [
            "Upgrade: websocket",
            "Connection: Upgrade",
            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==",
            "Sec-WebSocket-Version: 13",
            "Sec-WebSocket-Protocol: viser-v1.1.1",
        ]
    raw = ("\r\n".join(lines) + "\r\n\r\n").encode()
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(raw)
        head = s.recv(200).decode("latin-1")
    return int(head.split(" ", 2)[1])


@pytest.mark.parametrize("websocket", [True, False])
def test_repeated_origin_or_host_headers_get_403(studio: Studio, websocket: bool) -> None:
    port = studio.port
    host = f"127.0.0.1:{port}"
    here = f"http://{host}"
    ok = _status(port, [("Host", host), ("Origin", here)], websocket=websocket)
    assert ok in (101, 200)
    cases = [
        [("Host", host), ("Origin", here), ("Origin", here)],
        [("Host", host), ("Origin", here), ("Origin", "http://evil.example")],
        [("Host", host), ("Host", host), ("Origin", here)],
        [("Host", host), ("Host", "evil.example"), ("Origin", here)],
        [("Host", host), ("Origin", "http://evil.example")],
        [("Host", "evil.example"), ("Origin", here)],
        [("Origin", here)],  # no Host at all
    ]
    for headers in cases:
        assert _status(port, headers, websocket=websocket) == 403, headers


# ------------------------------------------------------------------ 23: rapid Record / Stop


def test_rapid_record_stop_clicks_all_handled_with_unique_names(studio: Studio) -> None:
    panels = studio.panels
    assert panels is not None
    studio.pause().result(5)
    before = set(studio.export_dir.iterdir())  # type: ignore[union-attr]
    results = []
    for _ in range(3):  # Record / Stop pairs within about a second
        panels.record.value = True
        studio.step().result(5)
        panels.record.value = True
        results.append(studio.last_recording)
    outs = [f.result(15) for f in results]  # type: ignore[union-attr]
    assert all(o is not None for o in outs), list(studio.messages)
    names = {o.path.name for o in outs}  # type: ignore[union-attr]
    assert len(names) == 3
    assert len(set(studio.export_dir.iterdir()) - before) == 3  # type: ignore[union-attr]
    assert not any("not started" in m or "failed" in m for m in studio.messages)


def test_concurrent_record_clicks_are_each_handled(studio: Studio) -> None:
    # viser runs button callbacks in a thread pool: 4 clicks at once are 4 toggles (an even
    # number: not recording afterwards), none refused as "already recording"
    panels = studio.panels
    assert panels is not None
    n0 = len(studio.messages)
    barrier = threading.Barrier(4)

    def click() -> None:
        barrier.wait(5)
        panels.record.value = True

    threads = [threading.Thread(target=click) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert not studio.recording
    last = studio.last_recording
    assert last is not None and last.result(15) is not None
    deadline = time.monotonic() + 10
    while (
        time.monotonic() < deadline
        and sum("Recording saved" in m for m in list(studio.messages)[n0:]) < 2
    ):
        time.sleep(0.05)
    new = list(studio.messages)[n0:]
    assert not any("already recording" in m or "failed" in m for m in new), new
    assert sum("Recording saved" in m for m in new) == 2, new


# ------------------------------------------------------------------ 4: refused goal drops


def _wall_point(studio: Studio) -> tuple[float, float]:
    import numpy as np

    grid = studio.scenario.map.grid
    iy, ix = np.argwhere(grid.data >= 100)[len(np.argwhere(grid.data >= 100)) // 2]
    g = grid.geometry
    return (g.origin_x + (ix + 0.5) * g.resolution, g.origin_y + (iy + 0.5) * g.resolution)


@pytest.mark.parametrize("drop", ["off the map", "on a wall"])
def test_a_refused_drop_restores_the_goal_and_its_exact_path(studio: Studio, drop: str) -> None:
    import numpy as np

    runner = studio.runner
    assert runner is not None and studio.scene is not None
    studio.pause().result(5)
    g0 = tuple(runner.latest().goal)
    # a drag: previews the simulator adopts (approximate paths)
    for dx in (-0.2, -0.4):
        res = studio.request_goal((g0[0] + dx, g0[1]), final=False).result(10)
        assert res.ok and res.approximate
    assert runner.latest().goal[0] == pytest.approx(g0[0] - 0.4)
    where = (-1000.0, -1000.0) if drop == "off the map" else _wall_point(studio)
    n0 = len(studio.messages)
    res = studio.request_goal(where, final=True).result(10)
    assert not res.ok

    def restored() -> bool:
        # the simulator adopts the restored plan on its thread; the studio's bookkeeping (goal
        # in force, path drawn) follows in the request's completion callback: wait for both
        s = runner.latest()
        shown = studio.scene.path.points if studio.scene is not None else None
        return (
            bool(np.allclose(s.goal, g0))
            and s.path.shape[0] > 1
            and studio._goals.last_goal_exact()
            and shown is not None
            and bool(np.allclose(shown[-1, 1, :2], s.path[-1], atol=1e-3))
        )

    deadline = time.monotonic() + 10
    while not restored() and time.monotonic() < deadline:
        time.sleep(0.05)
    # before: the goal stayed at the drag's last in-map point with its approximate path
    assert restored()
    assert studio._goals.last_goal_exact()
    snap = runner.latest()
    assert np.allclose(snap.path[-1], g0, atol=runner.params.global_planner.tolerance + 0.05)
    # the path shown is the simulator's (exact) one
    shown = studio.scene.path.points
    assert np.allclose(shown[-1, 1, :2], snap.path[-1], atol=1e-3)
    new = list(studio.messages)[n0:]
    assert any(f"the goal stays at ({g0[0]:.2f}, {g0[1]:.2f})" in m for m in new), new
    assert studio._render.goals.status_note(snap, studio._core.generation) is None


# ------------------------------------------------------------------ adversarial pass


def test_rapid_play_pause_step_reset_from_several_threads(
    studio: Studio, caplog: pytest.LogCaptureFixture
) -> None:
    import random

    panels = studio.panels
    assert panels is not None and studio.runner is not None
    buttons = [panels.play, panels.pause, panels.step, panels.reset]

    def hammer(seed: int) -> None:
        rnd = random.Random(seed)
        for _ in range(60):
            rnd.choice(buttons).value = True

    threads = [threading.Thread(target=hammer, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    assert not any(t.is_alive() for t in threads)
    # the studio still answers, in order: pause, one step, play
    studio.pause().result(5)
    t0 = studio.runner.latest().t
    studio.step().result(5)
    assert studio.runner.latest().t > t0
    studio.play().result(5)
    deadline = time.monotonic() + 10
    while studio.runner.latest().t <= t0 + 0.2 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert studio.runner.latest().t > t0 + 0.2
    assert not [r for r in caplog.records if r.levelname in ("ERROR", "CRITICAL")]
    studio.pause().result(5)


KILLED_WRITER = """
import os, sys, time
from pathlib import Path
from studio import files as F
real_fsync = os.fsync
def slow_fsync(fd):
    print("writing", flush=True)
    time.sleep(60)
os.fsync = slow_fsync
F.save_export(Path(sys.argv[1]), "run_params_ros1.yaml", b"new: 1\\n" * 200_000)
"""


@pytest.mark.slow
def test_an_export_killed_mid_write_leaves_the_old_file(tmp_path: Path) -> None:
    from studio import files as F

    old = F.save_export(tmp_path, "run_params_ros1.yaml", b"old: 1\n")
    p = subprocess.Popen(
        [sys.executable, "-c", KILLED_WRITER, str(tmp_path)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )
    try:
        assert p.stdout is not None and p.stdout.readline().strip() == "writing"
    finally:
        p.kill()
        p.wait(10)
        if p.stdout is not None:
            p.stdout.close()
    assert old.read_bytes() == b"old: 1\n"  # never a half-written export under its name
    assert sorted(q.name for q in tmp_path.iterdir() if not q.name.startswith(".")) == [old.name]

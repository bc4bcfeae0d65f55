"""`hybrid-planner ros launch --free-port` starts its own roscore and the nodes, and SIGTERM
stops every process it started."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
import xmlrpc.client
from pathlib import Path
from typing import Any

from planner.ros1.launch import REPO_ROOT, _alive, process_tree, stop_process


def _registered_nodes(uri: str) -> set[str]:
    try:
        with xmlrpc.client.ServerProxy(uri) as proxy:
            code, _msg, state = proxy.getSystemState("/test")
    except OSError:
        return set()
    if code != 1:
        return set()
    return {n for _topic, nodes in state[0] + state[1] for n in nodes}


def test_launch_with_its_own_roscore_and_sigterm(ros_python_exe: Path, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_")}
    env["ROS_HOME"] = str(tmp_path / "ros_home")
    env["HYBRID_PLANNER_ROS_PYTHON"] = str(ros_python_exe)
    log = tmp_path / "launch.log"
    with open(log, "wb") as f:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "planner.cli.ros",
                "launch",
                "wall_goal",
                "--free-port",
                "--no-sim",
            ],
            env=env,
            cwd=REPO_ROOT,
            stdout=f,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        seen: set[int] = set()
        try:
            uri = None
            nodes: set[str] = set()
            deadline = time.monotonic() + 40.0
            while time.monotonic() < deadline:
                seen |= set(process_tree(proc.pid))
                m = re.search(r"ROS master (http://127\.0\.0\.1:\d+) \(started\)", log.read_text())
                if m:
                    uri = m.group(1)
                    nodes = _registered_nodes(uri)
                    if {"/astar_global", "/apf_local"} <= nodes:
                        break
                assert proc.poll() is None, log.read_text()
                time.sleep(0.3)
            assert uri is not None, log.read_text()
            assert {"/astar_global", "/apf_local"} <= nodes, (nodes, log.read_text()[-3000:])
            seen |= set(process_tree(proc.pid))
            assert len(seen) >= 6  # launcher, roscore (+ rosmaster, rosout), roslaunch, 2 nodes
            os.kill(proc.pid, signal.SIGTERM)
            status = proc.wait(timeout=30.0)
        finally:
            stop_process(proc, grace=1.0)
            for p in seen:
                if _alive(p):
                    os.kill(p, signal.SIGKILL)
    text = log.read_text()
    assert status == 0, text[-3000:]
    time.sleep(0.5)
    left: list[Any] = [p for p in seen if _alive(p)]
    assert not left, f"processes left running: {left}"
    assert uri is not None and not _registered_nodes(uri), "the roscore still answers"

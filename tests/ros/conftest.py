"""Fixtures for the ROS 1 tests: the ROS interpreter, a private roscore, process cleanup.

ROS code never runs inside the pytest process (rospy and its message modules are only on the
system interpreter, and they warn on import): the tests start roscore, roslaunch, rosbag and
the probe client as subprocesses, each in its own session, and stop every one of them (and
everything they started) in finalizers, also when a test fails.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from planner.ros1.launch import (
    REPO_ROOT,
    free_port,
    ros_env,
    ros_python,
    stop_process,
    wait_for_master,
)

ROS_TOOLS = ("roscore", "roslaunch", "rosbag")


def _ros_problem() -> str | None:
    py = ros_python()
    if py is None or not os.access(py, os.X_OK):
        return f"no ROS interpreter ({py or '.venv-ros'}): run scripts/setup_ros.sh"
    for tool in ROS_TOOLS:
        if shutil.which(tool) is None and not os.access(f"/usr/bin/{tool}", os.X_OK):
            return f"{tool} not installed: run scripts/setup_ros.sh"
    r = subprocess.run(
        [str(py), "-c", "import rospy, rosbag, tf2_ros, planner.ros1.nodes"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    if r.returncode != 0:
        return f"{py} cannot import rospy and planner: {r.stderr.strip()[-300:]}"
    return None


@pytest.fixture(scope="session")
def ros_python_exe() -> Path:
    problem = _ros_problem()
    if problem:
        pytest.skip(problem)
    py = ros_python()
    assert py is not None
    return py


class Processes:
    """Starts processes in their own sessions and stops them all (tree-wide) at the end."""

    def __init__(self, env: dict[str, str], logdir: Path) -> None:
        self.env = env
        self.logdir = logdir
        self.procs: list[tuple[str, subprocess.Popen[Any]]] = []
        self.files: list[Any] = []

    def start(self, name: str, args: list[str], **kw: Any) -> subprocess.Popen[Any]:
        log = open(self.logdir / f"{name}.log", "wb")  # noqa: SIM115 - closed in stop_all
        self.files.append(log)
        kw.setdefault("stdout", log)
        kw.setdefault("stderr", subprocess.STDOUT)
        proc = subprocess.Popen(
            args,
            env=kw.pop("env", self.env),
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            cwd=kw.pop("cwd", REPO_ROOT),
            **kw,
        )
        self.procs.append((name, proc))
        return proc

    def log(self, name: str) -> str:
        p = self.logdir / f"{name}.log"
        return p.read_text(errors="replace") if p.exists() else ""

    def stop_all(self) -> None:
        try:
            for _name, proc in reversed(self.procs):
                stop_process(proc, grace=10.0)
        finally:
            for f in self.files:
                f.close()


@pytest.fixture(scope="module")
def ros_graph(ros_python_exe: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """A private roscore on a free port; yields an object with ``uri``, ``env`` (for ROS
    subprocesses), ``procs`` (:class:`Processes`) and ``tmp``."""
    tmp = tmp_path_factory.mktemp("ros")
    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    env = ros_env(uri)
    env["ROS_HOME"] = str(tmp / "ros_home")
    env["ROS_LOG_DIR"] = str(tmp / "ros_home" / "log")
    env["HYBRID_PLANNER_ROS_PYTHON"] = str(ros_python_exe)
    procs = Processes(env, tmp)

    class Graph:
        pass

    g = Graph()
    g.uri, g.port, g.env, g.procs, g.tmp = uri, port, env, procs, tmp  # type: ignore[attr-defined]
    g.python = ros_python_exe  # type: ignore[attr-defined]
    try:
        roscore = shutil.which("roscore") or "/usr/bin/roscore"
        g.core = procs.start("roscore", [roscore, "-p", str(port)])  # type: ignore[attr-defined]
        wait_for_master(uri, 30.0, g.core)  # type: ignore[attr-defined]
        yield g
    finally:
        procs.stop_all()
